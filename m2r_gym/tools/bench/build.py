"""``m2r bench build``: sampling an assembly and building + compiling its MuJoCo model, vs compiling Ant-v5."""

from __future__ import annotations

from typing import Any

import numpy as np

from m2r_gym.robot.sampling import sample_assembly
from m2r_gym.sim.model import build_mjspec
from m2r_gym.util.timing import compile_ant_ms, median_record, timeit


def bench_build(n_modules: int = 6, repeats: int = 200, seed: int = 0) -> list[dict[str, Any]]:
    """Median time of sample + ``build_mjspec`` + compile, against compiling Gymnasium's ``Ant-v5`` XML."""
    rng = np.random.default_rng(seed)

    def ours() -> None:
        build_mjspec(sample_assembly(rng, n_modules=n_modules)).compile()

    ms = 1e3
    t_ours = timeit(ours, repeats) * ms
    t_sample = timeit(lambda: sample_assembly(rng, n_modules=n_modules), repeats) * ms
    t_ant = compile_ant_ms(repeats)
    ref = "compile Ant-v5 XML; ratio < 1: ours faster"
    return [
        median_record(f"sample+build+compile ({n_modules} modules)", t_ours, "ms", ref, t_ant),
        median_record(f"sample only ({n_modules} modules)", t_sample, "ms", ref, t_ant),
        median_record("compile Ant-v5 XML (reference)", t_ant, "ms", ref, t_ant),
    ]
