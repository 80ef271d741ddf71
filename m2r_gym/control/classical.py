"""Classical baselines on the same nominal model: joint PD with gravity compensation, computed torque."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from m2r_gym.control.base import Controller
from m2r_gym.control.laws import COMPUTED_TORQUE, PD


def _check_gains(gains: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(gains, name)
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name}: must be a finite non-negative gain, got {value}")


@dataclass(frozen=True)
class PDGains:
    """``τ = K_p e + K_d ė (+ G0(q))``."""

    kp: float
    kd: float
    gravity_compensation: bool

    def __post_init__(self) -> None:
        _check_gains(self, ("kp", "kd"))


@dataclass(frozen=True)
class ComputedTorqueGains:
    """``τ = M0 (q̈_d + K_p e + K_d ė) + C0 q̇ + G0``."""

    kp: float
    kd: float

    def __post_init__(self) -> None:
        _check_gains(self, ("kp", "kd"))


class PDController(Controller):
    """Joint PD control with gravity compensation from the generated nominal ``G0(q)``."""

    name = "pd"
    kind = PD

    def __init__(self, gains: PDGains | None = None) -> None:
        super().__init__()
        from m2r_gym.control.config import controller_config

        self.gains = controller_config().pd if gains is None else gains

    def _gains_vector(self) -> np.ndarray:
        return np.array([self.gains.kp, self.gains.kd, float(self.gains.gravity_compensation)])


class ComputedTorqueController(Controller):
    """Computed torque (inverse dynamics) control on the nominal model: exact only when the model is."""

    name = "computed_torque"
    kind = COMPUTED_TORQUE

    def __init__(self, gains: ComputedTorqueGains | None = None) -> None:
        super().__init__()
        from m2r_gym.control.config import controller_config

        self.gains = controller_config().computed_torque if gains is None else gains

    def _gains_vector(self) -> np.ndarray:
        return np.array([self.gains.kp, self.gains.kd])
