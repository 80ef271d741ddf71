"""Sample random assemblies, print their spatial connection matrix, build their MuJoCo models and equations.

    python examples/random_assemblies.py --count 3 --seed 0

An assembly is a tree of modules joined by one of the 12 connection ways (docs/assemblies.md); its
equations of motion are generated in MuJoCo's coordinates (docs/dynamics.md).
"""

import argparse

import mujoco
import numpy as np

from m2r_gym import Assembly, build_mjspec, sample_assembly, split_of
from m2r_gym.dynamics import generate


def describe(asm: Assembly) -> None:
    print(f"{asm}: {len(asm.actuated)} joints, {split_of(asm)} split, hash {asm.canonical_hash()[:12]}")
    # S[i, j] = k: C1 of module i mates connector C_k of module j; last column: that connection's port;
    # last row: the joint angles (0 here), then the base module
    print("  spatial connection matrix:")
    print("  " + str(asm.scm()).replace("\n", "\n  "))
    assert Assembly.from_json(asm.to_json()) == asm  # JSON round trip

    # the MuJoCo model: a fixed base here; base="free" puts it on a floor with a floating base
    model = build_mjspec(asm, base="fixed").compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    print(f"  MuJoCo: {model.nbody} bodies, {model.njnt} joints, {model.nu} actuators")

    # the generated equations M(q) q̈ + C(q, q̇) q̇ + G(q) = τ at a random state
    dyn = generate(asm)
    rng = np.random.default_rng(0)
    q, qd = rng.uniform(-1, 1, dyn.nq), rng.uniform(-1, 1, dyn.nv)
    M, C, G = dyn.terms(q, qd)
    tau = dyn.inverse_dynamics(q, qd, np.zeros(dyn.nv))  # the torque that holds q̈ = 0
    assert np.allclose(tau, C @ qd + G) and np.allclose(M, M.T)
    print(f"  dynamics: M {M.shape}, eigenvalues {np.round(np.linalg.eigvalsh(M), 4)}, |G| {np.linalg.norm(G):.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=3, help="assemblies to sample")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    for _ in range(args.count):
        describe(sample_assembly(rng, n_modules=(2, 6), locked_terminal=True))


if __name__ == "__main__":
    main()
