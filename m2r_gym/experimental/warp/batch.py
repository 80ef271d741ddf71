"""W worlds of one model structure in MuJoCo Warp: one model with its per-world fields batched, one data.

``warp`` and ``mujoco_warp`` are imported on first use (:func:`require_warp`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import mujoco
import numpy as np

from m2r_gym.dynamics import GeneratedDynamics, generate
from m2r_gym.experimental.warp.worlds import World, actuator_permutation, batched_fields, world_plants
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.plant import actuator_order

INSTALL = "pip install mujoco-warp"  #: what brings ``mujoco_warp`` and ``warp`` (``warp-lang``)


def require_warp() -> tuple[ModuleType, ModuleType]:
    """``(warp, mujoco_warp)``, imported now; an ``ImportError`` naming the install if either is missing."""
    try:
        import mujoco_warp
        import warp
    except ImportError as exc:
        raise ImportError(f"m2r_gym.experimental.warp needs MuJoCo Warp: {INSTALL} ({exc})") from exc
    return warp, mujoco_warp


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
    return dataclasses.fields(mjw.Model)


def batch_for_assemblies(
    assemblies: Assembly | Sequence[Assembly],
    worlds: Sequence[World],
    params: ModuleParams | None = None,
    device: str | None = None,
) -> tuple[WarpBatch, np.ndarray, list[GeneratedDynamics]]:
    """A fixed-base :class:`WarpBatch` of the worlds, world ``w`` on ``assemblies[w]`` (or all on one assembly;
    several must share :func:`structure_key`); returns it, each world's ``ctrl`` index of each joint
    ``(W, n)`` and each world's nominal equations (:func:`m2r_gym.dynamics.generate`)."""
    p = default_params() if params is None else params
    asms = [assemblies] * len(worlds) if isinstance(assemblies, Assembly) else list(assemblies)
    if len(asms) != len(worlds):
        raise ValueError(f"assemblies: expected one or {len(worlds)}, got {len(asms)}")
    models = [world_plants(a, [w], p, "fixed")[0] for a, w in zip(asms, worlds, strict=True)]
    dyns = [generate(a, p, "fixed") for a in asms]
    ctrl_of = np.stack([actuator_order(m, d.dof_modules) for m, d in zip(models, dyns, strict=True)])
    return WarpBatch(models, device), ctrl_of, dyns
