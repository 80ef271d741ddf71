"""``m2r bench dynamics``: generated ``M + C + G`` and inverse dynamics vs Pinocchio and MuJoCo, same model.

``M + C + G`` is compared two ways, both against Pinocchio's cheapest way to get the three terms, three
calls ``crba`` + ``computeCoriolisMatrix`` + ``computeGeneralizedGravity`` (:data:`PIN_MCG`):

* **3 calls vs 3 calls**: our ``mass_matrix`` + ``coriolis_matrix`` + ``gravity`` (like for like; each
  call computes its term alone: three compiled kernels, one per term);
* **fused**: our one call ``terms()``. Pinocchio has no single call that returns ``C``: its fused
  ``computeAllTerms`` gives ``M``, the nonlinear effects and ``g`` (plus Jacobians, centre-of-mass and
  centroidal terms) but not ``C``, so its closest fused route is ``computeAllTerms`` +
  ``computeCoriolisMatrix``; the suite times that route too (a record against the three calls) and it
  costs more than the three calls, so the three calls stay the reference of the fused figure.

The batched figures (``terms_batch``, ``inverse_dynamics_batch`` over ``B`` states) are per state, against
Pinocchio called state by state; ``terms_batch`` is timed in one thread (its default) and shared between
two threads (``threads=2``, this machine's two cores).

Every ratio is our time ÷ the reference's (ratio < 1: ours faster).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numba import njit

from m2r_gym.dynamics.kernels import coriolis_matrix_into, gravity_into, mass_matrix_into, rnea_into
from m2r_gym.robot.sampling import sample_assembly
from m2r_gym.sim.model import build_mjspec
from m2r_gym.util.timing import (
    FUSED,
    LOWER_IS_FASTER,
    PIN_ALL,
    PIN_MCG,
    THREE,
    median_record,
    timeit,
    timeit_interleaved,
)

US = 1e6
LOOP = 200  # kernel calls per timed call of the compiled loop


@njit(cache=True)
def _rnea_loop(model, q, qd, qdd, data):
    """The inverse-dynamics kernel called ``LOOP`` times from compiled code: its cost without the call from Python."""
    status = 0
    for _ in range(LOOP):
        status |= rnea_into(model, q, qd, qdd, data)
    return status


@njit(cache=True)
def _mcg_loop(model, q, qd, data):
    """The three separate kernels (``M``, ``C``, ``G``) called ``LOOP`` times from compiled code."""
    status = 0
    for _ in range(LOOP):
        status |= (
            mass_matrix_into(model, q, data) | coriolis_matrix_into(model, q, qd, data) | gravity_into(model, q, data)
        )
    return status


@njit("int64(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1])", cache=True)
def _empty(model, q, qd, qdd, data):
    """Nothing, with inverse dynamics' five array arguments: the cost of a call from Python into numba."""
    return 0


def dynamics_case(n_modules: int, seed: int) -> dict[str, Any]:
    """One fixed-base assembly of ``n_modules`` as our generated model, Pinocchio's and MuJoCo's."""
    import pinocchio as pin

    from m2r_gym.dynamics import generate
    from m2r_gym.sim.model import build_model, export_mjcf

    rng = np.random.default_rng(seed)
    asm = sample_assembly(rng, n_modules=n_modules)
    dyn = generate(asm)
    with tempfile.TemporaryDirectory() as tmp:
        pm = pin.buildModelFromMJCF(str(export_mjcf(asm, Path(tmp) / "m.xml")))
    model = build_model(asm)
    q, qd, qdd = rng.uniform(-1, 1, dyn.nq), rng.normal(size=dyn.nv), rng.normal(size=dyn.nv)
    # Pinocchio's joint order may differ from MuJoCo's: feed it the same state, permuted by joint name
    idx_q = [pm.joints[pm.getJointId(f"m{m}_joint")].idx_q for m in dyn.dof_modules]
    qp, vp, ap = np.zeros(pm.nq), np.zeros(pm.nv), np.zeros(pm.nv)
    qp[idx_q], vp[idx_q], ap[idx_q] = q, qd, qdd
    return {"asm": asm, "dyn": dyn, "data": dyn.create_data(), "pm": pm, "pd": pm.createData(), "model": model,
            "mjdata": mujoco.MjData(model), "q": q, "qd": qd, "qdd": qdd, "qp": qp, "vp": vp, "ap": ap,
            "idx_q": idx_q}  # fmt: skip


