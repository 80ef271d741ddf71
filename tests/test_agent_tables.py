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


def test_test_rows_are_each_agents_gains_with_their_cis_and_only_the_methods_asked(tmp_path):
    agent = _run(tmp_path / "gait_rl_tqc_s2", "tqc", [[1, 0.04], [5000, 0.05]])
    out = tmp_path / "loco_seed_gait_rl_tqc_s2"  # an m2r compare output folder's three files
    out.mkdir()
    (out / "episodes.json").write_text(json.dumps({"agents": {"gait_rl": str(agent), "pure_rl": str(agent)}}))
    (out / "results.csv").write_text("method,forward_speed_mean,ci_low,ci_high\ncpg,0.03,0.01,0.05\n"
                                     "gait_rl,0.06,0.04,0.08\npure_rl,0.01,0.0,0.02\n")  # fmt: skip
    (out / "gains.csv").write_text("method,reference,gain_mean,ci_low,ci_high\ngait_rl,cpg,1.0,0.5,1.5\n"
                                   "pure_rl,cpg,-0.5,-0.8,0.1\n")  # fmt: skip
    _, _, *rows = agent_tables.test_table([out], methods=["gait_rl"]).splitlines()
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    # a speed gain g is shown as the ratio 1 + g, with its CI
    assert cells[:4] == ["loco_seed_gait_rl_tqc_s2", "gait_rl", "TQC", "2"]
    assert cells[-3:] == ["cpg", "2.00×", "1.50× … 2.50×"]
    assert len(agent_tables.test_table([out]).splitlines()) == 4  # both agents without a filter
