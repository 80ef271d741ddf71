"""Many worlds on MuJoCo Warp, the base controller on the device (a prototype: docs/warp.md).

Three layers:

* :func:`world_plants` and :func:`batched_fields` (no Warp needed): each world's plant is built exactly as
  an env builds it (:func:`m2r_gym.sim.plant.build_plant`, :func:`m2r_gym.sim.plant.set_friction`); worlds of one
  assembly, or of several assemblies with one :func:`structure_key`, share the model's structure, and the
  MjModel arrays that differ between them (masses, inertias, friction, the placements of the ways and the
  constants MuJoCo derives from them) are stacked ``(W, ...)``, MuJoCo Warp's batched model fields.
* :class:`WarpBatch`: one ``mujoco_warp`` model with those fields batched and one data of ``W`` worlds;
  :meth:`WarpBatch.step` steps all worlds with per-world ``ctrl`` and ``qfrc_applied``.
* :class:`DeviceLaw`: the env's physics loop (:func:`m2r_gym.envs.physics.run_substeps`) as one Warp kernel
  per physics step, one thread per world: the control law (PD with gravity compensation, computed torque or
  the fuzzy robust adaptive law, :mod:`m2r_gym.control.laws`, with the O(n) model term of
  :func:`m2r_gym.dynamics.recursions.passivity_torque` ported to Warp), saturation, the residual and friction
  feed-forward, the disturbance and the episode statistics; ``mujoco_warp.step`` in between. Fixed base only.

``warp`` and ``mujoco_warp`` are imported on first use (``pip install mujoco-warp``, which brings
``warp-lang``). MuJoCo Warp computes in float32; the CPU plant in float64 (tests/test_warp_batch.py measures
what that costs). Everything here runs on Warp's CPU device as well as on a CUDA GPU; on the CPU it is a
correctness tool, not a fast path.

(No ``from __future__ import annotations`` here: Warp reads the kernels' annotations as objects.)
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from types import ModuleType, SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from m2r_gym.control.base import Controller
from m2r_gym.control.laws import ADAPTIVE_HEADER, COMPUTED_TORQUE, PD
from m2r_gym.dynamics import layout
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.blocks import block_tree
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.plant import Mismatch, actuator_order, build_plant, set_friction
from m2r_gym.sim.stability import MAX_JOINT_EXCESS, MAX_SPEED

INSTALL = "pip install mujoco-warp"  #: what brings ``mujoco_warp`` and ``warp`` (``warp-lang``)

# MjModel arrays that may differ between worlds and need not be per world on the device: MuJoCo Warp's Model
# has no dof_M0 (M's diagonal at qpos0) and no names; its dof_length (unbatched) weights velocities for
# sleeping only, which our models leave off (mjENBL_SLEEP is not set).
NOT_PER_WORLD = frozenset({"dof_M0", "dof_length", "names", "names_map"})


def needed_per_world(name: str) -> bool:
    """Whether the MjModel array ``name`` must be a per-world field when it differs between worlds (names,
    ``dof_M0`` and ``dof_length`` need not: :data:`NOT_PER_WORLD`)."""
    return not (name in NOT_PER_WORLD or name.startswith("name_"))


def require_warp() -> tuple[ModuleType, ModuleType]:
    """``(warp, mujoco_warp)``, imported now; an ``ImportError`` naming the install if either is missing."""
    try:
        import mujoco_warp
        import warp
    except ImportError as exc:
        raise ImportError(f"m2r_gym.experimental.warp needs MuJoCo Warp: {INSTALL} ({exc})") from exc
    return warp, mujoco_warp


# ---------------------------------------------------------------------------------------------- worlds


@dataclass(frozen=True)
class World:
    """One world's randomisation: what Track-v0 draws per episode (docs/envs.md), fixed for the batch."""

    coulomb: float = 0.0  #: Coulomb friction on top of the module's own (``frictionloss``) [N·m]
    viscous: float = 0.0  #: viscous friction on top of the module's own (``damping``) [N·m·s/rad]
    payload: float = 0.0  #: mass on the terminal module [kg]
    mass_spread: float = 0.0  #: block masses and inertias scaled by U(1 ± spread), drawn with ``seed``
    seed: int = 0  #: draws the mass factors
    mass_factors: Mapping[str, float] = field(default_factory=dict)  #: block → factor; overrides the draws
    disturbance: tuple[float, float, float] = (0.0, 1.0, 0.0)  #: joint torque ``a·sin(2π f t + φ)``: a, f, φ

    def torque(self, times: np.ndarray) -> np.ndarray:
        """The disturbance on every joint at ``times`` [N·m] (the env's formula, m2r_gym/envs/base.py)."""
        a, f, phase = self.disturbance
        return a * np.sin(2 * np.pi * f * np.asarray(times, float) + phase)


