"""Controllers: the paper's fuzzy robust adaptive controller and the classical baselines.

All share one interface (:class:`Controller`): ``ctrl.reset(dyn, dt)`` with the generated nominal
dynamics, then ``tau = ctrl(t, q, qd, q_d, qd_d, qdd_d)``, saturated at the motor limits.
"""

from pathlib import Path

from m2r_gym.control.adaptive import FuzzyRobustAdaptiveController
from m2r_gym.control.base import Controller
from m2r_gym.control.classical import ComputedTorqueController, PDController
from m2r_gym.control.config import DEFAULT_GAINS, GAIN_SETS, ControllerConfig, controller_config
from m2r_gym.control.gains import AdaptiveGains, ComputedTorqueGains, PDGains

CONTROLLERS = ("adaptive", "adaptive_model_free", "computed_torque", "pd")


def make_controller(name: str, gains: str | Path | ControllerConfig = DEFAULT_GAINS) -> Controller:
    """A controller by name (``"adaptive"``, ``"adaptive_model_free"``, ``"computed_torque"``, ``"pd"``) with
    the gain set ``gains``: ``"tuned"`` (``configs/tuned.yaml``), ``"paper"``, ``"tuned_realism"``
    (``configs/tuned_realism.yaml``: tuned with the paper's hardware effects on), a YAML file of their format
    (``m2r tune --out FILE``) or a :class:`ControllerConfig`."""
    cfg = gains if isinstance(gains, ControllerConfig) else controller_config(gains)
    if name not in CONTROLLERS:
        raise ValueError(f"controller: expected one of {CONTROLLERS}, got {name!r}")
    g = cfg.gains(name)
    if name in ("adaptive", "adaptive_model_free"):
        return FuzzyRobustAdaptiveController(g, model_based=name == "adaptive")
    return ComputedTorqueController(g) if name == "computed_torque" else PDController(g)


__all__ = [
    "CONTROLLERS",
    "DEFAULT_GAINS",
    "GAIN_SETS",
    "AdaptiveGains",
    "ComputedTorqueController",
    "ComputedTorqueGains",
    "Controller",
    "ControllerConfig",
    "FuzzyRobustAdaptiveController",
    "PDController",
    "PDGains",
    "controller_config",
    "make_controller",
]
