"""The interface every joint-space controller shares."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from m2r_gym.dynamics import GeneratedDynamics


class Controller(ABC):
    """Joint-space tracking controller: ``reset(dyn, dt)``, then ``tau = ctrl(t, q, qd, q_d, qd_d, qdd_d)``.

    The output is always finite and saturated at the motor limit ``dyn.torque_limit``. Controllers hold
    their nominal model (the generated equations of the nominal assembly) and their internal state
    (adaptive parameters); ``reset`` clears that state.
    """

    name: str = "controller"

    def __init__(self) -> None:
        self.dyn: GeneratedDynamics | None = None
        self.dt = 0.0

    def reset(self, dyn: GeneratedDynamics, dt: float) -> None:
        """Take a new nominal model (e.g. after a reconfiguration) and clear the internal state."""
        if not isinstance(dyn, GeneratedDynamics):
            raise TypeError(f"dyn: expected GeneratedDynamics, got {type(dyn).__name__}")
        if dyn.floating:
            raise ValueError("dyn: joint-space controllers need a fixed base (generate(asm, base='fixed'))")
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"dt: expected a positive time step, got {dt}")
        self.dyn, self.dt = dyn, float(dt)
        self.data = dyn.create_data()
        self.tau_max = float(dyn.torque_limit)

    def __call__(
        self, t: float, q: np.ndarray, qd: np.ndarray, q_d: np.ndarray, qd_d: np.ndarray, qdd_d: np.ndarray
    ) -> np.ndarray:
        """Joint torques for state ``(q, q̇)`` and reference ``(q_d, q̇_d, q̈_d)`` at time ``t``."""
        if self.dyn is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(dyn, dt) first")
        n = self.dyn.nv
        args = []
        for name, x in (("q", q), ("qd", qd), ("q_d", q_d), ("qd_d", qd_d), ("qdd_d", qdd_d)):
            x = np.asarray(x, dtype=np.float64)
            if x.shape != (n,):
                raise ValueError(f"{name}: expected shape ({n},), got {x.shape}")
            args.append(x)
        with np.errstate(over="ignore", invalid="ignore"):  # absurd inputs may overflow; handled below
            tau = self._law(float(t), *args)
        # overflow from absurd (but finite) inputs must still give a usable command
        tau = np.nan_to_num(tau, nan=0.0, posinf=self.tau_max, neginf=-self.tau_max)
        return np.clip(tau, -self.tau_max, self.tau_max)

    @abstractmethod
    def _law(
        self, t: float, q: np.ndarray, qd: np.ndarray, q_d: np.ndarray, qd_d: np.ndarray, qdd_d: np.ndarray
    ) -> np.ndarray:
        """The unsaturated control law."""
