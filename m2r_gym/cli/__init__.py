"""The ``m2r`` command line: ``m2r COMMAND --help`` for each command.

One module per command group (:mod:`.assemblies`, :mod:`.experiments`, :mod:`.search`, :mod:`.tools`), each with
its commands' functions and an ``add_commands`` that adds their parsers; :mod:`.arguments` holds what they share."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from m2r_gym import __version__
from m2r_gym.cli import assemblies, experiments, search, tools
from m2r_gym.cli.arguments import Parser
from m2r_gym.util.errors import USER_ERRORS

GROUPS = (assemblies, experiments, search, tools)


def parser() -> argparse.ArgumentParser:
    """The parser of ``m2r`` and every command, in the order of :data:`GROUPS`."""
    ap = Parser(prog="m2r", description="M2rBot modular robot toolkit.")
    ap.add_argument("--version", action="version", version=f"m2r_gym {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in GROUPS:
        group.add_commands(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``m2r``. A user error (:data:`~m2r_gym.util.errors.USER_ERRORS`: a ``ValueError``, an
    ``OSError`` or a :class:`~m2r_gym.util.errors.UserError`) prints one line, ``m2r COMMAND: error: ...``, and
    exits with status 2, as argparse does for a bad option; any other exception is a bug and shows its traceback."""
    args = parser().parse_args(argv)
    try:
        args.func(args)
    except USER_ERRORS as exc:
        print(f"m2r {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
