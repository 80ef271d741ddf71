"""Hardware effects of the physical modules that the ideal MuJoCo plant lacks, hidden from the controller.

The paper: "In the actual experiment, more mechanistic interferences are needed to be considered such as the
increment in the torque caused by the friction, the mechanical and communicational delay, the vibration
caused by the two adjacent modules to be unstably locked and the decrease in the control performance caused by
the system modeling errors." Friction and modelling errors live in :mod:`m2r_gym.sim.plant`; this module adds:

* a **control delay**: the torque computed at physics step ``k`` is applied at ``k + d_c``;
* a **sensor delay**: the joint state read at step ``k`` is the state of step ``k − d_s``;
* **encoders**: angle readings quantised to ``encoder_resolution`` rad with Gaussian noise, and the joint
  velocity derived from them as a servo driver does (backward difference, first-order low-pass at
  :data:`VELOCITY_CUTOFF_HZ`) instead of read exactly;
* **motor limits**: torque ripple ``τ · (1 + r sin(N q + φ))`` (``N`` = :data:`RIPPLE_CYCLES` per output
  revolution, ``φ`` drawn per joint) and a torque-speed limit ``|τ| ≤ τ_max (1 − k_ω |q̇|)``;
* **connector compliance**: every mate between two modules a hidden, lightly damped 3-axis spring instead of
  a weld (:func:`m2r_gym.sim.plant.build_plant`), so adjacent modules vibrate against each other.

An episode's effects are one :class:`Hardware` value drawn from the env's ranges (:func:`draw_hardware`);
:func:`hardware_buffers` makes the state the compiled physics loop keeps between physics steps, and
:func:`read_sensors` / :func:`actuate` are the loop's two halves of the hardware. With every effect off the
loop is the ideal plant, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from functools import cached_property

import numpy as np
from numba import njit

RIPPLE_CYCLES = 36  #: torque-ripple periods per output revolution (a modelling choice: a cogging-like ripple)
#: the driver's low-pass on velocities differentiated from encoder angles [Hz]; at 50 Hz its lag makes the
#: tuned adaptive controller oscillate (a limit cycle), at 200 Hz it tracks (docs/envs.md)
VELOCITY_CUTOFF_HZ = 200.0
ENCODER_12_BIT, ENCODER_14_BIT = 2 * math.pi / 4096, 2 * math.pi / 16384  #: one count of such encoders [rad]

# the loop's hardware parameters, one float array (indices below)
CONTROL_DELAY, SENSOR_DELAY, RESOLUTION, RIPPLE, TORQUE_SPEED, VELOCITY_ALPHA, DERIVED, IDEAL, DT = range(9)
N_PARAMS = 9


@dataclass(frozen=True)
class Hardware:
    """One episode's hardware effects (drawn per episode, hidden from the controller); zero: off."""

    control_delay: int = 0  #: physics steps from computing a torque to applying it
    sensor_delay: int = 0  #: physics steps from a joint state to its reading
    encoder_resolution: float = 0.0  #: one encoder count [rad] (0: continuous readings)
    encoder_noise: float = 0.0  #: standard deviation of the noise on an angle reading [rad]
    torque_ripple: float = 0.0  #: relative amplitude ``r`` of the torque ripple
    torque_speed: float = 0.0  #: ``k_ω``: the fraction of ``τ_max`` lost per rad/s of joint speed [s/rad]
    mate_frequency: float = 0.0  #: each mate a hidden 3-axis hinge spring that rings at this [Hz] (0: rigid)
    mate_damping: float = 0.0  #: ... with this damping ratio
    ripple_phase: tuple[float, ...] = ()  #: ``φ`` of each joint's ripple (drawn with the assembly)

    @cached_property  # read at every env step
    def ideal(self) -> bool:
        """Whether every effect is off (the loop then runs the ideal plant's code path)."""
        return replace(self, ripple_phase=()) == Hardware()

    @property
    def derived_velocity(self) -> bool:
        """Whether velocities are differentiated from (quantised or noisy) angle readings."""
        return self.encoder_resolution > 0 or self.encoder_noise > 0


#: the env options (ranges) of each effect, by :class:`Hardware` field
RANGE_OPTIONS = {f.name: f"{f.name}_range" for f in fields(Hardware) if f.name != "ripple_phase"}
INTEGER_EFFECTS = ("control_delay", "sensor_delay")

