"""baselines/plot_learning_curves.py: the curves it draws are the run's own logs."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "baselines"))
import plot_learning_curves  # noqa: E402


def test_validation_scores_are_drawn_at_the_steps_they_scored(tmp_path):
    # the CSV log records a validation score at the next dump (step 5 130 for one scored at 5 000): the
    # panel takes the steps from run.json's history, the rollouts from the CSV
    history = [[1, 0.03], [5000, 0.05], [10000, 0.04]]
    (tmp_path / "run.json").write_text(json.dumps({"validation": {"history": history}}))
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "progress.csv").write_text(
        "time/total_timesteps,rollout/ep_rew_mean,rollout/ep_len_mean,val/forward_speed\n"
        "2000,1.5,300,\n5130,2.5,310,0.05\n10200,,,0.04\n"
    )
    c = plot_learning_curves.curves(tmp_path)
    assert c["val_steps"] == [1.0, 5000.0, 10000.0] and c["val"] == [0.03, 0.05, 0.04]
    assert c["steps"] == [2000.0, 5130.0] and c["return"] == [1.5, 2.5] and c["second"] == [300.0, 310.0]
