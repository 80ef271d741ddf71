"""A base install (no extras) works: nothing that ``import m2r_gym`` or the ``m2r`` command line loads imports an
optional library, and a command that needs one fails with one line that says what to install (m2r_gym/util/extras.py).
.ci/base_install.sh checks the same in a fresh environment without the extras."""

import ast
import importlib
import json
import re
import subprocess
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

from m2r_gym.cli import main
from m2r_gym.learning.agent import LOADERS, Agent
from m2r_gym.util.extras import INSTALLS, MissingExtra, require
from m2r_gym.util.resources import AGENTS

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
# SB3 and torch components: they subclass SB3 and torch classes, so they need the train extra to be imported at all
SB3_MODULES = ("m2r_gym.policies", "m2r_gym.learning.sb3", "m2r_gym.learning.gait_student")


def dist_name(requirement: str) -> str:
    """A requirement's distribution name, normalised (PEP 503): ``"ray[tune,rllib]>=2.40"`` → ``"ray"``."""
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9._-]+", requirement).group()).lower()


def extra_modules() -> set[str]:
    """The top-level modules of the installed distributions that only pyproject.toml's extras list."""
    base = {dist_name(r) for r in PROJECT["dependencies"]}
    extras = {dist_name(r) for reqs in PROJECT["optional-dependencies"].values() for r in reqs} - base
    return {m for m, dists in packages_distributions().items() if extras & {dist_name(d) for d in dists}}