#: ``realism="paper"``: plausible values for the physical modules (docs/envs.md gives the sources)
REALISM_PRESETS: dict[str, dict[str, tuple[float, float]]] = {
    "paper": {
        "control_delay_range": (1, 3),  # a command over the module bus: 1–3 ms
        "sensor_delay_range": (1, 2),  # an encoder read over the same bus: 1–2 ms
        "encoder_resolution_range": (ENCODER_14_BIT, ENCODER_12_BIT),  # 14- to 12-bit magnetic encoders
        "encoder_noise_range": (0.0, 5e-4),  # within one count
        "torque_ripple_range": (0.02, 0.05),  # 2–5 % of the torque
        "torque_speed_range": (0.02, 0.05),  # 4–10 % less torque at 2 rad/s
        "mate_frequency_range": (30.0, 60.0),  # a latched connector's first mode, module on module
        "mate_damping_range": (0.2, 0.4),  # lightly damped: the mates ring ("unstably locked")
    }
}


STREAMS = (*RANGE_OPTIONS, "ripple_phase", "noise")  #: the hardware's random streams, one per use


def hardware_streams(rng: np.random.Generator) -> dict[str, np.random.Generator]:
    """An episode's hardware random streams (:data:`STREAMS`), spawned from ``rng`` without drawing from it: the
    rest of the episode (assembly, references, friction, ...) is the same with and without hardware effects,
    and switching one effect off changes no other effect's draw."""
    return dict(zip(STREAMS, rng.spawn(len(STREAMS)), strict=True))


def draw_hardware(streams: Mapping[str, np.random.Generator], ranges: Mapping[str, tuple[float, float]]) -> Hardware:
    """An episode's effects, each uniform over its range (``ranges``: option name → ``(lo, hi)``; delays are
    whole physics steps, drawn as integers in ``[lo, hi]``), each from its own stream of
    :func:`hardware_streams`. The ripple's phases come with the assembly (:func:`with_ripple_phases`)."""
    values = {}
    for name, option in RANGE_OPTIONS.items():
        lo, hi = ranges[option]
        if name in INTEGER_EFFECTS:
            values[name] = int(streams[name].integers(int(lo), int(hi) + 1))
        else:
            values[name] = float(streams[name].uniform(lo, hi))
    return Hardware(**values)


def with_ripple_phases(hw: Hardware, n: int, rng: np.random.Generator | None) -> Hardware:
    """``hw`` with a ripple phase for each of ``n`` joints, uniform in [0, 2π) from ``rng`` (zeros without a
    ripple)."""
    if hw.torque_ripple == 0:
        return replace(hw, ripple_phase=(0.0,) * n)
    return replace(hw, ripple_phase=tuple(float(x) for x in rng.uniform(0, 2 * np.pi, n)))


def hardware_buffers(hw: Hardware, qpos: np.ndarray, qvel: np.ndarray, joint_qpos: np.ndarray,
                     joint_qvel: np.ndarray, base: int, dt: float) -> tuple:  # fmt: skip
    """The loop's hardware state at the start of an episode in state ``(qpos, qvel)``, the joints at
    ``joint_qpos``/``joint_qvel`` (the plant's indices, in the controller's order) after a base of ``base``
    position coordinates (7: a free joint; 0): ``(params, q_hist, qd_hist, cmd_hist, reading, q_meas,
    qd_meas, clock, joint_qpos, joint_qvel)``; ``q_meas, qd_meas`` are the controller's state, base then joints.

    The sensor history starts full of the initial state and the command history full of zeros (no torque
    reaches the motors before the first command has crossed the delay); ``reading`` rows are the angle
    reading, the previous one, the velocity reading and each joint's ripple phase.
    """
    params = np.zeros(N_PARAMS)
    params[CONTROL_DELAY], params[SENSOR_DELAY] = hw.control_delay, hw.sensor_delay
    params[RESOLUTION], params[RIPPLE], params[TORQUE_SPEED] = hw.encoder_resolution, hw.torque_ripple, hw.torque_speed
    w = 2 * math.pi * VELOCITY_CUTOFF_HZ * dt
    params[VELOCITY_ALPHA] = w / (1 + w)  # the discrete first-order low-pass
    params[DERIVED], params[IDEAL], params[DT] = float(hw.derived_velocity), float(hw.ideal), dt
    n, vbase = len(joint_qpos), base - 1 if base else 0  # a free joint: 7 position, 6 velocity coordinates
    q, qd = qpos[joint_qpos], qvel[joint_qvel]
    q_hist = np.tile(q, (hw.sensor_delay + 1, 1))
    qd_hist = np.tile(qd, (hw.sensor_delay + 1, 1))
    cmd_hist = np.zeros((hw.control_delay + 1, n))
    reading = np.zeros((4, n))
    reading[0], reading[1], reading[2] = q, q, qd
    if hw.ripple_phase:
        reading[3] = hw.ripple_phase
    q_meas, qd_meas = np.concatenate([qpos[:base], q]), np.concatenate([qvel[:vbase], qd])
    return (params, q_hist, qd_hist, cmd_hist, reading, q_meas, qd_meas, np.zeros(1, np.int64),
            np.asarray(joint_qpos, np.int64), np.asarray(joint_qvel, np.int64))  # fmt: skip


