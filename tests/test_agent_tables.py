"""baselines/agent_tables.py: every run's validation row, read off its run.json."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "baselines"))
import agent_tables  # noqa: E402


def _run(folder: Path, algo: str, history: list[list[float]]) -> Path:
    folder.mkdir()
    best_step, best = max(history, key=lambda h: h[1])
    run = {"algo": algo, "env": "m2r_gym/Locomotion-v0", "mode": "residual", "seed": 2, "steps": 20000,
           "env_kwargs": {"residual": "gait", "phase_scale": 0.5},
           "validation": {"metric": "forward_speed", "history": history, "best_step": best_step,
                          "best_forward_speed": best}}  # fmt: skip
    (folder / "run.json").write_text(json.dumps(run))
    return folder


def test_validation_rows_name_the_algorithm_and_the_gain_of_the_best_checkpoint(tmp_path):
    ppo = _run(tmp_path / "gait_rl_ppo_s2", "ppo", [[2, 0.04], [5000, 0.05], [10000, 0.03]])
    tqc = _run(tmp_path / "gait_rl_tqc_s2", "tqc", [[1, 0.04], [5000, 0.02]])  # selects step 0
    header, _, *rows = agent_tables.validation_table([ppo, tqc]).splitlines()
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in (header, *rows)]
    columns = cells[0]
    by_run = {row[0]: dict(zip(columns, row, strict=True)) for row in cells[1:]}
    assert by_run["gait_rl_ppo_s2"]["algorithm"] == "PPO" and by_run["gait_rl_tqc_s2"]["algorithm"] == "TQC"
    # speed ratio − 1 of the best checkpoint over step 0: 0.05 / 0.04 − 1, and none where step 0 is the best
    assert by_run["gait_rl_ppo_s2"]["gain over step 0"] == "+25.0 %"
    assert by_run["gait_rl_tqc_s2"]["gain over step 0"] == "+0.0 %"
    assert by_run["gait_rl_ppo_s2"]["best step"] == "5000" and by_run["gait_rl_ppo_s2"]["final"] == "0.03"
    assert by_run["gait_rl_ppo_s2"]["action scale"].startswith("A ±0.5, φ ±0.5 rad")
