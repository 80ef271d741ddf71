"""The layers (docs/architecture.md) hold: import-linter's contracts in pyproject.toml pass on the package, and fail
on a copy of it with an upward import planted at module level, one planted inside a function, or a circle."""

from __future__ import annotations

import ast
import importlib.util
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
LAYERS = CONFIG["contracts"][0]["layers"]


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` with the repository's contracts on the package found in ``root``."""
    code = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"
    return subprocess.run([sys.executable, "-c", code, "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
                          cwd=root, env={"PYTHONPATH": str(root), "PATH": ""}, capture_output=True, text=True,
                          timeout=120)  # fmt: skip


@pytest.fixture
def copy(tmp_path: Path) -> Path:
    """A copy of the package's Python files (no data) in ``tmp_path``."""
    shutil.copytree(ROOT / "m2r_gym", tmp_path / "m2r_gym", ignore=lambda d, names: [
        n for n in names if not n.endswith(".py") and not (Path(d) / n).is_dir()])  # fmt: skip
    return tmp_path


def plant(root: Path, module: str, line: str) -> None:
    path = root / Path(*module.split(".")).with_suffix(".py")
    path.write_text(path.read_text() + "\n" + line + "\n")


def test_the_package_keeps_its_layers():
    run = lint_imports(ROOT)
    assert run.returncode == 0, run.stdout[-3000:]
    assert "2 kept, 0 broken" in run.stdout


@pytest.mark.parametrize(
    ("plants", "message"),
    [
        ({"m2r_gym.robot.ways": "import m2r_gym.envs.track"}, "m2r_gym.robot is not allowed to import m2r_gym.envs"),
        (
            {"m2r_gym.envs.track": "def f():\n    from m2r_gym.learning import agent"},
            "m2r_gym.envs is not allowed to import m2r_gym.learning",
        ),
        (
            {"m2r_gym.sim.plant": "import m2r_gym.sim.render", "m2r_gym.sim.render": "import m2r_gym.sim.plant"},
            "No cycles are allowed in m2r_gym.sim",
        ),
    ],
    ids=["upward", "upward-inside-a-function", "circle"],
)
def test_a_planted_upward_import_or_circle_breaks_the_contracts(copy, plants, message):
    for module, line in plants.items():
        plant(copy, module, line)
    run = lint_imports(copy)
    assert run.returncode != 0
    assert message in run.stdout, run.stdout[-3000:]


def test_every_module_sits_in_a_layer():
    """The package root holds only ``__init__.py``: every other module is in a layer's folder (the contract is
    exhaustive, so a new folder must be placed in it too)."""
    package = ROOT / "m2r_gym"
    assert [p.name for p in package.glob("*.py")] == ["__init__.py"]
    folders = {p.parent.relative_to(package).parts[0] for p in package.glob("*/**/__init__.py")}
    assert folders == set(LAYERS)


def test_no_module_imports_the_package_root():
    """``import m2r_gym`` runs ``m2r_gym/__init__.py``, which imports the envs and the layers below: a module of a
    layer up to the envs that imported the root would import upwards through it, one above would hide what it
    uses. Only the command line, the top, may."""
    offenders = []
    for path in (ROOT / "m2r_gym").rglob("*.py"):
        if path.parent.name in ("m2r_gym", "cli"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module == "m2r_gym":
                names = ["m2r_gym"]
            if "m2r_gym" in names:
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders


def test_the_layer_picture_describes_the_enforced_layers():
    """docs/layers.py draws docs/figures/layers.png from the contract; it describes each layer of it, no other."""
    spec = importlib.util.spec_from_file_location("layers", ROOT / "docs" / "layers.py")
    layers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(layers)
    assert layers.layers() == LAYERS
    assert list(layers.ROLES) == LAYERS
