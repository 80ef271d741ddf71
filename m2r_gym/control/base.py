"""The interface every joint-space controller shares."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from m2r_gym.control.laws import control_law
from m2r_gym.dynamics import GeneratedDynamics


class Controller(ABC):
    """Joint-space tracking controller: ``reset(dyn, dt)``, then ``tau = ctrl(t, q, qd, q_d, qd_d, qdd_d)``.

    ``q, qd`` are the model's whole state (``dyn.nq``, ``dyn.nv``: a floating base's free joint first),
    the references and the torque are per joint (``dyn.n_joints``).

    The output is always finite and saturated at the motor limit ``dyn.torque_limit``. Controllers hold
    their nominal model (the generated equations of the nominal assembly) and their internal state
    (adaptive parameters); ``reset`` clears that state. The law itself is a compiled kernel
    (:mod:`m2r_gym.control.laws`), which the environments also run inside their compiled physics loop.
    """

    name: str = "controller"
    kind: int  #: which law of :mod:`m2r_gym.control.laws`

    def __init__(self) -> None:
        self.dyn: GeneratedDynamics | None = None
        self.dt = 0.0

    @property
    def reference_lead(self) -> float:
        """[s] How far ahead of the task's reference the law tracks (a gain of the adaptive laws; 0 here)."""
        return 0.0

    def reset(self, dyn: GeneratedDynamics, dt: float) -> None:
        """Take a nominal model and a time step, and clear the internal state."""
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"dt: expected a positive time step, got {dt}")
        self._take_model(dyn)
        self.dt = float(dt)
        self.gains_vector = self._gains_vector()
        self.theta, self.scratch = self._state(dyn.n_joints, dyn.nv)
        self._tau = np.zeros(dyn.nv)  # room for every coordinate; the joints' torques are the first n_joints

    def set_model(self, dyn: GeneratedDynamics) -> None:
        """Follow a reconfiguration: the new nominal model; each joint whose module stays keeps its internal
        state (matched by module), a joint that appears starts fresh."""
        if self.dyn is None:
            self.reset(dyn, self.dt)
            return
        before, theta = list(self.dyn.dof_modules), self.theta
        same = dyn.nv == self.dyn.nv and np.array_equal(dyn.dof_modules, self.dyn.dof_modules)
        self._take_model(dyn)
        if same:
            return
        self.gains_vector = self._gains_vector()  # sized by the joints where it holds per-joint values
        self.theta, self.scratch = self._state(dyn.n_joints, dyn.nv)
        self._tau = np.zeros(dyn.nv)
        for i, m in enumerate(dyn.dof_modules):
            if m in before:
                self.theta[i] = theta[before.index(m)]

    def _take_model(self, dyn: GeneratedDynamics) -> None:
        if not isinstance(dyn, GeneratedDynamics):
            raise TypeError(f"dyn: expected GeneratedDynamics, got {type(dyn).__name__}")
        self.dyn = dyn
        self.data = dyn.create_data()
        self.tau_max = float(dyn.torque_limit)

    def kernel_args(self) -> tuple:
        """``(kind, gains, topo, links, out, ws, theta, scratch)``: the law's arguments before the state."""
        return (self.kind, self.gains_vector, *self.dyn.kernel_model, self.data.out, self.data.ws, self.theta,
                self.scratch)  # fmt: skip

    @property
    def tau(self) -> np.ndarray:
        """The buffer the law writes its unsaturated joint torques into (its first ``n_joints`` entries;
        the compiled physics loop writes it too)."""
        return self._tau

    def law(
        self, t: float, q: np.ndarray, qd: np.ndarray, q_d: np.ndarray, qd_d: np.ndarray, qdd_d: np.ndarray
    ) -> np.ndarray:
        """The unsaturated law without input checks, into a buffer the next call overwrites."""
        control_law(*self.kernel_args(), q, qd, q_d, qd_d, qdd_d, self._tau)
        return self._tau[: self.dyn.n_joints]

    def __call__(
        self, t: float, q: np.ndarray, qd: np.ndarray, q_d: np.ndarray, qd_d: np.ndarray, qdd_d: np.ndarray
    ) -> np.ndarray:
        """Joint torques for state ``(q, q̇)`` and reference ``(q_d, q̇_d, q̈_d)`` at time ``t``."""
        if self.dyn is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(dyn, dt) first")
        dyn, n = self.dyn, self.dyn.n_joints
        args = []
        sizes = (("q", q, dyn.nq), ("qd", qd, dyn.nv), ("q_d", q_d, n), ("qd_d", qd_d, n), ("qdd_d", qdd_d, n))
        for name, x, size in sizes:
            x = np.ascontiguousarray(x, dtype=np.float64)
            if x.shape != (size,):
                raise ValueError(f"{name}: expected shape ({size},), got {x.shape}")
            args.append(x)
        with np.errstate(over="ignore", invalid="ignore"):  # absurd inputs may overflow; handled below
            tau = self.law(float(t), *args)
        # overflow from absurd (but finite) inputs must still give a usable command
        tau = np.nan_to_num(tau, nan=0.0, posinf=self.tau_max, neginf=-self.tau_max)
        return np.clip(tau, -self.tau_max, self.tau_max)

    @abstractmethod
    def _gains_vector(self) -> np.ndarray:
        """The law's scalar gains, packed as its kernel reads them."""

    def _state(self, n: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
        """``(theta, scratch)`` for ``n`` joints of ``nv`` coordinates: no adaptive state, ``nv`` numbers of scratch."""
        return np.zeros((n, 1)), np.zeros(max(nv, 1))
