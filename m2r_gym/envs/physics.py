"""The compiled physics loop: ``substeps`` MuJoCo steps at 1 kHz with the base controller at each.

One call per agent step runs the control law (:func:`m2r_gym.control.laws.control_law`), saturation,
the disturbance and ``mj_step`` — called through its address in MuJoCo's shared library on the MjModel/MjData
that the Python bindings own — without returning to Python between physics steps.
"""

from __future__ import annotations

import ctypes
import glob
import os

import mujoco
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from m2r_gym.control.laws import control_law
from m2r_gym.sim.hardware import IDEAL, actuate, previous_command, read_sensors, tick
from m2r_gym.sim.stability import blown_up


def _load_mj_step() -> tuple[ctypes.CDLL, int]:
    """MuJoCo's shared library (kept loaded) and the address of its ``mj_step``."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        found = sorted(glob.glob(os.path.join(folder, pattern)))
        if found:
            lib = ctypes.CDLL(found[0])
            return lib, ctypes.cast(lib.mj_step, ctypes.c_void_p).value
    raise ImportError(f"m2r_gym: cannot find the MuJoCo shared library in {folder}")


_LIBMUJOCO, MJ_STEP = _load_mj_step()  # MJ_STEP: an address, passed at every call (never cached in compiled code)


@intrinsic
def _call_mj_step(typingctx, fn, m, d):
    """``mj_step(m, d)`` through the function address ``fn`` (all three plain integers).

    An integer is cheap for numba's dispatcher to type at every call, unlike a ctypes function object, and
    unlike a global function pointer it is not frozen into the on-disk cache, where it would outlive the
    process that loaded the library.
    """
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        step = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [ptr, ptr]).as_pointer())
        builder.call(step, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True, error_model="numpy", nogil=True)  # nogil: a vector env steps its envs in threads
def run_substeps(mj_step, m_ptr, d_ptr, has_law, kind, gains, topo, links, out, ws, theta, scratch,
                 qpos, qvel, qacc, ctrl, qfrc_applied, q_d, qd_d, qdd_d, q_task, qd_task, disturbance, residual,
                 feedforward, tau_max, q_limit, ctrl_of, tau, tau_base, first, sums, hw, noise) -> bool:  # fmt: skip
    """Step the plant ``len(disturbance)`` times; returns whether it blew up (then it stops early).

    ``qpos, qvel`` are MuJoCo's whole state; ``hw`` is the hardware's state
    (:func:`m2r_gym.sim.hardware.hardware_buffers`: among it the joints' plant coordinates, which hidden connector
    hinges may separate), ``noise`` each physics step's angle-reading noise. The disturbance acts on the
    joints only.

    Per step: the law on what the sensors read (:func:`~m2r_gym.sim.hardware.read_sensors`; the true state on
    ideal hardware), ``τ_base = sat(law(q, q̇, reference))``, the command
    ``u = sat(τ_base + residual + feedforward·sign(q̇_d))``, what the motors make of it
    (:func:`~m2r_gym.sim.hardware.actuate`) into ``ctrl``, the disturbance into ``qfrc_applied``, ``mj_step``.
    ``q_d, q̇_d, q̈_d`` are what the law tracks, ``q_task, q̇_task`` the task's reference that the errors are
    measured against (the same arrays, unless the agent moves the law's reference: Track-v0's
    ``residual="reference"``).
    ``sums`` accumulates ``Σ e², Σ ė², Σ u²`` (true tracking errors), ``Σ (Δu)²``, the change of the command
    from one physics step to the next (from the second step of an episode on: ``first[0]`` marks the episode's
    first call; an array, so that an env can pass the same argument tuple at every step), for the chattering
    criterion of ``m2r tune``, ``Σ |τ q̇|``, the motors' mechanical power, and ``max |e|`` (the tracking error at
    the physics steps, state and reference at one time): six entries.
    """
    n = residual.shape[0]
    jq, jv = hw[8], hw[9]  # the joints' plant coordinates (hidden connector hinges may sit between them)
    hinges = qpos.shape[0] - (hw[5].shape[0] - n)  # every coordinate after the base: joints and mate hinges
    ideal = hw[0][IDEAL] > 0.5
    first_call = first[0]
    for i in range(disturbance.shape[0]):
        if blown_up(qpos, qvel, qacc, hinges, q_limit):
            return True
        q, qd = (qpos, qvel) if ideal else read_sensors(hw, qpos, qvel, noise[i])
        if has_law:
            control_law(kind, gains, topo, links, out, ws, theta, scratch, q, qd, q_d[i], qd_d[i], qdd_d[i], tau)
        for j in range(n):
            base = min(max(tau[j], -tau_max), tau_max) if has_law else 0.0
            tau_base[j] = base
            u = min(max(base + residual[j] + feedforward[j] * np.sign(qd_d[i, j]), -tau_max), tau_max)
            if not (first_call and i == 0):
                du = u - previous_command(hw, j)
                sums[3] += du * du
            applied = actuate(hw, j, u, qpos[jq[j]], qvel[jv[j]], tau_max)
            ctrl[ctrl_of[j]] = applied
            e, ed = q_task[i, j] - qpos[jq[j]], qd_task[i, j] - qvel[jv[j]]
            sums[0] += e * e
            sums[5] = max(sums[5], abs(e))
            sums[1] += ed * ed
            sums[2] += u * u
            sums[4] += abs(applied * qvel[jv[j]])
            qfrc_applied[jv[j]] = disturbance[i]
        tick(hw)
        _call_mj_step(mj_step, m_ptr, d_ptr)
    return blown_up(qpos, qvel, qacc, hinges, q_limit)


@njit(cache=True, nogil=True)
def run_many(calls, unstable) -> None:
    """:func:`run_substeps` of each argument tuple in ``calls`` (a tuple or a numba typed list of them, one
    per env, all of one type), one after the other and without the GIL; ``unstable[i]``: whether call ``i``
    blew up.

    One thread of a vector env steps its share of the envs in one such call over a typed list
    (:func:`m2r_gym.envs.worker.typed_calls`): no return to Python, no GIL handoff between envs.
    """
    for i in range(len(calls)):
        unstable[i] = run_substeps(*calls[i])
