"""No surprises for users: one default gain set, a gains file of the user's own wherever a name goes, ``m2r tune``
writing where it is told and never into the installed package, ``import m2r_gym`` leaving the environment alone,
offscreen frames without a display, and ``m2r sweep`` saying what it needs outside a checkout."""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import yaml

from m2r_gym.cli import main, parser
from m2r_gym.control import (
    DEFAULT_GAINS,
    ComputedTorqueController,
    FuzzyRobustAdaptiveController,
    PDController,
    controller_config,
    make_controller,
)
from m2r_gym.envs.config import EnvConfig
from m2r_gym.experiments.paper import run_paper
from m2r_gym.search.tune import tune_controllers, write_tuned

ROOT = Path(__file__).resolve().parents[1]
LAYERS = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]["layers"]
# what rendering and the GL libraries read; unset here so each subprocess starts as a plain shell would
GL_VARIABLES = ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")


def _python(code: str, *args: str, cwd: Path | None = None, **env: str) -> str:
    """Run ``code`` in a fresh interpreter without :data:`GL_VARIABLES` (plus ``env``); its stdout."""
    base = {k: v for k, v in os.environ.items() if k not in GL_VARIABLES}
    res = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=600, cwd=cwd,
                         env={**base, **env})  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


def _gain_options() -> dict[str, object]:
    """Every ``m2r`` command's ``--gains`` option: command → its default."""
    sub = next(a for a in parser()._actions if a.dest == "command")
    return {name: a.default for name, p in sub.choices.items() for a in p._actions if a.dest == "gains"}


def test_one_default_gain_set_everywhere():
    tuned, paper = controller_config("tuned"), controller_config("paper")
    assert DEFAULT_GAINS == "tuned" and tuned.pd != paper.pd  # the default is the tuned set, and it is not paper's
    defaults = {f.__qualname__: inspect.signature(f).parameters["gains"].default
                for f in (controller_config, make_controller, tune_controllers, run_paper)}  # fmt: skip
    defaults["EnvConfig.controller_gains"] = EnvConfig.__dataclass_fields__["controller_gains"].default
    assert defaults == dict.fromkeys(defaults, DEFAULT_GAINS)
    assert controller_config() == tuned and make_controller("pd").gains == PDController().gains == tuned.pd
    assert ComputedTorqueController().gains == tuned.computed_torque
    assert FuzzyRobustAdaptiveController().gains == tuned.adaptive
    options = _gain_options()
    assert {"tune", "paper", "video"} <= set(options) and set(options.values()) == {DEFAULT_GAINS}


def _gains_file(path: Path, kp: float) -> Path:
    """The paper gain set with PD's ``kp`` changed, written as ``m2r tune`` writes it."""
    paper = controller_config("paper")
    return write_tuned(dataclasses.replace(paper, pd=dataclasses.replace(paper.pd, kp=kp)), {}, path)


def test_a_gains_file_stands_wherever_a_name_does(tmp_path):
    path = _gains_file(tmp_path / "mine.yaml", kp=123.0)
    doc = yaml.safe_load(path.read_text())  # the reference: the file itself
    for gains in (path, str(path)):
        assert dataclasses.asdict(make_controller("pd", gains).gains) == doc["pd"]
        assert dataclasses.asdict(make_controller("adaptive", gains).gains) == doc["adaptive"]
    _gains_file(path, kp=456.0)  # a file is read at every call, not once
    assert make_controller("pd", path).gains.kp == 456.0
    positional = {"tune": ["pd"], "video": ["m2r_gym/Track-v0"]}
    for command in _gain_options():
        args = parser().parse_args([command, *positional.get(command, []), "--gains", str(path)])
        assert args.gains == str(path) and make_controller("pd", args.gains).gains.kp == 456.0, command


