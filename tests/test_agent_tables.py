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


def test_headroom_rows_bound_each_method_by_the_larger_shown_oracle(tmp_path):
    out = tmp_path / "realism"  # an m2r compare output of the hardware condition
    out.mkdir()
    (out / "episodes.json").write_text(json.dumps({"realism": "paper"}))
    (out / "results.csv").write_text("method,rms_error_mean\nadaptive_realism,0.002\nadaptive_oracle_gains,0.0018\n"
                                     "adaptive_informed,0.00199\nresidual_rl,0.0019\n")  # fmt: skip
    (out / "gains.csv").write_text("method,reference,gain_mean,ci_low,ci_high\n"
                                   "adaptive_oracle_gains,adaptive_realism,0.10,0.05,0.15\n"
                                   "adaptive_informed,adaptive_realism,0.20,-0.01,0.4\n"  # not shown: CI low < 0
                                   "residual_rl,adaptive_realism,0.05,0.01,0.09\n")  # fmt: skip
    header, _, *rows = agent_tables.headroom_table([out]).splitlines()
    cells = dict(zip([c.strip() for c in header.strip("|").split("|")],
                     [c.strip() for c in rows[0].strip("|").split("|")], strict=True))  # fmt: skip
    assert len(rows) == 1 and cells["bounded controller"] == "adaptive_realism" and cells["method"] == "residual_rl"
    assert cells["fraction of the larger bound"] == "50 %"  # 0.05 / 0.10: the informed bound's CI includes 0
    assert cells["adaptive_informed gain, 1 s after events"] == "—"  # no events
