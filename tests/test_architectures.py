"""The architecture study's tables (baselines/architectures.py) on synthetic evaluations: every seed is
reported, an architecture's row averages its seeds episode by episode, the gains are the plain ratio."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "baselines"))
import architectures  # noqa: E402


def _fake_study(tmp_path: Path, rng: np.random.Generator):
    runs = tmp_path / "runs"
    strata = [2, 2, 3, 3, 4, 4]
    adaptive = rng.uniform(1.0, 2.0, (6, 2))
    errors = {}
    for arch, scale in (("transformer", 0.7), ("mlp", 0.9)):
        for seed in (0, 1, 2):
            name = f"{arch}_s{seed}"
            (runs / name / "best").mkdir(parents=True)
            (runs / name / "best" / "run.json").write_text(json.dumps({"steps": 1000 * seed + 2}))
            (runs / name / "run.json").write_text(json.dumps({"steps": 5000, "wall_time_s": 10.0}))
            errors[name] = adaptive * scale * rng.uniform(0.8, 1.2, adaptive.shape)
            for condition in architectures.CONDITIONS:
                out = runs / "evaluations" / condition / name
                out.mkdir(parents=True)
                meta = {"assemblies": [{"n_modules": n} for n in strata],
                        "rms_error": {"adaptive": adaptive.tolist(), "residual_rl": errors[name].tolist()},
                        "post_event_rms": {"adaptive": [[0.5, float("nan")]] * 6, "residual_rl": [[0.25, 0.25]] * 6},
                        "unstable": {"adaptive": [[False, False]] * 6,
                                     "residual_rl": [[seed == 1, False]] * 6}}  # fmt: skip
                (out / "episodes.json").write_text(json.dumps(meta))
    return runs, adaptive, errors


def test_study_tables_average_seeds_and_report_every_seed(tmp_path):
    runs, adaptive, errors = _fake_study(tmp_path, np.random.default_rng(0))
    text, gains = architectures.study_tables(runs, runs / "evaluations")
    rows = {(g["condition"], g["method"], g["reference"]): g for g in gains}
    pooled = np.mean([errors[f"transformer_s{s}"] for s in range(3)], axis=0)
    assert rows[("test", "transformer", "adaptive")]["gain_mean"] == pytest.approx(1 - pooled.mean() / adaptive.mean())
    mlp = np.mean([errors[f"mlp_s{s}"] for s in range(3)], axis=0)
    assert rows[("sizes", "transformer", "mlp")]["gain_mean"] == pytest.approx(1 - pooled.mean() / mlp.mean())
    for s in range(3):  # every seed has its own row and gain
        g = rows[("events", f"mlp_s{s}", "adaptive")]
        assert g["gain_mean"] == pytest.approx(1 - errors[f"mlp_s{s}"].mean() / adaptive.mean())
        assert g["ci_low"] <= g["gain_mean"] <= g["ci_high"]
        assert f"| mlp_s{s} | {1000 * s + 2} |" in text
    events = text[text.index("### (c)") :]
    assert "| adaptive | — |" in events and "| 0.5 | 0 |" in events  # NaN (no event) episodes are skipped
    assert "| 0.25 | 6 |" in events  # the seed-1 agent's unstable episodes count for its architecture
    architectures.plot_gains(gains, tmp_path / "gains.png")
    assert (tmp_path / "gains.png").stat().st_size > 10_000


def test_study_refuses_evaluations_of_different_episodes(tmp_path):
    runs, _, _ = _fake_study(tmp_path, np.random.default_rng(1))
    path = runs / "evaluations" / "test" / "mlp_s2" / "episodes.json"
    meta = json.loads(path.read_text())
    meta["rms_error"]["adaptive"][0][0] += 1.0
    path.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="other episodes"):
        architectures.study_tables(runs, runs / "evaluations")
