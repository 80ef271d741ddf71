"""The package as an index gets it: the sdist and the wheel built from it pass ``twine check``, the wheel holds
the package with its data and nothing of the repository around it, and its metadata carries
``m2r_gym.__version__`` and pyproject.toml's classifiers; ``m2r --version`` prints the version."""

import email
import json
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

import m2r_gym
from m2r_gym.cli import main

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "m2r_gym"
VERSION = m2r_gym.__version__
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


@pytest.fixture(scope="module")
def dists(tmp_path_factory) -> tuple[Path, Path]:
    """The wheel and the sdist, built without isolation: the installed setuptools, nothing downloaded (about
    5 s here; an isolated build fetches setuptools into two fresh environments, about 11 s)."""
    pytest.importorskip("build", reason="python -m build needs the build package (the dev extra)")
    out = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(ROOT)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    (wheel,) = out.glob("*.whl")
    (sdist,) = out.glob("*.tar.gz")
    assert wheel.name == f"m2r_gym-{VERSION}-py3-none-any.whl" and sdist.name == f"m2r_gym-{VERSION}.tar.gz"
    return wheel, sdist


def _data_files(root: Path) -> set[str]:
    """The package's data as pyproject.toml's package-data names it, relative to ``root``."""
    globs = ("py.typed", "configs/*.yaml", "agents/*/*")
    return {p.relative_to(root).as_posix() for g in globs for p in (root / "m2r_gym").glob(g)}


def test_the_version_is_defined_once():
    assert "version" not in PROJECT and "version" in PROJECT["dynamic"]
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert setuptools["dynamic"]["version"] == {"attr": "m2r_gym.util.version.__version__"}


def test_m2r_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out == f"m2r_gym {VERSION}\n"


def test_every_agent_a_command_defaults_to_is_shipped():
    from m2r_gym.learning.agent import (
        DEFAULT_AGENTS,
        EVENTS_AGENT,
        LOCOMOTION_AGENTS,
        MODULAR_AGENT,
        REALISM_AGENTS,
    )

    defaults = [*DEFAULT_AGENTS.values(), *LOCOMOTION_AGENTS.values(), MODULAR_AGENT, EVENTS_AGENT,
                *(path for agents in REALISM_AGENTS.values() for path in agents.values())]  # fmt: skip
    missing = [str(path) for path in defaults if not (path / "run.json").is_file()]
    assert not missing, f"default agents not shipped: {missing}"


def test_twine_check_passes(dists):
    pytest.importorskip("twine", reason="twine check needs twine (the dev extra)")
    res = subprocess.run([sys.executable, "-m", "twine", "check", "--strict", *map(str, dists)],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert res.returncode == 0 and res.stdout.count("PASSED") == 2, res.stdout + res.stderr


def test_the_wheel_holds_the_package_and_its_data_only(dists):
    names = set(zipfile.ZipFile(dists[0]).namelist())
    assert {n.split("/")[0] for n in names} == {"m2r_gym", f"m2r_gym-{VERSION}.dist-info"}  # no tests/, docs/
    modules = {p.relative_to(ROOT).as_posix() for p in PACKAGE.rglob("*.py")}
    assert modules <= names and "m2r_gym/envs/track.py" in modules
    data = _data_files(ROOT)
    assert data <= names and "m2r_gym/py.typed" in data
    assert {"m2r_gym/configs/protocol.yaml", "m2r_gym/configs/protocol_locomotion.yaml"} <= data
    agents = sorted(p.name for p in (PACKAGE / "agents").iterdir() if p.is_dir())
    assert agents, "no shipped agents in the source tree"
    for agent in agents:  # an SB3 run, or a gait student (m2r_gym.learning.gait_student: its weights, no VecNormalize)
        student = json.loads((PACKAGE / "agents" / agent / "run.json").read_text())["algo"] == "gait_student"
        parts = ("model.pt", "run.json") if student else ("model.zip", "run.json", "vecnormalize.pkl")
        assert {f"m2r_gym/agents/{agent}/{f}" for f in parts} <= names, f"agent {agent} incomplete in the wheel"
    assert "m2r_gym/data/experts.jsonl" in names  # the expert library
    assert not [n for n in names if "/tests/" in n or "/docs/" in n or n.endswith(".pyc")]


def test_the_wheel_metadata_has_the_version_classifiers_and_command(dists):
    with zipfile.ZipFile(dists[0]) as wheel:
        meta = email.message_from_bytes(wheel.read(f"m2r_gym-{VERSION}.dist-info/METADATA"))
        entry_points = wheel.read(f"m2r_gym-{VERSION}.dist-info/entry_points.txt").decode()
    assert meta["Name"] == "m2r_gym" and meta["Version"] == VERSION and meta["License-Expression"] == "MIT"
    classifiers = meta.get_all("Classifier")
    assert classifiers == PROJECT["classifiers"]
    assert {
        "Intended Audience :: Science/Research",
        "Programming Language :: Python :: 3.11",
        "Programming Language :: Python :: 3.12",
        "Topic :: Scientific/Engineering :: Artificial Intelligence",
        "Topic :: Scientific/Engineering :: Physics",
    } <= set(classifiers)
    assert meta["Requires-Python"] == ">=3.11" and "m2r = m2r_gym.cli:main" in entry_points
    assert "# m2r_gym" in meta.get_payload()  # the README as the long description


def test_the_sdist_holds_the_sources_and_tests_but_not_the_pictures(dists):
    top = f"m2r_gym-{VERSION}/"
    with tarfile.open(dists[1]) as sdist:
        names = {n.removeprefix(top) for n in sdist.getnames()}
    assert {"pyproject.toml", "README.md", "CHANGELOG.md", "tests/conftest.py", "tests/test_package.py"} <= names
    assert {"baselines/train.py", "configs/ppo.yml", "docs/benchmarks.json", "docs/envs.md"} <= names
    assert _data_files(ROOT) <= names
    pictures = {n for n in names if n.startswith("docs/figures/") and n.endswith(".png")}
    assert pictures == {"docs/figures/show_example.png"}  # the one a test reads
