"""Draw docs/figures/layers.png, the layer diagram of docs/architecture.md, from the import-linter contract.

    python docs/layers.py      # from the repository root; needs matplotlib (a core dependency)

The layers and their order come from pyproject.toml's ``[tool.importlinter]`` layers contract, the one that
``make test`` enforces; the descriptions from :data:`ROLES` (tests/test_architecture.py checks both name the
same layers).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

ROOT = Path(__file__).resolve().parents[1]
ROLES = {
    "cli": "the m2r command line: one module per command group",
    "tools": "speed benchmarks (m2r bench), soak tests, training sweeps, generated doc blocks",
    "experimental": "prototypes outside the stable API: the batched MuJoCo Warp simulation",
    "experiments": "m2r compare, the benchmark card, the paper's experiments",
    "search": "gain tuning (Optuna), gait search (CMA-ES), the expert library",
    "evaluation": "protocols, task descriptions, rollouts, statistics, reports",
    "learning": "trained agents (SB3, RLlib), their glue, the gait student",
    "policies": "morphology-aware torch policies: module tokens, Tree Transformer, GNN",
    "envs": "Gymnasium envs Track-v0, Reach-v0, Locomotion-v0 and their vector envs",
    "control": "the fuzzy robust adaptive controller, PD, computed torque, the CPG",
    "dynamics": "generated equations of motion M(q), C(q, q̇), G(q); dynamics classes",
    "sim": "MuJoCo model of an assembly, plant, hardware presets, rendering",
    "robot": "modules, the 12 connection ways, assemblies and their sampling (no MuJoCo)",
    "util": "optional libraries, package data, timing, the Ray session",
}


def layers() -> list[str]:
    """The layers, top to bottom, as the contract lists them."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return next(c for c in config["contracts"] if c["type"] == "layers")["layers"]


def draw(out: Path = ROOT / "docs" / "figures" / "layers.png") -> Path:
    names = layers()
    fig, ax = plt.subplots(figsize=(11.0, 0.5 * len(names) + 0.5))
    ax.set_xlim(0, 10)
    ax.set_ylim(-0.7, len(names))
    ax.axis("off")
    for i, name in enumerate(names):
        y = len(names) - 1 - i
        ax.add_patch(FancyBboxPatch((0.2, y + 0.12), 9.6, 0.62, boxstyle="round,pad=0.02", fc="#e8eef7", ec="#4a6fa5"))
        ax.text(0.45, y + 0.43, f"m2r_gym.{name}", fontsize=10, fontweight="bold", va="center", family="monospace")
        ax.text(2.6, y + 0.43, ROLES[name], fontsize=8.5, va="center")
        if i < len(names) - 1:
            ax.add_patch(FancyArrowPatch((9.45, y + 0.12), (9.45, y - 0.26), arrowstyle="-|>", mutation_scale=10,
                                         color="#4a6fa5"))  # fmt: skip
    ax.text(0.2, -0.45, "Each layer imports only from the layers below it (arrows: imports), imports inside functions "
            "included;\nno circle inside a layer. Checked by lint-imports in make test (tests/test_architecture.py).",
            fontsize=8)  # fmt: skip
    fig.subplots_adjust(left=0.01, right=0.99, top=0.99, bottom=0.01)
    fig.savefig(out, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(draw())
