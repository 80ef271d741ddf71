"""The docs site (mkdocs.yml) builds with --strict, and its API reference documents the public API."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MISSING = [m for m in ("mkdocs", "material", "mkdocstrings_handlers.python") if importlib.util.find_spec(m) is None]
pytestmark = pytest.mark.skipif(bool(MISSING), reason=f"the docs extra is not installed (no {', '.join(MISSING)}): "
                                "pip install -e '.[docs]'")  # fmt: skip

# public names that each API page documents, as mkdocstrings' anchors
API = {
    "m2r_gym": ("Assembly", "sample_assembly", "build_mjspec", "enumerate_assemblies", "split_of"),
    "dynamics": ("generate", "GeneratedDynamics", "RigidBodyTree.terms"),
    "control": ("make_controller", "FuzzyRobustAdaptiveController", "PDController", "ComputedTorqueController"),
    "envs": ("TrackEnv", "LocomotionEnv", "ReachEnv", "EnvConfig", "M2rVectorEnv", "AnalyticBaseline"),
    "learning": ("agent.Agent", "gait_student.GaitStudent"),
    "search": ("tune.tune", "gait.search_module_gait", "experts.build_library"),
    "evaluation": ("protocol.Protocol", "tasks.Task", "tasks.run_episode", "rollout.rollout", "statistics.gains"),
    "experiments": ("compare.compare", "benchmark.benchmark"),
    "policies": ("ModularPolicy", "TreeTransformer"),
}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)]
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # no theme banner
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_api_reference_documents_the_public_api(site):
    for page, names in API.items():
        html = (site / "api" / page / "index.html").read_text()
        module = "m2r_gym" if page == "m2r_gym" else f"m2r_gym.{page}"
        missing = [n for n in names if f'id="{module}.{n}"' not in html]
        assert not missing, f"api/{page}.md lacks {missing}"


def test_docstrings_rest_markup_is_rendered_as_markdown(site):
    html = (site / "api" / "envs" / "index.html").read_text()
    assert "<td><code>joint_module</code></td>" in html  # TrackEnv's observation table, a reST simple table
    assert "``" not in html and ":class:`" not in html and "====" not in html


def test_benchmarks_page_and_the_docs_links_to_it(site):
    assert "Benchmarks" in (site / "BENCHMARKS" / "index.html").read_text()
    assert 'href="../BENCHMARKS/"' in (site / "assemblies" / "index.html").read_text()
