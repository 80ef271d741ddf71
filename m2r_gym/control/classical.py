"""Classical baselines on the same nominal model: joint PD with gravity compensation, computed torque."""

from __future__ import annotations

import numpy as np

from m2r_gym.control.base import Controller
from m2r_gym.control.config import controller_config
from m2r_gym.control.gains import ComputedTorqueGains, PDGains
from m2r_gym.control.laws import COMPUTED_TORQUE, PD


class PDController(Controller):
    """Joint PD control with gravity compensation from the generated nominal ``G0(q)``."""

    name = "pd"
    kind = PD

    def __init__(self, gains: PDGains | None = None) -> None:
        super().__init__()
        self.gains = controller_config().pd if gains is None else gains

    def _gains_vector(self) -> np.ndarray:
        return np.array([self.gains.kp, self.gains.kd, float(self.gains.gravity_compensation)])


class ComputedTorqueController(Controller):
    """Computed torque (inverse dynamics) control on the nominal model: exact only when the model is."""

    name = "computed_torque"
    kind = COMPUTED_TORQUE

    def __init__(self, gains: ComputedTorqueGains | None = None) -> None:
        super().__init__()
        self.gains = controller_config().computed_torque if gains is None else gains

    def _gains_vector(self) -> np.ndarray:
        return np.array([self.gains.kp, self.gains.kd])
