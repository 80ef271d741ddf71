"""m2r sweep: Ray Tune trials of baselines/train.py report their validation scores; the table has them."""

import csv
import json

import pytest
import yaml

ray = pytest.importorskip("ray")

# 2 trials (2 variants, 1 seed) of 256 steps: validation at the first step (2 envs) and at 130
TINY = {"train": {"steps": 256, "val_freq": 128, "hyperparams": {"n_steps": 64, "batch_size": 64}},
        "seeds": [3], "variants": {"default": {}, "scale": {"env_kwargs": {"residual_scale": 0.01}}}}  # fmt: skip


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False)
    yield
    ray.shutdown()


def test_sweep_trials_report_their_validation_scores_into_the_table(local_ray, tmp_path, capsys):
    from m2r_gym.cli import main

    # first a variant whose trial fails at once (PPO has no such argument): in the table, and the exit status 2
    broken = {**TINY, "variants": {"broken": {"hyperparams": {"no_such_argument": 1}}, **TINY["variants"]}}
    config = tmp_path / "sweep.yaml"
    config.write_text(yaml.safe_dump(broken, sort_keys=False))
    out = tmp_path / "sweep"
    assert main(["sweep", str(config), "--out", str(out), "--max-concurrent", "2"]) == 2
    printed, err = capsys.readouterr()
    assert "1 of 3 trials did not finish: broken_s3" in err
    assert "no_such_argument" in (out / "tune" / "broken_s3" / "error.txt").read_text()
    failed, *rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert [failed[k] for k in ("trial", "status", "scores", "best_score")] == ["broken_s3", "ERROR", "0", ""]
    scores = json.loads((out / "sweep.json").read_text())
    assert [(r["trial"], r["variant"], r["seed"]) for r in rows] == [("default_s3", "default", "3"),
                                                                     ("scale_s3", "scale", "3")]  # fmt: skip
    for r in rows:
        assert r["status"] == "TERMINATED" and r["metric"] == "rms_error" and float(r["wall_time_s"]) > 0
        assert r["run"] == str(out / r["trial"])  # absolute, under --out, not in Tune's trial folder
        run = json.loads((out / r["trial"] / "run.json").read_text())
        # what Tune received as the trial trained is every score of train.py's validation, in order
        history = run["validation"]["history"]
        assert scores[r["trial"]] == history and len(history) == int(r["scores"]) == 3
        assert [step for step, _ in history] == [2, 128, 256]  # step 0, every multiple of val_freq, the last
        assert float(r["best_score"]) == min(s for _, s in history) == run["validation"]["best_rms_error"]
        assert int(r["best_step"]) == run["validation"]["best_step"] and float(r["last_score"]) == history[-1][1]
        assert run["seed"] == 3 and run["steps"] == 256
        assert run["env_kwargs"].get("residual_scale") == (0.01 if r["variant"] == "scale" else None)
        assert f"| {r['trial']} | {r['variant']} | 3 | rms_error | {float(r['best_score']):.4g} |" in printed
    # step 0 is the zero residual, the same analytic baseline in both variants
    assert scores["default_s3"][0] == scores["scale_s3"][0]
    # the same folder again: refused, nothing overwritten
    assert main(["sweep", str(config), "--out", str(out)]) == 2
    assert "already has the run folders of default_s3, scale_s3" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"trian": {}}, "unknown key 'trian'"),
        ({"seeds": []}, "sweep.seeds: expected a list of integer seeds"),
        ({"seeds": [0, 0]}, "repeated seeds"),
        ({"train": {"seed": 1}}, "sweep.train.seed: set by the sweep"),
        ({"train": {"steps": "many"}}, "sweep.train.steps: expected int"),
        ({"train": {"env": "m2r_gym/Walk-v0"}}, "validation set"),  # no such task: no protocol to score on
        ({"variants": {"a": {"learning_rate": 1e-4}}}, "sweep.variants.a: unknown key 'learning_rate'"),
        ({"variants": {"a/b": {}}}, "not a folder name"),
        ({"variants": {"a": {"hyperparams": [1]}}}, "sweep.variants.a.hyperparams: expected Mapping"),
    ],
)
def test_bad_sweep_configs_are_one_line_errors(change, message, tmp_path):
    from m2r_gym.robot.params import ConfigError
    from m2r_gym.tools.sweep import sweep_trials

    with pytest.raises(ConfigError, match=message):
        sweep_trials({**TINY, **change}, tmp_path)


def test_variants_merge_train_options_into_train_py_arguments(tmp_path, monkeypatch):
    from m2r_gym.tools.sweep import sweep_trials

    monkeypatch.chdir(tmp_path)

    lr = {"hyperparams": {"learning_rate": "lin_3e-4", "policy_kwargs": {"net_arch": [32, 32]}}}
    config = {"train": {"mode": "pure", "n_modules": [2, 4], "hyperparams": {"n_steps": 64, "gamma": 0.9}},
              "seeds": [0, 1], "variants": {"lr": lr}}  # fmt: skip
    trials = sweep_trials(config, "runs")  # a relative --out: absolute run folders
    assert [t.name for t in trials] == ["lr_s0", "lr_s1"]
    assert trials[1].argv == ("--mode", "pure", "--n-modules", "2", "4", "--hyperparams", "n_steps:64", "gamma:0.9",
                              "learning_rate:lin_3e-4", "policy_kwargs:dict(net_arch=[32, 32])", "--seed", "1",
                              "--out", str(tmp_path / "runs" / "lr_s1"), "--no-progress")  # fmt: skip
