"""The ``m2r`` command line, in-process and as a real console script."""

import json
import shutil
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from m2r_gym import Assembly
from m2r_gym.cli import main


def test_sample_writes_a_loadable_assembly(tmp_path, capsys):
    out = tmp_path / "a.json"
    assert main(["sample", "--seed", "4", "--n-modules", "3", "5", "--out", str(out)]) == 0
    asm = Assembly.load(out)
    assert 3 <= asm.n_modules <= 5
    assert main(["sample", "--seed", "4", "--n-modules", "3", "5"]) == 0
    printed = capsys.readouterr().out.split("\n", 1)[1]
    assert Assembly.from_json(printed) == asm


def test_show_writes_a_png_of_the_requested_size(tmp_path):
    import imageio.v3 as iio

    src = tmp_path / "a.yaml"
    Assembly.paper_config("c").save(src)
    out = tmp_path / "c.png"
    assert (
        main(["show", str(src), "--out", str(out), "--width", "160", "--height", "120", "--q", "0.3", "0", "-0.2", "0"])
        == 0
    )
    image = iio.imread(out)
    assert image.shape[:2] == (120, 2 * 160)  # the picture, and beside it the SCM and the JSON
    assert image.std() > 10  # not a blank frame


def test_export_writes_mjcf(tmp_path):
    src = tmp_path / "a.json"
    Assembly.paper_config("double_branch").save(src)
    out = tmp_path / "m.xml"
    assert main(["export", str(src), "--out", str(out), "--base", "free"]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nq == 7 + 6 and model.nu == 6


def test_enumerate_prints_the_counts(capsys):
    assert main(["enumerate", "--max-n", "3"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "modules" not in line]
    assert [int(r.split("|")[2]) for r in rows] == [1, 24, 576]


def test_demo_and_bench(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--count", "2"]) == 0
    assert (tmp_path / "assemblies.png").exists() and (tmp_path / "assembly_1.json").exists()
    js = tmp_path / "b.json"
    assert main(["bench", "build", "--quick", "--json", str(js)]) == 0
    records = json.loads(js.read_text())
    assert {"name", "value", "unit", "reference", "ratio"} <= set(records[0])


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        ('{"n_modules": 3, "edges": [[0, 1, 4], [0, 2, 4]]}', "uses its C1 twice"),
        ('{"n_modules": 2, "edges": [[0, 1, 4]], "extra": 1}', "unknown key 'extra'"),
        ('{"n_modules": 2, "edges": [[0, 1, 4]', "malformed JSON"),
    ],
)
def test_bad_input_exits_nonzero_with_one_line(tmp_path, capsys, content, pattern):
    src = tmp_path / "bad.json"
    src.write_text(content)
    assert main(["export", str(src), "--out", str(tmp_path / "x.xml")]) == 2
    err = capsys.readouterr().err
    assert pattern in err and err.count("\n") == 1 and "Traceback" not in err


def test_missing_file_and_bad_q(tmp_path, capsys):
    assert main(["show", str(tmp_path / "nope.json")]) == 2
    assert "cannot read" in capsys.readouterr().err
    src = tmp_path / "a.json"
    Assembly.paper_config("a").save(src)
    assert main(["show", str(src), "--q", "0.1"]) == 2
    assert "q: expected shape (3,)" in capsys.readouterr().err


def test_console_script_help():
    exe = shutil.which("m2r") or str(__import__("pathlib").Path(sys.executable).parent / "m2r")
    for cmd in (
        [],
        ["sample"],
        ["show"],
        ["export"],
        ["enumerate"],
        ["demo"],
        ["dynamics"],
        ["paper"],
        ["tune"],
        ["compare"],
        ["docs"],
        ["video"],
        ["bench"],
    ):
        res = subprocess.run([exe, *cmd, "--help"], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and "usage: m2r" in res.stdout


def test_dynamics_prints_scm_and_links(tmp_path, capsys):
    src = tmp_path / "db.json"
    Assembly.paper_config("double_branch").save(src)
    assert main(["dynamics", str(src)]) == 0
    out = capsys.readouterr().out
    assert "spatial connection matrix" in out and "link 6: blocks m5_a" in out and "screw -S" in out
    assert main(["dynamics", str(src), "--base", "free"]) == 0
    assert "free joint" in capsys.readouterr().out


def test_bench_dynamics_quick(tmp_path):
    js = tmp_path / "d.json"
    assert main(["bench", "dynamics", "--quick", "--json", str(js)]) == 0
    records = json.loads(js.read_text())
    names = [r["name"] for r in records]
    assert "inverse dynamics (6 modules)" in names and "inverse dynamics vs MuJoCo (6 modules)" in names
    assert all(r["ratio"] > 0 and r["suite"] == "dynamics" for r in records)


def test_bench_scaling_smoke_on_one_small_case(tmp_path, capsys):
    """CI's smoke run of the scaling suite: one small size, JSON records and the plot."""
    js, png, md = tmp_path / "s.json", tmp_path / "s.png", tmp_path / "s.md"
    args = ["--json", str(js), "--plot", str(png), "--markdown", str(md)]
    assert main(["bench", "scaling", "--quick", "--sizes", "2", "3", *args]) == 0
    records = json.loads(js.read_text())
    assert {"name", "value", "unit", "reference", "ratio"} <= set(records[0])
    for r in records:
        assert np.isfinite(r["value"]) and np.isclose(r["ratio"], r["value"] / r["reference_value"])
    assert "Track-v0 residual env step (3 modules)" in [r["name"] for r in records]
    assert sum(r["name"].startswith("growth exponent") for r in records) == 3 and png.stat().st_size > 1000
    table = md.read_text().splitlines()
    assert len(table) == 2 + len(records) and all(line.count("|") == 6 for line in table)
    capsys.readouterr()
    assert main(["bench", "scaling", "--quick", "--sizes", "2", "--baseline", str(js)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("inverse dynamics (2 modules)"))
    stored = next(r["ratio"] for r in records if r["name"] == "inverse dynamics (2 modules)")
    assert f"{stored:7.2f}" in line  # the stored ratio printed beside the new one
    assert main(["bench", "scaling", "--sizes", "0"]) == 2
    assert "sizes: expected module counts" in capsys.readouterr().err
    assert main(["bench", "build", "--baseline", str(md)]) == 2
    assert "baseline: cannot read benchmark records" in capsys.readouterr().err


def test_paper_writes_csv_table_and_figures(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--configs", "c", "--per-count", "0", "--duration", "7",
                 "--gains", "paper"]) == 0  # fmt: skip
    lines = (out / "results.csv").read_text().splitlines()
    assert lines[0] == "config,controller,scenario,rms_error,max_error_last2s,recovery_time,rms_torque"
    assert len(lines) == 1 + 2 * 4
    assert (out / "c_disturbed.png").exists() and "## Targets" in (out / "results.md").read_text()
    assert "Gain set: paper" in (out / "targets.md").read_text()
    assert main(["paper", "--out", str(out), "--duration", "1.5"]) == 2
    assert "duration" in capsys.readouterr().err


def test_tune_evaluate_scores_given_gains_and_refuses_bad_ones(capsys):
    assert main(["tune", "pd", "--evaluate", "kp=270", "kd=4.5"]) == 0
    out = capsys.readouterr().out
    assert "'kp': 270.0" in out and "mean RMS error" in out
    assert main(["tune", "pd", "--evaluate", "kq=1"]) == 2
    assert main(["tune", "pd", "--evaluate", "kp"]) == 2
    assert main(["tune", "all", "--evaluate", "kp=1"]) == 2


def test_enumerate_counts_dynamics_classes(capsys):
    assert main(["enumerate", "--max-n", "2", "--classes"]) == 0
    rows = [r.split("|") for r in capsys.readouterr().out.splitlines() if r.startswith("| 2 ")]
    assert [int(r[3]) for r in rows] == [24, 24] and all(0 < int(r[5]) <= int(r[4]) < 24 for r in rows)


def test_video_records_an_episode(tmp_path, capsys):
    import imageio.v3 as iio

    out = tmp_path / "clip.mp4"
    args = ["video", "m2r_gym/Reach-v0", "--out", str(out), "--seconds", "0.4", "--width", "64", "--height", "48"]
    assert main(args) == 0
    frames = iio.imread(out)
    assert frames.shape[0] == 21 and frames.shape[1:3] == (48, 64)
    assert main(["video", "m2r_gym/Walk-v9", "--out", str(out)]) == 2
    assert "ENV_ID: expected one of" in capsys.readouterr().err


def test_bench_envs_vec_memory_quick(tmp_path):
    js, stored = tmp_path / "e.json", tmp_path / "stored.json"
    stale = {"name": "old", "value": 1.0, "unit": "ms", "reference": "x", "ratio": 1.0, "spread": 0.0}
    stored.write_text(json.dumps([{**stale, "suite": s} for s in ("memory", "envs", "build")]))
    assert main(["bench", "envs", "--quick", "--json", str(js), "--update", str(stored)]) == 0
    names = {r["name"]: r for r in json.loads(js.read_text())}
    assert any(n.startswith("Track-v0 residual") for n in names) and "Ant-v5 (reference)" in names
    assert any(n.startswith("Locomotion-v0 residual") for n in names)
    # --update replaced the stored envs records only, and keeps the suites' order
    updated = json.loads(stored.read_text())
    assert [r["suite"] for r in updated] == ["build"] + ["envs"] * len(names) + ["memory"]
    assert [r["name"] for r in updated if r["suite"] == "envs"] == list(names)
    assert all(r["value"] > 0 for n, r in names.items() if "steps/s" in r["unit"])
    from m2r_gym.tools.bench.memory import bench_memory
    from m2r_gym.tools.bench.vec import bench_vec

    vec = {r["name"]: r for r in bench_vec(repeats=1, steps=20, n_envs=2, workers=(1,))}
    threads = "Track-v0 residual, M2rVectorEnv, 2 envs, one thread per core"
    assert vec[threads]["reference_value"] == vec["Track-v0 residual, one env (reference)"]["value"]
    assert "Track-v0 residual, Gymnasium AsyncVectorEnv, 1 process" in vec
    # the records' shape, not their speed: m2r bench reports the ratios and the targets (BENCHMARKS.md)
    for r in vec.values():
        assert r["unit"] == "steps/s" and np.isfinite(r["value"]) and r["value"] > 0 and r["reference_value"] > 0
        assert np.isclose(r["ratio"], r["value"] / r["reference_value"])
    limit = vec["Track-v0 residual, one env vs its physics limit"]
    assert limit["value"] == vec["Track-v0 residual, one env (reference)"]["value"]
    mem = bench_memory(count=2, resets=20)
    assert mem[0]["unit"] == "MB" and np.isfinite(mem[1]["value"])
