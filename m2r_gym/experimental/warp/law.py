"""The env's physics loop on the device: the base controller's law in every world of a :class:`WarpBatch`."""

from __future__ import annotations

from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from m2r_gym.control.base import Controller
from m2r_gym.experimental.warp.batch import WarpBatch, require_warp
from m2r_gym.experimental.warp.kernels import warp_kernels
from m2r_gym.sim.stability import MAX_JOINT_EXCESS, MAX_SPEED


class DeviceLaw:
    """The env's physics loop on the device: a controller's law in every world of a :class:`WarpBatch`.

    Per physics step, as :func:`m2r_gym.envs.physics.run_substeps` does on the CPU: ``τ_base = sat(law)``,
    ``ctrl = sat(τ_base + residual + feedforward·sign(q̇_d))``, the disturbance into ``qfrc_applied``, the
    statistics ``Σ e², Σ ė², Σ τ², Σ (Δτ)², Σ |τ q̇|``, then ``mujoco_warp.step``. The law runs in float64 on
    the nominal equations (the controller's ``dyn``), one thread per world; each world has its own adaptive
    state ``θ``.

    Args:
        batch: the worlds.
        controllers: a controller after ``reset(dyn, dt)`` on the nominal equations of the batch's assembly
            (fixed base), its gains and initial ``θ`` copied to every world; or one per world (a batch of
            several assemblies of one structure: each world's law on its own assembly's equations, the
            same gains).
        ctrl_of: ``ctrl`` index of each joint in each world's own actuator order,
            ``(n,)`` or ``(W, n)`` (:func:`m2r_gym.sim.plant.actuator_order`).
        q_limit: the joints' limit, for the blow-up criterion [rad].
        graph: on a CUDA device, replay the physics steps of :meth:`substeps` as one captured CUDA graph.
    """

    def __init__(
        self,
        batch: WarpBatch,
        controllers: Controller | Sequence[Controller],
        ctrl_of: np.ndarray,
        q_limit: float,
        graph: bool = True,
    ) -> None:
        wp = batch._wp
        W = batch.nworld
        ctrls = [controllers] * W if isinstance(controllers, Controller) else list(controllers)
        if len(ctrls) != W:
            raise ValueError(f"controllers: expected one or {W}, got {len(ctrls)}")
        dyns = [c.dyn for c in ctrls]
        if any(d is None for d in dyns):
            raise ValueError("controllers: reset each on its nominal dynamics first")
        if any(d.floating for d in dyns):
            raise NotImplementedError("DeviceLaw: fixed base only (the floating-base law stays on the CPU)")
        first = ctrls[0]
        topo = np.asarray(dyns[0].kernel_model[0], np.int32)
        for c, d in zip(ctrls, dyns, strict=True):
            if d.nv != batch.nv or not np.array_equal(d.kernel_model[0], dyns[0].kernel_model[0]):
                raise ValueError("controllers: every world's equations must have the batch's joint tree")
            if c.kind != first.kind or not np.array_equal(c.gains_vector, first.gains_vector):
                raise ValueError("controllers: every world must run the same law with the same gains")
        self.batch, self.kind, self.n = batch, int(first.kind), int(dyns[0].n_joints)
        self.tau_max, self.q_limit = float(first.tau_max), float(q_limit)
        self.kernels = warp_kernels(wp)
        n, links = self.n, np.stack([d.kernel_model[1] for d in dyns])
        nl = links.shape[1]
        own = np.broadcast_to(np.asarray(ctrl_of, int), (W, n))
        inverse = np.argsort(batch.actuator_perm, axis=1)  # world w's actuator k is the device's inverse[w, k]
        theta = np.stack([c.theta for c in ctrls])
        rules = theta.shape[-1]
        with wp.ScopedDevice(batch.device):
            z = SimpleNamespace(
                gains=wp.array(np.asarray(first.gains_vector, float), dtype=wp.float64),
                topo=wp.array(topo, dtype=wp.int32),
                links=wp.array(links, dtype=wp.float64),
                ctrl_of=wp.array(np.take_along_axis(inverse, own, axis=1).astype(np.int32), dtype=wp.int32),
                theta=wp.array(theta, dtype=wp.float64),
                sums=wp.zeros((W, 5), dtype=wp.float64),
                tau_base=wp.zeros((W, n), dtype=wp.float64),
                first=wp.zeros(1, dtype=wp.int32),
            )
            self._ws = SimpleNamespace(
                R=wp.zeros((W, nl), dtype=wp.mat33d),
                **{k: wp.zeros((W, nl), dtype=wp.vec3d) for k in ("P", "Vw", "Vv", "Ww", "Wv", "Aw", "Av", "Fw", "Fv")},
                Sw=wp.zeros((W, n), dtype=wp.vec3d),
                Sv=wp.zeros((W, n), dtype=wp.vec3d),
                **{k: wp.zeros((W, n), dtype=wp.float64) for k in ("q", "qd", "qd_r", "qdd_r", "tau", "zero", "s")},
                xi=wp.zeros((W, max(rules, 1)), dtype=wp.float64),
                mu=wp.zeros((W, max(2 * rules, 2)), dtype=wp.float64),  # ≥ 2 n_sets
            )  # fmt: skip
        self._z = z
        self._inputs: list[Any] | None = None  # q_d, qd_d, qdd_d, disturbance, residual, feedforward on the device
        self._graph: Any = None
        self._use_graph = graph

    @property
    def theta(self) -> np.ndarray:
        """Every world's adaptive state ``θ`` ``(W, n, rules)`` (a copy)."""
        return self._z.theta.numpy()

    @property
    def tau_base(self) -> np.ndarray:
        """Every world's saturated base torque of the last physics step ``(W, n)``."""
        return self._z.tau_base.numpy()

    def substeps(
        self,
        q_d: np.ndarray,
        qd_d: np.ndarray,
        qdd_d: np.ndarray,
        disturbance: np.ndarray,
        residual: np.ndarray | None = None,
        feedforward: np.ndarray | None = None,
        first: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``S`` physics steps of every world; returns ``(sums (W, 5), unstable (W,))``.

        ``q_d, qd_d, qdd_d`` are ``(W, S, n)`` (or ``(S, n)`` for all worlds), ``disturbance (W, S)`` (or
        ``(S,)``), ``residual`` and ``feedforward`` ``(W, n)`` held over the ``S`` steps; ``first`` marks an
        episode's first call (no ``Δτ`` for its first step). ``unstable`` is the blow-up criterion
        (:func:`m2r_gym.sim.stability.blown_up`) on the state after the last step.

        The inputs are copied into buffers kept on the device, so on a CUDA device the ``S`` launches of the
        law and of ``mujoco_warp.step`` are captured once as a CUDA graph and replayed (``graph=False`` at
        construction turns that off). Not run here: this machine has no GPU (docs/warp.md).
        """
        b, wp = self.batch, self.batch._wp
        W, n = b.nworld, self.n
        refs = [np.broadcast_to(np.asarray(r, float), (W, *np.shape(r)[-2:])) for r in (q_d, qd_d, qdd_d)]
        S = refs[0].shape[1]
        if refs[0].shape != (W, S, n):
            raise ValueError(f"q_d: expected (W, S, {n}) or (S, {n}), got {np.shape(q_d)}")
        dist = np.broadcast_to(np.asarray(disturbance, float), (W, S))
        res = np.zeros((W, n)) if residual is None else np.broadcast_to(np.asarray(residual, float), (W, n))
        ff = np.zeros((W, n)) if feedforward is None else np.broadcast_to(np.asarray(feedforward, float), (W, n))
        with wp.ScopedDevice(b.device):
            if self._inputs is None or self._inputs[0].shape[1] != S:
                self._inputs = [wp.zeros(x.shape, dtype=wp.float64) for x in (*refs, dist, res, ff)]
                self._graph = None
            for buf, x in zip(self._inputs, (*refs, dist, res, ff), strict=True):
                buf.assign(np.ascontiguousarray(x))
            self._z.first.assign(np.array([int(first)], np.int32))
            if self._use_graph and b.device.is_cuda:
                if self._graph is None:
                    with wp.ScopedCapture() as capture:
                        self._launch(S)
                    self._graph = capture.graph
                wp.capture_launch(self._graph)
            else:
                self._launch(S)
        qpos, qvel = b.state()
        return self._z.sums.numpy(), _blown_up(qpos, qvel, b.data.qacc.numpy(), n, self.q_limit)

    def _launch(self, S: int) -> None:
        """The ``S`` physics steps: the law kernel, then ``mujoco_warp.step``, per step."""
        b, wp, z, ws, d = self.batch, self.batch._wp, self._z, self._ws, self.batch.data
        z.sums.zero_()
        for i in range(S):
            wp.launch(self.kernels.physics_law, dim=b.nworld, inputs=[
                i, z.first, self.kind, z.gains, z.topo, z.links, z.ctrl_of, *self._inputs, self.tau_max,
                d.qpos, d.qvel, z.theta, ws.R, ws.P, ws.Vw, ws.Vv, ws.Ww, ws.Wv, ws.Aw, ws.Av, ws.Fw, ws.Fv,
                ws.Sw, ws.Sv, ws.q, ws.qd, ws.qd_r, ws.qdd_r, ws.tau, ws.zero, ws.s, ws.xi, ws.mu,
                z.tau_base, d.ctrl, d.qfrc_applied, z.sums])  # fmt: skip
            b._mjw.step(b.model, d)


def _blown_up(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, n: int, q_limit: float) -> np.ndarray:
    """:func:`m2r_gym.sim.stability.blown_up` of every world (fixed base), vectorised."""
    bad = ~np.isfinite(qacc).all(axis=1) | ~(np.abs(qvel) <= MAX_SPEED).all(axis=1) | ~np.isfinite(qpos).all(axis=1)
    return bad | (np.abs(qpos[:, qpos.shape[1] - n :]) > q_limit + MAX_JOINT_EXCESS).any(axis=1)


def device_passivity_torque(
    dyn: Any, q: np.ndarray, qd: np.ndarray, qd_r: np.ndarray, qdd_r: np.ndarray, device: str | None = None
) -> np.ndarray:
    """``M(q) q̈_r + C(q, q̇) q̇_r + G(q)`` of every row ``(B, n)`` by the Warp port :class:`DeviceLaw` runs.

    The same quantity as :func:`m2r_gym.dynamics.recursions.passivity_torque` on the fixed-base generated
    equations ``dyn`` (:func:`m2r_gym.dynamics.generate`), in float64 on a Warp device: a check of the port.
    """
    wp, _ = require_warp()
    if dyn.floating:
        raise NotImplementedError("device_passivity_torque: fixed base only")
    topo, links = dyn.kernel_model
    rows = [np.atleast_2d(np.asarray(x, float)) for x in (q, qd, qd_r, qdd_r)]
    B, n, nl = rows[0].shape[0], dyn.nv, links.shape[0]
    if any(r.shape != (B, n) for r in rows):
        raise ValueError(f"q, qd, qd_r, qdd_r: expected ({B}, {n}) each, got {[r.shape for r in rows]}")
    k = warp_kernels(wp)
    with wp.ScopedDevice(device):
        tau = wp.zeros((B, n), dtype=wp.float64)
        vecs = [wp.zeros((B, nl), dtype=wp.vec3d) for _ in range(9)]
        screws = [wp.zeros((B, n), dtype=wp.vec3d) for _ in range(2)]
        model = [
            wp.array(np.asarray(topo, np.int32), dtype=wp.int32),
            wp.array(np.broadcast_to(np.asarray(links, float), (B, *links.shape)).copy(), dtype=wp.float64),
        ]
        state = [wp.array(r, dtype=wp.float64) for r in rows]
        R = wp.zeros((B, nl), dtype=wp.mat33d)
        wp.launch(k.passivity_rows, dim=B, inputs=[*model, *state, tau, R, *vecs, *screws])
        return tau.numpy()
