"""m2r_gym: learning and control on the M2rBot modular reconfigurable robot, over MuJoCo.

The public API (README.md)::

    from m2r_gym import Assembly, AssemblyError, ModuleParams, sample_assembly, build_mjspec
"""

import os

# Headless rendering by default; MUJOCO_GL must be set before mujoco creates a GL context.
os.environ.setdefault("MUJOCO_GL", "egl")

from m2r_gym import dynamics, envs
from m2r_gym.assembly import Assembly, AssemblyError, Edge
from m2r_gym.model import build_mjspec, build_model, export_mjcf, joint_modules
from m2r_gym.params import ConfigError, ModuleParams, default_params
from m2r_gym.sampling import count_assemblies, enumerate_assemblies, sample_assembly
from m2r_gym.split import dynamics_signature, split_of

__version__ = "0.1.0"  # the one place: pyproject.toml reads it, m2r --version prints it

__all__ = [
    "Assembly",
    "AssemblyError",
    "ConfigError",
    "Edge",
    "ModuleParams",
    "build_mjspec",
    "build_model",
    "count_assemblies",
    "default_params",
    "dynamics",
    "dynamics_signature",
    "enumerate_assemblies",
    "envs",
    "export_mjcf",
    "joint_modules",
    "sample_assembly",
    "split_of",
]