NAMES = "('paper', 'tuned', 'tuned_realism')"


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("fast", f"gains: expected one of {NAMES} or a .yaml file, got 'fast'"),
        ("gains.json", f"gains: expected one of {NAMES} or a .yaml file, got 'gains.json'"),
        ("{dir}/none.yaml", "cannot read {dir}/none.yaml: No such file or directory"),
        ("{dir}/bad.yaml", "{dir}/bad.yaml: malformed YAML: "),
    ],
)
def test_a_wrong_gains_value_is_a_usage_error_before_any_work(value, message, tmp_path, capsys):
    (tmp_path / "bad.yaml").write_text("pd: [1\n")
    value, message = value.format(dir=tmp_path), message.format(dir=tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["paper", "--out", str(tmp_path / "out"), "--gains", value])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and f"m2r paper: error: argument --gains: {message}" in err
    assert not (tmp_path / "out").exists()


def _hashes(package: Path) -> dict[str, str]:
    """sha256 of every file of an installed package but Python's and numba's caches (``__pycache__``)."""
    return {p.relative_to(package).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(package.rglob("*")) if p.is_file() and "__pycache__" not in p.parts}  # fmt: skip


TUNE_TWICE = """
import dataclasses, json, sys
from m2r_gym.evaluation.protocol import EpisodeSet, default_protocol
from m2r_gym.search import tune
p = default_protocol()
tiny = dataclasses.replace(p, module_counts=(2,), episode_seconds=0.5,
                           sets={**p.sets, "tuning": EpisodeSet("tuning", "train", 1717, 1, 1)})
tune.tune_controllers(("pd",), trials=1, protocol=tiny, progress=False)  # the default out
tune.tune_controllers(("pd",), sys.argv[1], trials=1, protocol=tiny, progress=False)
print(json.dumps({"tune": tune.__file__}))
"""


def test_tune_writes_where_it_is_told_and_never_into_the_installed_package(tmp_path):
    source, site, work = tmp_path / "source", tmp_path / "site", tmp_path / "work"
    work.mkdir()
    # built from a copy: setuptools builds in the source tree, and a build/ left there would hold deleted modules
    shutil.copytree(ROOT / "m2r_gym", source / "m2r_gym", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--quiet", "--target",
           str(site), str(source)]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    package = site / "m2r_gym"
    before = _hashes(package)
    assert "configs/tuned.yaml" in before
    out = work / "elsewhere.yaml"
    ran = json.loads(_python(TUNE_TWICE, str(out), cwd=work, PYTHONPATH=str(site)))
    assert Path(ran["tune"]).is_relative_to(package)  # the installed copy ran, not the checkout
    assert _hashes(package) == before
    assert sorted(p.name for p in work.iterdir()) == ["elsewhere.yaml", "tuned.yaml"]
    for path in (out, work / "tuned.yaml"):  # pd tuned (1 trial: the paper gains), the others the default set's
        doc = yaml.safe_load(path.read_text())
        assert doc["study"]["pd"]["trials"] == 1
        assert dataclasses.asdict(make_controller("pd", path).gains) == doc["pd"]
        assert make_controller("adaptive", path).gains == controller_config(DEFAULT_GAINS).adaptive


def test_m2r_tune_writes_into_the_working_directory_by_default(tmp_path, monkeypatch, capsys):
    from m2r_gym.search import tune

    calls = []

    def record(names, out, *args, gains, **kwargs):  # tuning replaced by writing the start gains
        calls.append((names, out, gains))
        write_tuned(controller_config(gains), {}, out)

    monkeypatch.setattr(tune, "tune_controllers", record)
    monkeypatch.chdir(tmp_path)
    mine = _gains_file(tmp_path / "mine.yaml", kp=7.0)
    assert main(["tune", "pd"]) == main(["tune", "all", "--realism", "paper", "--gains", str(mine)]) == 0
    assert main(["tune", "pd", "--out", "sub.yaml"]) == 0
    assert [(out, gains) for _, out, gains in calls] == [
        ("tuned.yaml", DEFAULT_GAINS), ("tuned_realism.yaml", str(mine)), ("sub.yaml", DEFAULT_GAINS)]  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.yaml", "sub.yaml", "tuned.yaml", "tuned_realism.yaml"]
    assert "wrote tuned.yaml" in capsys.readouterr().out


