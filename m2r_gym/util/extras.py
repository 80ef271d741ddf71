"""Optional libraries: imported where they are used, or a one-line error that says what to install.

``pip install m2r_gym`` brings the envs, the dynamics, the analytic controllers and every command that needs
nothing more; training, tuning, the statistics of ``m2r compare``, Ray and MuJoCo Warp come with the extras of
``pyproject.toml``'s ``[project.optional-dependencies]`` (``train``, ``eval``, ``ray``, ``warp``).
Nothing that ``import m2r_gym`` or ``m2r_gym.cli`` loads imports an optional library at module level
(tests/test_extras.py checks it): each is imported inside the functions that use it, through :func:`require`
where a command reaches it, so that a missing one is a one-line error.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from m2r_gym.util.errors import UserError

#: an optional library's import name → what to ``pip install`` for it: the extra of pyproject.toml that brings it
INSTALLS = {
    "cma": "m2r_gym[eval]",
    "optuna": "m2r_gym[eval]",
    "rliable": "m2r_gym[eval]",
    "ray": "m2r_gym[ray]",
    "sb3_contrib": "m2r_gym[train]",
    "sbx": "m2r_gym[sbx]",  # an agent a user trained with SBX (m2r benchmark --agent-set)
    "stable_baselines3": "m2r_gym[train]",
    "torch": "m2r_gym[train]",
    "pinocchio": "pin",  # only m2r bench dynamics' reference; in no extra but dev
    "mujoco_warp": "m2r_gym[warp]",
}


class MissingExtra(ImportError, UserError):
    """An optional library is not installed. An :class:`ImportError`, and a :class:`~m2r_gym.util.errors.UserError`
    so that ``m2r`` prints its message as one line and exits with status 2 (:func:`m2r_gym.cli.main`)."""


def require(module: str, what: str) -> ModuleType:
    """``importlib.import_module(module)`` (a module of a library in :data:`INSTALLS`, e.g. ``"ray.rllib"``),
    or a :class:`MissingExtra` naming ``what`` needs it and what to install:
    ``"statistics: needs rliable: pip install 'm2r_gym[eval]'"``.

    When the library is installed but importing it fails (a missing or incompatible dependency of its own),
    the message adds that import error.
    """
    top = module.partition(".")[0]
    install = INSTALLS[top]  # a KeyError for a library missing from the table: a bug, not a user's error
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        absent = isinstance(exc, ModuleNotFoundError) and exc.name in (top, module)
        why = "" if absent else f" (importing {module} failed: {exc})"
        raise MissingExtra(f"{what}: needs {top}: pip install '{install}'{why}") from None
