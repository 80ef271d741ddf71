"""m2r_gym: learning and control on the M2rBot modular reconfigurable robot, over MuJoCo.

The public API (README.md)::

    from m2r_gym import Assembly, AssemblyError, ModuleParams, sample_assembly, build_mjspec
"""

from m2r_gym import dynamics, envs
from m2r_gym.dynamics.classes import dynamics_signature, split_of
from m2r_gym.robot.assembly import Assembly, AssemblyError, Edge
from m2r_gym.robot.params import ConfigError, ModuleParams, default_params
from m2r_gym.robot.sampling import count_assemblies, enumerate_assemblies, sample_assembly
from m2r_gym.sim.model import build_mjspec, build_model, export_mjcf, joint_modules
from m2r_gym.util.version import __version__ as __version__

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