# in a fresh interpreter: the optional modules imported by m2r_gym and the CLI's parser, then the ones each other
# module of the package adds when imported
IMPORTS = """
import importlib, json, pathlib, sys
optional = set(json.loads(sys.argv[1]))
loaded = lambda: optional & {name.partition(".")[0] for name in sys.modules}
import m2r_gym, m2r_gym.cli
m2r_gym.cli.parser()
out = {"cli": sorted(loaded()), "modules": {}}
seen = loaded()
for path in sorted(pathlib.Path(m2r_gym.__file__).parent.rglob("*.py")):
    name = ".".join(path.relative_to(pathlib.Path(m2r_gym.__file__).parents[1]).with_suffix("").parts)
    name = name.removesuffix(".__init__")
    if not name.startswith(tuple(sys.argv[2:])):
        importlib.import_module(name)
        if loaded() - seen:
            out["modules"][name] = sorted(loaded() - seen)
        seen = loaded()
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def imported() -> dict:
    optional = sorted(extra_modules() | set(INSTALLS))
    run = subprocess.run([sys.executable, "-c", IMPORTS, json.dumps(optional), *SB3_MODULES],
                         capture_output=True, text=True, check=True, cwd=ROOT)  # fmt: skip
    return json.loads(run.stdout)


def test_the_extras_libraries_are_found():
    """What the import checks look for holds the extras' libraries, found from pyproject.toml (the dev venv has
    them all)."""
    assert {"rliable", "optuna", "cma", "pandas", "ray", "torch", "stable_baselines3", "mujoco_warp"} <= extra_modules()


def test_import_m2r_gym_and_the_cli_import_no_optional_library(imported):
    assert imported["cli"] == []


def test_no_module_imports_an_optional_library_at_import(imported):
    """Every module but the SB3 components imports its optional libraries inside the functions that use them."""
    assert imported["modules"] == {}


def block(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    """Make module ``name`` unimportable, as if it were not installed (``None`` in ``sys.modules`` makes the
    import raise ImportError), its submodules too where an earlier test imported them."""
    for key in [k for k in sys.modules if k.startswith(name + ".")] + [name]:
        monkeypatch.setitem(sys.modules, key, None)


@pytest.mark.parametrize(
    ("missing", "args", "install"),
    [
        ("rliable", ["compare", "--methods", "pd", "--out", "OUT"], "m2r_gym[eval]"),
        ("optuna", ["tune", "pd", "--trials", "1", "--out", "OUT.yaml"], "m2r_gym[eval]"),
        ("cma", ["gait", "ASM", "--budget", "2"], "m2r_gym[eval]"),
        (
            "stable_baselines3",
            ["compare", "--methods", "pd", "residual_rl", "--agent", "AGENT", "--out", "OUT"],
            "m2r_gym[train]",
        ),  # a trained agent (without --agent: the zero residual, which needs no SB3)
        ("stable_baselines3", ["bench", "policies", "--quick"], "m2r_gym[train]"),
        ("ray", ["compare", "--methods", "pd", "--ray", "--out", "OUT"], "m2r_gym[ray]"),
        ("pinocchio", ["bench", "dynamics", "--quick"], "pin"),
    ],
)
def test_a_command_without_its_extra_fails_with_one_line_naming_it(missing, args, install, monkeypatch, tmp_path,
                                                                    capsys):  # fmt: skip
    asm = tmp_path / "asm.json"
    assert main(["sample", "--seed", "1", "--n-modules", "2", "3", "--out", str(asm)]) == 0
    capsys.readouterr()
    block(monkeypatch, missing)
    out = tmp_path / "out"
    given = {"ASM": str(asm), "AGENT": str(AGENTS / "track_residual_ppo")}
    argv = [given.get(a, a.replace("OUT", str(out))) for a in args]
    assert main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"m2r {args[0]}: error: ")
    assert lines[0].endswith(f"needs {missing}: pip install '{install}'")
    if missing == "rliable":
        assert not out.exists()  # refused before any work


def test_require_names_a_failing_import_of_an_installed_library(monkeypatch, tmp_path):
    (tmp_path / "cma.py").write_text("import a_dependency_cma_lacks\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "cma", raising=False)
    with pytest.raises(MissingExtra, match="pip install 'm2r_gym\\[eval\\]'.*No module named 'a_dependency_cma_lacks'"):
        require("cma", "gait search")
    block(monkeypatch, "cma")
    with pytest.raises(MissingExtra) as exc:
        require("cma", "gait search")
    assert str(exc.value) == "gait search: needs cma: pip install 'm2r_gym[eval]'"
    assert isinstance(exc.value, RuntimeError)  # what m2r turns into one line and exit status 2


@pytest.mark.parametrize("module", sorted(INSTALLS))
def test_the_install_named_for_a_library_brings_it(module):
    """Each library's extra in pyproject.toml lists a distribution that provides it."""
    extra = re.fullmatch(r"m2r_gym\[(\w+)\]", INSTALLS[module])
    listed = {dist_name(r) for r in PROJECT["optional-dependencies"][extra[1] if extra else "dev"]}
    if extra is None:  # pinocchio: a distribution in no extra but dev (its files hide it from packages_distributions)
        assert dist_name(INSTALLS[module]) in listed
        return
    provided = {dist_name(d) for d in packages_distributions().get(module, ())}
    if not provided:
        pytest.skip(f"{module} is not installed")
    assert provided & listed, f"{module} comes from {provided}, none of them in the {extra[1]} extra {listed}"


def test_agents_depend_on_the_rllib_module_one_way(monkeypatch, tmp_path):
    """agent.py names the RLlib loader by its import path and never imports m2r_gym.learning.rllib (which builds on it);
    Agent.load still loads an RLlib run through it."""
    tree = ast.parse((ROOT / "m2r_gym" / "learning" / "agent.py").read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not [m for m in imported if m.startswith("m2r_gym.learning.rllib")]
    for path in LOADERS.values():
        module, _, name = path.partition(":")
        loader = getattr(importlib.import_module(module), name)
        assert issubclass(loader, Agent) and "load" in vars(loader)
    (tmp_path / "run.json").write_text(json.dumps({"algo": "rllib_ppo"}))
    block(monkeypatch, "ray")
    with pytest.raises(MissingExtra, match=re.escape("RLlib agents: needs ray: pip install 'm2r_gym[ray]'")):
        Agent.load(tmp_path)