def remap_hardware(hw: Hardware, buffers: tuple, keep: list[int | None], qpos: np.ndarray, qvel: np.ndarray,
                   joint_qpos: np.ndarray, joint_qvel: np.ndarray, base: int,
                   rng: np.random.Generator) -> tuple[Hardware, tuple]:  # fmt: skip
    """``(hw, buffers)`` after the joints changed (``keep[i]``: new joint ``i``'s old index, or ``None`` for a
    joint that appeared): a kept joint keeps its delay lines, readings and ripple phase; a new one starts as
    at an episode's start, in state ``(qpos, qvel)`` of the new plant (its ripple phase drawn from ``rng``)."""

    def phase(k: int | None) -> float:
        if k is not None:
            return hw.ripple_phase[k]
        return float(rng.uniform(0, 2 * np.pi)) if hw.torque_ripple > 0 else 0.0

    phases = tuple(phase(k) for k in keep)
    hw = replace(hw, ripple_phase=phases)
    fresh = hardware_buffers(hw, qpos, qvel, joint_qpos, joint_qvel, base, buffers[0][DT])
    for new, old in zip(fresh[1:5], buffers[1:5], strict=True):  # q_hist, qd_hist, cmd_hist, reading: columns by joint
        for i, k in enumerate(keep):
            if k is not None:
                new[:, i] = old[:, k]
    fresh[4][3] = phases
    fresh[7][0] = buffers[7][0]  # the clock runs on
    return hw, fresh


@njit(cache=True, nogil=True)
def read_sensors(hw, qpos, qvel, noise):
    """The joint state the controller reads at this physics step, ``(q, q̇)`` in the law's layout (a free base's
    coordinates exact): the state ``sensor_delay`` steps ago, its angles quantised and noisy (``noise``: this
    step's, one per joint) and, for such angles, the velocity the driver estimates from them."""
    params, q_hist, qd_hist, _, reading, q_meas, qd_meas, clock, jq, jv = hw
    n = q_hist.shape[1]
    nqb, nvb = q_meas.shape[0] - n, qd_meas.shape[0] - n
    rows, k = q_hist.shape[0], clock[0]
    now, src = k % rows, (k + 1) % rows  # src: the row written sensor_delay steps ago
    res, alpha, derived = params[RESOLUTION], params[VELOCITY_ALPHA], params[DERIVED] > 0.5
    for j in range(nqb):
        q_meas[j] = qpos[j]
    for j in range(nvb):
        qd_meas[j] = qvel[j]
    for j in range(n):
        q_hist[now, j], qd_hist[now, j] = qpos[jq[j]], qvel[jv[j]]
        q = q_hist[src, j] + noise[j]
        if res > 0:
            q = np.round(q / res) * res
        if derived:
            reading[2, j] += alpha * ((q - reading[0, j]) / params[DT] - reading[2, j])
        else:
            reading[2, j] = qd_hist[src, j]
        reading[1, j], reading[0, j] = reading[0, j], q
        q_meas[nqb + j], qd_meas[nvb + j] = q, reading[2, j]
    return q_meas, qd_meas


@njit(cache=True, nogil=True)
def actuate(hw, j, u, q, qd, tau_max):
    """The torque joint ``j``'s motor applies when commanded ``u`` now (at true angle ``q``, speed ``qd``):
    the command of ``control_delay`` steps ago, with the ripple, within the torque-speed limit. Call it for
    every joint of a physics step, then :func:`tick`."""
    params, cmd_hist, reading, clock = hw[0], hw[3], hw[4], hw[7]
    rows = cmd_hist.shape[0]
    cmd_hist[clock[0] % rows, j] = u
    a = cmd_hist[(clock[0] + 1) % rows, j]  # the command written control_delay steps ago
    ripple, k_w = params[RIPPLE], params[TORQUE_SPEED]
    if ripple > 0:
        a *= 1.0 + ripple * np.sin(RIPPLE_CYCLES * q + reading[3, j])
    if k_w > 0:
        limit = tau_max * max(0.0, 1.0 - k_w * abs(qd))
        a = min(max(a, -limit), limit)
    return a


@njit(cache=True, nogil=True)
def previous_command(hw, j):
    """Joint ``j``'s command of the previous physics step (before :func:`actuate` of this one)."""
    cmd_hist, clock = hw[3], hw[7]
    return cmd_hist[(clock[0] - 1) % cmd_hist.shape[0], j]


@njit(cache=True, nogil=True)
def tick(hw) -> None:
    """Advance the hardware's clock by one physics step."""
    hw[7][0] += 1