IMPORT_ALL = """
import importlib, json, os, sys
import gymnasium  # sets PYGAME_HIDE_SUPPORT_PROMPT: a dependency's own, before the package is imported
before = dict(os.environ)
import m2r_gym
for layer in sys.argv[1:]:
    importlib.import_module(f"m2r_gym.{layer}")
after = dict(os.environ)
changed = {k: [before.get(k), after.get(k)] for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
print(json.dumps(changed))
"""


def test_import_m2r_gym_and_every_subpackage_changes_no_environment_variable():
    assert json.loads(_python(IMPORT_ALL, *LAYERS)) == {}


RENDER = """
import json, os, sys
import mujoco
from mujoco.rendering.classic import gl_context
default = gl_context.GLContext
from m2r_gym import Assembly
from m2r_gym.sim.render import needs_egl, render_assembly
frame = render_assembly(Assembly.paper_config("c"), width=80, height=60)
print(json.dumps({"needs_egl": needs_egl(), "mujoco_gl": os.environ.get("MUJOCO_GL"),
                  "restored": gl_context.GLContext is default, "frame": frame.tolist()}))
"""


def test_offscreen_frames_without_a_display_choose_egl_for_their_renderer_only():
    chosen = json.loads(_python(RENDER))
    assert chosen["needs_egl"] and chosen["mujoco_gl"] is None and chosen["restored"]
    told = json.loads(_python(RENDER, MUJOCO_GL="egl"))
    assert not told["needs_egl"] and told["mujoco_gl"] == "egl"
    frame = np.array(chosen["frame"], dtype=np.uint8)
    assert frame.shape == (60, 80, 3) and frame.std() > 10  # a picture, not a blank
    np.testing.assert_array_equal(frame, told["frame"])  # the same backend as MUJOCO_GL=egl draws


@pytest.mark.parametrize(
    ("platform", "env", "egl"),
    [
        ("linux", {}, True),
        ("linux", {"DISPLAY": ":0"}, False),
        ("linux", {"WAYLAND_DISPLAY": "wayland-0"}, False),
        ("linux", {"MUJOCO_GL": "osmesa"}, False),
        ("darwin", {}, False),
    ],
)
def test_egl_is_chosen_only_on_a_linux_without_a_display_or_a_backend(platform, env, egl, monkeypatch):
    from m2r_gym.sim import render

    for k in GL_VARIABLES:
        monkeypatch.delenv(k, raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.setattr(render.sys, "platform", platform)
    assert render.needs_egl() is egl


def test_sweep_outside_a_checkout_says_it_needs_one_before_any_work(tmp_path, monkeypatch, capsys):
    from m2r_gym.tools import sweep

    config = tmp_path / "sweep.yaml"
    config.write_text(yaml.safe_dump({"train": {"steps": 64}, "seeds": [0]}))
    monkeypatch.setattr(sweep, "checkout", lambda: None)  # as in a wheel install
    monkeypatch.chdir(tmp_path)  # and a working directory without baselines/
    assert main(["sweep", str(config), "--out", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("m2r sweep: error: m2r sweep trains with baselines/train.py, a script of the m2r_gym "
                          f"repository that an installed wheel does not hold (not in {tmp_path})")  # fmt: skip
    assert "pip download --no-deps --no-binary :all: m2r_gym" in err and err.count("\n") == 1
    assert not (tmp_path / "runs").exists()
    (tmp_path / "baselines").mkdir()
    (tmp_path / "baselines" / "train.py").write_text("")
    assert sweep.train_script() == tmp_path / "baselines" / "train.py"  # an unpacked sdist's
