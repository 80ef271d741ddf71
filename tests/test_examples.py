"""The examples run as a user runs them (a subprocess each, tiny settings), and write what they say they write."""

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(script: str, *args: str, cwd: Path) -> str:
    """The example's stdout; fails with its stderr's end if it exits with an error."""
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_make_env_runs_the_analytic_baseline_on_track_and_locomotion(tmp_path):
    text = run("make_env.py", "--steps", "50", cwd=tmp_path)
    for env_id in ("m2r_gym/Track-v0", "m2r_gym/Locomotion-v0"):
        assert f"{env_id}: Assembly(n_modules=" in text
    assert text.count("50 steps (1.00 s)") == 2
    rms = float(re.search(r"mean rms_error: (\S+)", text)[1])
    assert 0 < rms < 0.005  # the tuned adaptive controller alone tracks within the protocol's success bound
    assert np.isfinite(float(re.search(r"mean forward_speed: (\S+)", text)[1]))


def test_random_assemblies_builds_models_and_equations_of_each(tmp_path):
    text = run("random_assemblies.py", "--count", "2", "--seed", "3", cwd=tmp_path)
    assert text.count("spatial connection matrix") == text.count("MuJoCo: ") == text.count("dynamics: M (") == 2


def test_trained_residual_agent_loads_and_compare_evaluates_it(tmp_path):
    from m2r_gym.envs import TrackEnv
    from m2r_gym.learning.agent import Agent

    agent_dir, out = tmp_path / "agent", tmp_path / "compare"
    assert f"saved {agent_dir}" in run("train_residual.py", "--steps", "256", "--out", str(agent_dir), cwd=tmp_path)
    run_json = json.loads((agent_dir / "run.json").read_text())
    assert run_json["mode"] == "residual" and run_json["steps"] == 256
    agent = Agent.load(agent_dir)
    obs, _ = TrackEnv(n_modules=(2, 6)).reset(seed=0)
    action = agent.predict(obs)
    assert agent.residual and action.shape == (5,) and np.all(np.abs(action) <= 1)

    text = run("evaluate_agent.py", "--agent", str(agent_dir), "--out", str(out), cwd=tmp_path)
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [r["method"] for r in rows] == ["adaptive", "residual_rl"]
    for r in rows:  # one assembly of 2 and of 3 modules, one episode each
        assert int(r["n_episodes"]) == 2 and 0 < float(r["rms_error_mean"]) < 0.005
        assert f"{r['method']}: mean RMS error" in text
    gains = {(g["method"], g["reference"]) for g in csv.DictReader((out / "gains.csv").open())}
    assert ("residual_rl", "adaptive") in gains
    episodes = json.loads((out / "episodes.json").read_text())
    assert episodes["agents"]["residual_rl"] == str(agent_dir)