def dynamics_timings(
    c: dict[str, Any], repeats: int, inner: int = 200, alternatives: bool = False
) -> dict[str, np.ndarray]:
    """Microseconds per call of each dynamics computation on one case, all measured in this run.

    ``alternatives``: also time Pinocchio's fused route to M, C, G (``computeAllTerms`` +
    ``computeCoriolisMatrix``), key ``pin_allterms_coriolis``.
    """
    import pinocchio as pin

    dyn, data, pm, pd, q, qd, qdd = c["dyn"], c["data"], c["pm"], c["pd"], c["q"], c["qd"], c["qdd"]
    qp, vp, ap, model, mjd = c["qp"], c["vp"], c["ap"], c["model"], c["mjdata"]
    M = np.zeros((model.nv, model.nv))
    mjd.qpos[:], mjd.qvel[:], mjd.qacc[:] = q, qd, qdd

    def pin_mcg() -> None:
        pin.crba(pm, pd, qp)
        pin.computeCoriolisMatrix(pm, pd, qp, vp)
        pin.computeGeneralizedGravity(pm, pd, qp)

    def pin_allterms_coriolis() -> None:
        pin.computeAllTerms(pm, pd, qp, vp)  # M, nle, g (and Jacobians, CoM, centroidal terms); no C
        pin.computeCoriolisMatrix(pm, pd, qp, vp)

    def ours_mcg() -> None:
        dyn.mass_matrix(q, data)
        dyn.coriolis_matrix(q, qd, data)
        dyn.gravity(q, data)

    def mujoco_m() -> None:
        mujoco.mj_forward(model, mjd)
        mujoco.mj_fullM(model, mjd, M)

    fns = {
        "pin_mcg": pin_mcg,
        "ours_mcg": ours_mcg,
        "ours_terms": lambda: dyn.terms(q, qd, data),
        "pin_rnea": lambda: pin.rnea(pm, pd, qp, vp, ap),
        "ours_rnea": lambda: dyn.inverse_dynamics(q, qd, qdd, data),
        "mujoco_fwd_fullm": mujoco_m,
        "mujoco_inverse": lambda: mujoco.mj_inverse(model, mjd),
    }
    if alternatives:
        fns["pin_allterms_coriolis"] = pin_allterms_coriolis
    # interleaved batches: a burst of load on the machine hits ours and the references alike
    t = timeit_interleaved(fns, repeats=repeats, inner=inner)
    return {k: v * US for k, v in t.items()}


BATCH = 1000  # states per batched call


def batch_timings(c: dict[str, Any], repeats: int, batch: int = BATCH) -> dict[str, np.ndarray]:
    """Microseconds per state: our batched ``terms_batch`` (1 thread; ``ours_terms_2``: 2 threads) and
    ``inverse_dynamics_batch`` over ``batch`` random states, and Pinocchio's 3 calls / ``rnea`` called state by
    state over the same states (interleaved)."""
    import pinocchio as pin

    dyn, pm, pd = c["dyn"], c["pm"], c["pd"]
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-1, 1, (batch, dyn.nq)), rng.normal(size=(batch, dyn.nv)), rng.normal(size=(batch, dyn.nv))
    qp, vp, ap = (np.zeros((batch, pm.nq)) for _ in range(3))
    qp[:, c["idx_q"]], vp[:, c["idx_q"]], ap[:, c["idx_q"]] = q, qd, qdd  # Pinocchio's joint order

    def pin_mcg() -> None:
        for k in range(batch):
            pin.crba(pm, pd, qp[k])
            pin.computeCoriolisMatrix(pm, pd, qp[k], vp[k])
            pin.computeGeneralizedGravity(pm, pd, qp[k])

    def pin_rnea() -> None:
        for k in range(batch):
            pin.rnea(pm, pd, qp[k], vp[k], ap[k])

    fns = {"pin_mcg": pin_mcg, "ours_terms": lambda: dyn.terms_batch(q, qd),
           "ours_terms_2": lambda: dyn.terms_batch(q, qd, threads=2), "pin_rnea": pin_rnea,
           "ours_rnea": lambda: dyn.inverse_dynamics_batch(q, qd, qdd)}  # fmt: skip
    t = timeit_interleaved(fns, repeats=repeats, warmup=1)
    return {k: v * US / batch for k, v in t.items()}


