"""m2r_gym.evaluation.provenance: the versions and CPU recorded beside stored results."""

from __future__ import annotations

import platform

import mujoco
import numpy as np

import m2r_gym
from m2r_gym.evaluation.provenance import CPU_FEATURES, LIBRARIES, machine


def test_machine_names_the_libraries_that_ran_and_the_cpu():
    m = machine()
    versions = m["versions"]
    assert set(versions) == {"python", "m2r_gym", *LIBRARIES}
    # as the imported modules report themselves (not only the installed metadata)
    assert versions["mujoco"] == mujoco.__version__ and versions["numpy"] == np.__version__
    assert versions["m2r_gym"] == m2r_gym.__version__ and versions["python"] == platform.python_version()
    assert m["cpu"]["model"] and set(m["cpu"]["features"]) <= set(CPU_FEATURES)
