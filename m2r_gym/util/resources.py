"""The package's data files, located in one place through :mod:`importlib.resources`.

``CONFIGS`` (the shipped YAML files: module parameters, gain sets, gait, protocols, benchmark),
``AGENTS`` (the shipped agents) and ``DATA`` (the expert library) are folders inside the installed
package; nothing in the package writes to them. :func:`checkout` is the source tree the package was
installed from in editable mode, if any (the docs and the training scripts live there, not in a wheel).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

PACKAGE = Path(str(files("m2r_gym")))
CONFIGS = PACKAGE / "configs"
AGENTS = PACKAGE / "agents"
DATA = PACKAGE / "data"


def checkout() -> Path | None:
    """The repository the package runs from (an editable install or ``PYTHONPATH``): the folder above the
    package holding ``pyproject.toml``; ``None`` for a wheel install."""
    root = PACKAGE.parent
    return root if (root / "pyproject.toml").is_file() and (root / "baselines").is_dir() else None