def world_plants(
    asm: Assembly, worlds: Sequence[World], params: ModuleParams | None = None, base: str = "fixed"
) -> list[mujoco.MjModel]:
    """Each world's MuJoCo plant, built exactly as an env builds it (mismatch compiled in, friction set)."""
    p = default_params() if params is None else params
    models = []
    for w in worlds:
        factors = dict(w.mass_factors)
        rng = np.random.default_rng(w.seed)
        model = build_plant(asm, p, Mismatch(payload=w.payload, mass_spread=w.mass_spread), rng, factors, base)
        set_friction(model, p, w.coulomb, w.viscous)
        models.append(model)
    return models


def _arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {k: v for k in dir(model) if not k.startswith("_") and isinstance(v := getattr(model, k), np.ndarray)}


def actuator_permutation(models: Sequence[mujoco.MjModel]) -> np.ndarray:
    """``perm (W, nu)``: world ``w``'s actuator ``perm[w, k]`` drives the joint that world 0's actuator ``k`` drives.

    Worlds of different assemblies with one structure (docs/warp.md) number their motors by module, their
    joints by MuJoCo's body order, so the same joint slot can have another actuator index; our motors are
    identical but for their joint, so a world's controls are ``ctrl[perm[w]]`` in world 0's order.
    """
    ref = models[0].actuator_trnid[:, 0]
    out = np.zeros((len(models), len(ref)), dtype=int)
    for w, m in enumerate(models):
        where = {int(j): k for k, j in enumerate(m.actuator_trnid[:, 0])}
        if sorted(where) != sorted(int(j) for j in ref):
            raise ValueError(f"world {w}: its motors drive other joints than world 0's")
        out[w] = [where[int(j)] for j in ref]
    return out


def batched_fields(models: Sequence[mujoco.MjModel]) -> dict[str, np.ndarray]:
    """The MjModel arrays that differ between the worlds, stacked ``(W, ...)`` (world ``w`` is ``models[w]``).

    Every other array (and every option) must be the same in every world: one compiled structure. The
    worlds may be different assemblies of one block tree (their ways then differ in ``body_pos``,
    ``body_quat`` and what MuJoCo derives from them); actuator arrays are taken in world 0's actuator order
    (:func:`actuator_permutation`), and names are left out. A world with ``payload == 0`` has no payload
    body (:func:`m2r_gym.sim.plant.build_plant`), so it cannot share a batch with worlds that carry one:
    ``ValueError``, as for any difference in structure.
    """
    if not models:
        raise ValueError("models: expected at least one world")
    perm = actuator_permutation(models)
    nu = models[0].nu
    per_world = []
    for m, pw in zip(models, perm, strict=True):
        arrays = {k: v for k, v in _arrays(m).items() if needed_per_world(k)}
        for k, v in arrays.items():
            if k.startswith("actuator_") and not k.endswith(("adr", "num")) and v.shape[:1] == (nu,):
                arrays[k] = v[pw]  # a motor's properties move with it; addresses (ctrl, act, output) stay
        per_world.append(arrays)
    first = per_world[0]
    varying: set[str] = set()
    for w, (m, arrays) in enumerate(zip(models, per_world, strict=True)):
        if arrays.keys() != first.keys() or any(arrays[k].shape != first[k].shape for k in first):
            bad = sorted(k for k in first if k not in arrays or arrays[k].shape != first[k].shape)
            raise ValueError(f"world {w} has another model structure than world 0 ({bad[:5]} ...): one batch "
                             "holds one compiled structure (a payload in every world or in none)")  # fmt: skip
        varying.update(k for k in first if not np.array_equal(arrays[k], first[k], equal_nan=True))
        for name in ("timestep", "integrator", "solver", "cone", "iterations", "tolerance", "gravity"):
            if not np.array_equal(getattr(m.opt, name), getattr(models[0].opt, name)):
                raise ValueError(f"world {w}: option {name} differs from world 0's")
    return {k: np.stack([arrays[k] for arrays in per_world]) for k in sorted(varying)}


