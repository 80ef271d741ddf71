"""Controllers: the paper's fuzzy robust adaptive controller and the classical baselines.

All share one interface (:class:`Controller`): ``ctrl.reset(dyn, dt)`` with the generated nominal
dynamics, then ``tau = ctrl(t, q, qd, q_d, qd_d, qdd_d)``, saturated at the motor limits.
"""

from m2r_gym.control.adaptive import AdaptiveGains, FuzzyRobustAdaptiveController
from m2r_gym.control.base import Controller
from m2r_gym.control.classical import ComputedTorqueController, ComputedTorqueGains, PDController, PDGains
from m2r_gym.control.config import ControllerConfig, controller_config

CONTROLLERS = ("adaptive", "adaptive_model_free", "computed_torque", "pd")


def make_controller(name: str, config: ControllerConfig | None = None) -> Controller:
    """A controller by name: ``"adaptive"``, ``"adaptive_model_free"``, ``"computed_torque"`` or ``"pd"``."""
    cfg = controller_config() if config is None else config
    if name == "adaptive":
        return FuzzyRobustAdaptiveController(cfg.adaptive, model_based=True)
    if name == "adaptive_model_free":
        return FuzzyRobustAdaptiveController(cfg.adaptive, model_based=False)
    if name == "computed_torque":
        return ComputedTorqueController(cfg.computed_torque)
    if name == "pd":
        return PDController(cfg.pd)
    raise ValueError(f"controller: expected one of {CONTROLLERS}, got {name!r}")


__all__ = [
    "CONTROLLERS",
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