def bench_dynamics(n_modules: int = 6, repeats: int = 30, seed: int = 6) -> list[dict[str, Any]]:
    """The headline dynamics ratios on one ``n_modules`` assembly, and the cost of generating its equations."""
    from m2r_gym.dynamics import generate

    c = dynamics_case(n_modules, seed)
    t = dynamics_timings(c, repeats, alternatives=True)
    tag = f"({n_modules} modules)"
    ms = 1e3
    t_gen = timeit(lambda: generate(c["asm"]), repeats=repeats, inner=5) * ms
    t_build = timeit(lambda: build_mjspec(c["asm"]).compile(), repeats=repeats, inner=5) * ms
    args = (c["dyn"].model_buffer, c["q"], c["qd"], c["qdd"], c["data"].buffer)
    _rnea_loop(*args)
    t_kernel = timeit(lambda: _rnea_loop(*args), repeats=repeats, inner=20) * US / LOOP
    t_call = timeit(lambda: _empty(*args), repeats=repeats, inner=200) * US
    _mcg_loop(*args[:3], args[4])
    t_mcg_kernels = timeit(lambda: _mcg_loop(*args[:3], args[4]), repeats=repeats, inner=20) * US / LOOP
    tb = batch_timings(c, max(3, repeats // 6))
    pin_mcg = f"{PIN_MCG}; {LOWER_IS_FASTER}"
    rnea = f"Pinocchio rnea; {LOWER_IS_FASTER}"
    return [
        median_record(f"{FUSED} {tag}", t["ours_terms"], "us", pin_mcg, t["pin_mcg"]),
        median_record(f"{THREE} {tag}", t["ours_mcg"], "us", pin_mcg, t["pin_mcg"]),
        # where the 3 calls' time goes: the three kernels alone, called from compiled code
        median_record(f"M+C+G, 3 calls' kernels in a compiled loop {tag}", t_mcg_kernels, "us", pin_mcg, t["pin_mcg"]),
        # why the 3 calls are Pinocchio's closest to a fused call: its fused computeAllTerms (+ C) costs more
        median_record(
            f"{PIN_ALL} {tag}",
            t["pin_allterms_coriolis"],
            "us",
            f"{PIN_MCG}; ratio > 1: the 3 calls are cheaper",
            t["pin_mcg"],
        ),
        median_record(f"inverse dynamics {tag}", t["ours_rnea"], "us", rnea, t["pin_rnea"]),
        # MuJoCo computes more than the figure (collisions, constraints, forward dynamics) and no C matrix
        median_record(
            f"M+C+G, fused terms() vs MuJoCo {tag}",
            t["ours_terms"],
            "us",
            f"MuJoCo mj_forward+mj_fullM (whole forward pass, no C matrix); {LOWER_IS_FASTER}",
            t["mujoco_fwd_fullm"],
        ),
        median_record(
            f"inverse dynamics vs MuJoCo {tag}",
            t["ours_rnea"],
            "us",
            f"MuJoCo mj_inverse (with its position and velocity stages); {LOWER_IS_FASTER}",
            t["mujoco_inverse"],
        ),
        median_record(
            f"generate() {tag}", t_gen, "ms", f"MjSpec build+compile of the same assembly; {LOWER_IS_FASTER}", t_build
        ),
        # where inverse dynamics' time goes: the kernel itself, and passing its arguments from Python
        median_record(f"inverse dynamics, kernel in a compiled loop {tag}", t_kernel, "us", rnea, t["pin_rnea"]),
        median_record("call into numba, 5 arrays, empty body", t_call, "us", rnea, t["pin_rnea"]),
        # batches: one call for BATCH states against Pinocchio called state by state (per state)
        median_record(
            f"M+C+G, terms_batch per state (B = {BATCH}, 1 thread) {tag}",
            tb["ours_terms"],
            "us",
            f"{PIN_MCG}, state by state; {LOWER_IS_FASTER}",
            tb["pin_mcg"],
        ),
        median_record(
            f"M+C+G, terms_batch per state (B = {BATCH}, 2 threads) {tag}",
            tb["ours_terms_2"],
            "us",
            f"{PIN_MCG}, state by state; {LOWER_IS_FASTER}",
            tb["pin_mcg"],
        ),
        median_record(
            f"inverse dynamics, inverse_dynamics_batch per state (B = {BATCH}) {tag}",
            tb["ours_rnea"],
            "us",
            f"Pinocchio rnea, state by state; {LOWER_IS_FASTER}",
            tb["pin_rnea"],
        ),
    ]