def apply_world(model: mujoco.MjModel, fields: Mapping[str, np.ndarray], w: int) -> None:
    """Write world ``w`` of :func:`batched_fields` into a CPU ``model`` of the same structure (in place)."""
    for name, values in fields.items():
        getattr(model, name)[...] = values[w]


# ---------------------------------------------------------------------------------------------- the batch


class WarpBatch:
    """``W`` worlds of one model structure in MuJoCo Warp: one model, its per-world fields batched, one data.

    Args:
        models: each world's CPU plant (:func:`world_plants`); world 0 is the template.
        device: a Warp device (``"cpu"``, ``"cuda:0"``); default Warp's default device.
        nconmax, njmax: contacts and constraint rows per world (``mujoco_warp.put_data``'s; default its
            heuristic).
    """

    def __init__(
        self,
        models: Sequence[mujoco.MjModel],
        device: str | None = None,
        nconmax: int | None = None,
        njmax: int | None = None,
    ) -> None:
        wp, mjw = require_warp()
        self._wp, self._mjw = wp, mjw
        self.device = wp.get_device(device)
        self.host = models[0]  #: world 0's CPU model (the structure every world shares)
        self.nworld = len(models)
        self.fields = batched_fields(models)  #: the per-world MjModel arrays, ``(W, ...)``
        host_data = mujoco.MjData(self.host)
        mujoco.mj_forward(self.host, host_data)
        #: ``(W, nu)``: world ``w``'s controls in the device's actuator order are ``ctrl[w, perm[w]]``
        self.actuator_perm = actuator_permutation(models)
        with wp.ScopedDevice(self.device):
            batchable = {f.name for f in _model_fields(mjw) if getattr(f.type, "shape", ("",))[:1] == ("*",)}
            fixed = sorted(set(self.fields) - batchable)
            if fixed:
                raise ValueError(f"fields {fixed} differ between the worlds but are not per-world fields of "
                                 "mujoco_warp.Model: these worlds need one model each")  # fmt: skip
            #: the ``mujoco_warp.Model``
            self.model = mjw.put_model(self.host, batch_sizes={k: self.nworld for k in self.fields})
            for name, values in self.fields.items():
                arr = getattr(self.model, name)
                arr.assign(np.ascontiguousarray(values.reshape(arr.shape + tuple(getattr(arr.dtype, "_shape_", ())))))
            #: the ``mujoco_warp.Data`` of every world
            self.data = mjw.put_data(self.host, host_data, nworld=self.nworld, nconmax=nconmax, njmax=njmax)

    @property
    def nq(self) -> int:
        """Position coordinates per world."""
        return int(self.host.nq)

    @property
    def nv(self) -> int:
        """Velocity coordinates per world."""
        return int(self.host.nv)

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, time: float | np.ndarray = 0.0) -> None:
        """Set every world's ``qpos (W, nq)``, ``qvel (W, nv)`` and time (one value or ``(W,)``)."""
        d = self.data
        d.qpos.assign(np.broadcast_to(np.asarray(qpos, np.float32), (self.nworld, self.nq)).copy())
        d.qvel.assign(np.broadcast_to(np.asarray(qvel, np.float32), (self.nworld, self.nv)).copy())
        d.time.assign(np.broadcast_to(np.asarray(time, np.float32), (self.nworld,)).copy())

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos (W, nq), qvel (W, nv))`` of every world, as float64 copies."""
        return self.data.qpos.numpy().astype(float), self.data.qvel.numpy().astype(float)

    def step(self, ctrl: np.ndarray, qfrc_applied: np.ndarray | None = None, nstep: int = 1) -> None:
        """``nstep`` physics steps of every world with ``ctrl (W, nu)`` (each world's own actuator order) and
        ``qfrc_applied (W, nv)`` held."""
        d = self.data
        c = np.broadcast_to(np.asarray(ctrl, float), (self.nworld, self.host.nu))
        c = np.take_along_axis(c, self.actuator_perm, axis=1)
        d.ctrl.assign(np.ascontiguousarray(c, np.float32))
        if qfrc_applied is not None:
            d.qfrc_applied.assign(np.ascontiguousarray(np.broadcast_to(qfrc_applied, (self.nworld, self.nv)),
                                                       np.float32))  # fmt: skip
        with self._wp.ScopedDevice(self.device):
            for _ in range(nstep):
                self._mjw.step(self.model, self.data)

    def physics_step(self) -> None:
        """One ``mujoco_warp.step`` of every world with the ``ctrl`` and ``qfrc_applied`` on the device."""
        with self._wp.ScopedDevice(self.device):
            self._mjw.step(self.model, self.data)


def _model_fields(mjw: ModuleType) -> tuple[Any, ...]:
    import dataclasses

    return dataclasses.fields(mjw.Model)


# ---------------------------------------------------------------------------------------------- the law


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
        self.kernels = _kernels(wp)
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
    k = _kernels(wp)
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


def batch_for_assemblies(
    assemblies: Assembly | Sequence[Assembly],
    worlds: Sequence[World],
    params: ModuleParams | None = None,
    device: str | None = None,
) -> tuple[WarpBatch, np.ndarray, list[Any]]:
    """A fixed-base :class:`WarpBatch` of the worlds, world ``w`` on ``assemblies[w]`` (or all on one assembly;
    several must share :func:`structure_key`); returns it, each world's ``ctrl`` index of each joint
    ``(W, n)`` and each world's nominal equations (:func:`m2r_gym.dynamics.generate`)."""
    from m2r_gym.dynamics import generate

    p = default_params() if params is None else params
    asms = [assemblies] * len(worlds) if isinstance(assemblies, Assembly) else list(assemblies)
    if len(asms) != len(worlds):
        raise ValueError(f"assemblies: expected one or {len(worlds)}, got {len(asms)}")
    models = [world_plants(a, [w], p, "fixed")[0] for a, w in zip(asms, worlds, strict=True)]
    dyns = [generate(a, p, "fixed") for a in asms]
    ctrl_of = np.stack([actuator_order(m, d.dof_modules) for m, d in zip(models, dyns, strict=True)])
    return WarpBatch(models, device), ctrl_of, dyns


def structure_key(asm: Assembly, params: ModuleParams | None = None) -> tuple:
    """What one compiled model structure holds: per block (MuJoCo's body order) its parent, side and whether
    it carries a joint. Assemblies with one key differ only in per-world fields (docs/warp.md)."""
    p = default_params() if params is None else params
    return tuple((b.parent, b.side, b.joint_sign != 0) for b in block_tree(asm, p.d))


# ---------------------------------------------------------------------------------------------- Warp kernels


@cache
def _kernels(wp: ModuleType) -> SimpleNamespace:
    """The Warp functions and the kernel of :class:`DeviceLaw` (built once Warp is imported)."""
    f64, vec3d, mat33d = wp.float64, wp.vec3d, wp.mat33d
    # the link layout of m2r_gym.dynamics.layout: R (9, row-major) | p (3) | w, u | m | h (3) | J (9) | armature | g
    offsets = (layout.ROT, layout.POS, layout.JOINT, layout.MASS, layout.ARMATURE, layout.GRAVITY)
    ROT, POS, JOINT, MASS, ARMATURE, GRAVITY = (wp.constant(c) for c in offsets)
    PD_, COMPUTED_TORQUE_, HEADER_ = wp.constant(PD), wp.constant(COMPUTED_TORQUE), wp.constant(ADAPTIVE_HEADER)
    A1, A2, A3 = wp.array(dtype=f64), wp.array2d(dtype=f64), wp.array3d(dtype=f64)
    AV, AM = wp.array2d(dtype=vec3d), wp.array2d(dtype=mat33d)

    @wp.func
    def vec_at(links: A3, w: int, i: int, o: int) -> vec3d:
        return vec3d(links[w, i, o], links[w, i, o + 1], links[w, i, o + 2])

    @wp.func
    def mat_at(links: A3, w: int, i: int, o: int) -> mat33d:
        return mat33d(links[w, i, o], links[w, i, o + 1], links[w, i, o + 2], links[w, i, o + 3], links[w, i, o + 4],
                      links[w, i, o + 5], links[w, i, o + 6], links[w, i, o + 7], links[w, i, o + 8])  # fmt: skip

    @wp.func
    def passivity(w: int, topo: wp.array2d(dtype=wp.int32), links: A3, q: A2, qd: A2, qd_r: A2, qdd_r: A2,
                  tau: A2, R: AM, P: AV, Vw: AV, Vv: AV, Ww: AV, Wv: AV, Aw: AV, Av: AV, Fw: AV, Fv: AV,
                  Sw: AV, Sv: AV):  # fmt: skip
        """``τ = M q̈_r + C q̇_r + G`` of world ``w`` (fixed base): recursions.passivity_torque, line for line."""
        nl = topo.shape[1]
        zero = vec3d(f64(0.0), f64(0.0), f64(0.0))
        R[w, 0] = mat_at(links, w, 0, ROT)
        P[w, 0] = vec_at(links, w, 0, POS)
        Vw[w, 0] = zero
        Vv[w, 0] = zero
        Ww[w, 0] = zero
        Wv[w, 0] = zero
        Aw[w, 0] = zero
        Av[w, 0] = -vec_at(links, w, 0, GRAVITY)  # gravity as an upward acceleration of the base
        for i in range(1, nl):
            a = int(topo[1, i])
            p = int(topo[0, i])
            theta = q[w, a]
            jw, ju = links[w, i, JOINT], links[w, i, JOINT + 1]
            s, c = wp.sin(jw * theta), wp.cos(jw * theta)
            Rp = R[w, p]
            Ri = Rp * mat_at(links, w, i, ROT) * mat33d(c, -s, f64(0.0), s, c, f64(0.0), f64(0.0), f64(0.0), f64(1.0))
            z = vec3d(Ri[0, 2], Ri[1, 2], Ri[2, 2])
            pi = Rp * vec_at(links, w, i, POS) + P[w, p] + z * (ju * theta)
            R[w, i] = Ri
            P[w, i] = pi
            sw = z * jw
            sv = z * ju + wp.cross(pi, sw)
            Sw[w, a] = sw
            Sv[w, a] = sv
            vw = Vw[w, p] + sw * qd[w, a]
            vv = Vv[w, p] + sv * qd[w, a]
            Vw[w, i] = vw
            Vv[w, i] = vv
            Ww[w, i] = Ww[w, p] + sw * qd_r[w, a]
            Wv[w, i] = Wv[w, p] + sv * qd_r[w, a]
            sdw = wp.cross(vw, sw)
            sdv = wp.cross(vv, sw) + wp.cross(vw, sv)
            Aw[w, i] = Aw[w, p] + sdw * qd_r[w, a] + sw * qdd_r[w, a]
            Av[w, i] = Av[w, p] + sdv * qd_r[w, a] + sv * qdd_r[w, a]
        eye = wp.identity(n=3, dtype=f64)
        for i in range(nl):
            Rk, pk = R[w, i], P[w, i]
            m = links[w, i, MASS]
            Rh = Rk * vec_at(links, w, i, MASS + 1)
            h = Rh + pk * m
            J = (Rk * mat_at(links, w, i, MASS + 4) * wp.transpose(Rk) + (eye * wp.dot(pk, pk) - wp.outer(pk, pk)) * m
                 + eye * (f64(2.0) * wp.dot(pk, Rh)) - wp.outer(Rh, pk) - wp.outer(pk, Rh))  # fmt: skip
            tw, tv = Vw[w, i], Vv[w, i]
            fw = J * tw + wp.cross(h, tv)  # Coriolis factor B(V) = (B_ωω, u) (Echeandia & Wensing 2021)
            Bww = (wp.skew(tw) * J - J * wp.skew(tw) - (wp.outer(h, tv) + wp.outer(tv, h) - eye * (f64(2.0) *
                   wp.dot(tv, h))) - wp.skew(fw)) * f64(0.5)  # fmt: skip
            u = tv * m + wp.cross(tw, h)
            aw, av, ww = Aw[w, i], Av[w, i], Ww[w, i]
            Fw[w, i] = J * aw + wp.cross(h, av) + Bww * ww
            Fv[w, i] = av * m - wp.cross(h, aw) - wp.cross(u, ww)
        for i in range(nl - 1, 0, -1):
            col = int(topo[1, i])
            up = int(topo[0, i])
            tau[w, col] = (
                wp.dot(Sw[w, col], Fw[w, i]) + wp.dot(Sv[w, col], Fv[w, i]) + links[w, i, ARMATURE] * qdd_r[w, col]
            )
            Fw[w, up] = Fw[w, up] + Fw[w, i]
            Fv[w, up] = Fv[w, up] + Fv[w, i]

    @wp.func
    def clamp(x: f64, lo: f64, hi: f64) -> f64:
        return wp.min(wp.max(x, lo), hi)

    @wp.func
    def sign(x: f64) -> f64:
        if x > f64(0.0):
            return f64(1.0)
        if x < f64(0.0):
            return f64(-1.0)
        return f64(0.0)

    @wp.kernel
    def physics_law(
        i: int, first: wp.array(dtype=wp.int32), kind: int, g: A1, topo: wp.array2d(dtype=wp.int32), links: A3,
        ctrl_of: wp.array2d(dtype=wp.int32), q_d: A3, qd_d: A3, qdd_d: A3, dist: A2, residual: A2, feedforward: A2,
        tau_max: f64, qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), theta: A3,
        R: AM, P: AV, Vw: AV, Vv: AV, Ww: AV, Wv: AV, Aw: AV, Av: AV, Fw: AV, Fv: AV, Sw: AV, Sv: AV,
        q: A2, qd: A2, qd_r: A2, qdd_r: A2, tau: A2, zero: A2, s: A2, xi: A2, mu: A2,
        tau_base: A2, ctrl: wp.array2d(dtype=float), qfrc_applied: wp.array2d(dtype=float), sums: A2,
    ):  # fmt: skip
        """Physics step ``i`` of world ``w``: the law, saturation, ``ctrl``, the disturbance, the statistics."""
        w = wp.tid()
        n = q.shape[1]
        for j in range(n):
            q[w, j] = f64(qpos[w, j])
            qd[w, j] = f64(qvel[w, j])
            zero[w, j] = f64(0.0)
        if kind == PD_:
            for j in range(n):
                tau[w, j] = f64(0.0)
            if g[2] > f64(0.5):  # gravity compensation G0(q): the model term at rest
                passivity(w, topo, links, q, zero, zero, zero, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)
            for j in range(n):
                tau[w, j] = tau[w, j] + g[0] * (q_d[w, i, j] - q[w, j]) + g[1] * (qd_d[w, i, j] - qd[w, j])
        elif kind == COMPUTED_TORQUE_:
            for j in range(n):
                qdd_r[w, j] = qdd_d[w, i, j] + g[0] * (q_d[w, i, j] - q[w, j]) + g[1] * (qd_d[w, i, j] - qd[w, j])
            passivity(w, topo, links, q, qd, qd, qdd_r, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)
        else:  # the fuzzy robust adaptive law (m2r_gym/control/laws.py _adaptive)
            lam, kd, ww_, phi, gamma, theta_max, dt = g[0], g[1], g[2], g[3], g[4], g[5], g[6]
            w_q, w_qd, n_sets = g[7], g[8], int(g[11])
            rules = n_sets * n_sets
            for j in range(n):
                e = q_d[w, i, j] - q[w, j]
                ed = qd_d[w, i, j] - qd[w, j]
                s[w, j] = ed + lam * e
                qd_r[w, j] = qd_d[w, i, j] + lam * e
                qdd_r[w, j] = qdd_d[w, i, j] + lam * ed
                tau[w, j] = f64(0.0)
            if g[9] > f64(0.5):  # model based: M0 q̈_r + C0 q̇_r + G0
                passivity(w, topo, links, q, qd, qd_r, qdd_r, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)
            for j in range(n):  # fuzzy basis ξ(q_j, q̇_j), m2r_gym/control/fuzzy.py basis
                x = clamp(q[w, j], g[HEADER_], g[HEADER_ + n_sets - 1])
                xd = clamp(qd[w, j], g[HEADER_ + n_sets], g[HEADER_ + 2 * n_sets - 1])
                sum_a = f64(0.0)
                sum_b = f64(0.0)
                for a in range(n_sets):
                    r = (x - g[HEADER_ + a]) / w_q
                    mu[w, a] = wp.exp(-(r * r))
                    sum_a += mu[w, a]
                for b in range(n_sets):
                    r = (xd - g[HEADER_ + n_sets + b]) / w_qd
                    mu[w, n_sets + b] = wp.exp(-(r * r))
                    sum_b += mu[w, n_sets + b]
                norm = f64(1.0) / (sum_a * sum_b)
                f_hat = f64(0.0)
                for a in range(n_sets):
                    for b in range(n_sets):
                        xi[w, a * n_sets + b] = mu[w, a] * mu[w, n_sets + b] * norm
                        f_hat += theta[w, j, a * n_sets + b] * xi[w, a * n_sets + b]
                sj = s[w, j]
                robust = ww_ * sign(sj)
                if phi > f64(0.0):
                    robust = ww_ * wp.tanh(sj / phi)
                tau[w, j] = tau[w, j] + f_hat + kd * sj + robust
                if g[10] > f64(0.5) and wp.isfinite(sj):
                    norm2 = f64(0.0)
                    for k in range(rules):
                        theta[w, j, k] = theta[w, j, k] + dt * gamma * xi[w, k] * sj
                        norm2 += theta[w, j, k] * theta[w, j, k]
                    if norm2 > theta_max * theta_max:  # projection onto the ball ‖θ_j‖ ≤ θ_max
                        scale = theta_max / wp.sqrt(norm2)
                        for k in range(rules):
                            theta[w, j, k] = theta[w, j, k] * scale
        for j in range(n):  # saturation, residual, feed-forward, statistics (envs/physics.py run_substeps)
            base = clamp(tau[w, j], -tau_max, tau_max)
            tau_base[w, j] = base
            u = clamp(base + residual[w, j] + feedforward[w, j] * sign(qd_d[w, i, j]), -tau_max, tau_max)
            c = ctrl_of[w, j]
            if first[0] == 0 or i > 0:
                du = u - f64(ctrl[w, c])
                sums[w, 3] = sums[w, 3] + du * du
            ctrl[w, c] = float(u)
            e = q_d[w, i, j] - q[w, j]
            ed = qd_d[w, i, j] - qd[w, j]
            sums[w, 0] = sums[w, 0] + e * e
            sums[w, 1] = sums[w, 1] + ed * ed
            sums[w, 2] = sums[w, 2] + u * u
            sums[w, 4] = sums[w, 4] + wp.abs(u * qd[w, j])
            qfrc_applied[w, j] = float(dist[w, i])

    @wp.kernel
    def passivity_rows(topo: wp.array2d(dtype=wp.int32), links: A3, q: A2, qd: A2, qd_r: A2, qdd_r: A2,
                       tau: A2, R: AM, P: AV, Vw: AV, Vv: AV, Ww: AV, Wv: AV, Aw: AV, Av: AV, Fw: AV, Fv: AV,
                       Sw: AV, Sv: AV):  # fmt: skip
        """:func:`passivity` of every row (one thread each)."""
        w = wp.tid()
        passivity(w, topo, links, q, qd, qd_r, qdd_r, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)

    return SimpleNamespace(physics_law=physics_law, passivity_rows=passivity_rows)


# ---------------------------------------------------------------------------------------------- measurement


def bench_device_law(
    n_modules: int = 6,
    worlds: Sequence[int] = (1, 64, 1024),
    env_steps: int = 25,
    repeats: int = 3,
    device: str | None = None,
    law: str = "adaptive",
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Simulated seconds per wall-clock second of Track-v0's physics (20 steps of 1 ms per env step, the base
    law at each) for ``W`` worlds on a Warp device, each beside the same assembly's worlds stepped by
    :func:`m2r_gym.envs.physics.run_substeps` (CPU MuJoCo, one core) in the same run: ``m2r bench``
    records (:func:`m2r_gym.util.timing.record`; ratio > 1: the device simulates faster). ``details`` holds
    the max ``|q_device − q_cpu|`` of world 0 over the run. docs/warp.md: the plan this serves.
    """
    import time

    from m2r_gym.control import make_controller
    from m2r_gym.envs.physics import MJ_STEP, run_substeps
    from m2r_gym.robot.sampling import sample_assembly
    from m2r_gym.sim.hardware import Hardware, hardware_buffers
    from m2r_gym.util.timing import iqr, record

    wp, _ = require_warp()
    p = default_params()
    rng = np.random.default_rng(seed)
    asm = sample_assembly(rng, n_modules=(n_modules, n_modules), locked_terminal=True)
    S, dt = 20, 1e-3

    def refs(e: int, n: int) -> tuple[np.ndarray, ...]:
        t = (e * S + np.arange(S)) * dt
        arg = 2 * np.pi * 0.5 * t[:, None] + np.arange(n)[None, :]
        return t, 0.3 * np.sin(arg), 0.3 * np.pi * np.cos(arg), -0.3 * np.pi**2 * np.sin(arg)

    out = []
    for W in worlds:
        spec = [World(coulomb=float(rng.uniform(0, 0.3)), viscous=float(rng.uniform(0, 0.2)),
                      payload=float(rng.uniform(0.01, 0.1)), mass_spread=0.1, seed=k,
                      disturbance=(float(rng.uniform(0, 0.2)), float(rng.uniform(0.5, 2)), 0.0))
                for k in range(W)]  # fmt: skip
        t0 = time.perf_counter()
        batch, ctrl_of, dyns = batch_for_assemblies(asm, spec, p, device)
        c = make_controller(law)
        c.reset(dyns[0], dt)
        dev_law = DeviceLaw(batch, c, ctrl_of, p.q_limit)
        n = dyns[0].n_joints
        dist = np.stack([w.torque(refs(0, n)[0]) for w in spec])
        dev_law.substeps(*refs(0, n)[1:], dist, first=True)  # compiles (or loads) the kernels, captures a graph
        wp.synchronize_device(batch.device)
        setup = time.perf_counter() - t0
        m = world_plants(asm, spec[:1], p)[0]  # the CPU reference: world 0 through the env's compiled loop
        cpu_ctrl = make_controller(law)
        cpu_ctrl.reset(dyns[0], dt)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        joints = np.arange(n)  # a fixed base, rigid mates: the joints are qpos itself
        hw, noise = hardware_buffers(Hardware(), d.qpos, d.qvel, joints, joints, 0, dt), np.zeros((S, n))  # ideal
        tau_base, deviation = np.zeros(n), 0.0
        dev_times, cpu_times = [], []
        for r in range(repeats):
            t_dev = t_cpu = 0.0
            for e in range(env_steps):
                step = 1 + r * env_steps + e
                t, q_d, qd_d, qdd_d = refs(step, n)
                if r == 0 and e == 0:  # world 0 from the device's state, so both sides run the same episode on
                    qpos, qvel = batch.state()
                    d.qpos[:], d.qvel[:] = qpos[0], qvel[0]
                    cpu_ctrl.theta[:] = dev_law.theta[0]
                tic = time.perf_counter()
                dev_law.substeps(q_d, qd_d, qdd_d, np.stack([w.torque(t) for w in spec]))
                wp.synchronize_device(batch.device)
                t_dev += time.perf_counter() - tic
                tic = time.perf_counter()
                args = (*cpu_ctrl.kernel_args(), d.qpos, d.qvel, d.qacc, d.ctrl, d.qfrc_applied, q_d, qd_d, qdd_d, q_d,
                        qd_d)  # fmt: skip
                run_substeps(MJ_STEP, m._address, d._address, True, *args, spec[0].torque(t), np.zeros(n),
                             np.zeros(n), cpu_ctrl.tau_max, p.q_limit, ctrl_of[0], cpu_ctrl.tau, tau_base,
                             np.zeros(1, bool), np.zeros(6), hw, noise)  # fmt: skip
                t_cpu += time.perf_counter() - tic
                deviation = max(deviation, float(np.abs(batch.state()[0][0] - d.qpos).max()))
            dev_times.append(env_steps * S * dt * W / t_dev)
            cpu_times.append(env_steps * S * dt / t_cpu)
        dev_rate, cpu_rate = float(np.median(dev_times)), float(np.median(cpu_times))
        out.append(record(
            f"MuJoCo Warp Track physics ({law} law on the device, {n_modules} modules, {W} worlds, "
            f"{batch.device}), simulated s/s", dev_rate, "sim s/s",
            f"CPU MuJoCo run_substeps, same assembly, one core: {cpu_rate:.3g} sim s/s; ratio > 1: device faster",
            cpu_rate, iqr(dev_times),
            {"worlds": W, "env_steps": env_steps * repeats, "substeps": S, "setup_s": setup,
             "max_q_deviation_world0_rad": deviation, "cpu_spread": iqr(cpu_times)}))  # fmt: skip
        print(f"{out[-1]['name']}: {dev_rate:.4g} (CPU one core {cpu_rate:.4g}; ratio {out[-1]['ratio']:.3g}); "
              f"setup {setup:.1f} s; max |q_dev - q_cpu| (world 0) {deviation:.2g} rad")  # fmt: skip
    return out


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m m2r_gym.experimental.warp [--device cuda:0] [--worlds 1 64 1024] [--json FILE]``:
    :func:`bench_device_law`."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m m2r_gym.experimental.warp", description=bench_device_law.__doc__)
    ap.add_argument("--device", default=None, help="Warp device (default: Warp's default, a GPU if there is one)")
    ap.add_argument("--modules", type=int, default=6)
    ap.add_argument("--worlds", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--env-steps", type=int, default=25, help="env steps per repeat (20 physics steps each)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--law", default="adaptive", choices=["adaptive", "computed_torque", "pd"])
    ap.add_argument("--json", default=None, help="write the records here")
    args = ap.parse_args(argv)
    records = bench_device_law(args.modules, args.worlds, args.env_steps, args.repeats, args.device, args.law)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(records, f, indent=1)


if __name__ == "__main__":
    main()
