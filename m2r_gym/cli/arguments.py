"""What every ``m2r`` command's parser shares: help that shows the defaults, output-file checks, Ray options."""

from __future__ import annotations

import argparse
from collections.abc import Callable


class HelpFormatter(argparse.HelpFormatter):
    """Help that ends each option's line with its default (not where it is ``None``, which the help text
    explains, nor a flag's ``False``); list defaults as they are typed (``2 6``, not ``(2, 6)``)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text, default = action.help or "", action.default
        if default is None or default is False or default == argparse.SUPPRESS or "%(default)" in text:
            return text
        if not action.option_strings and action.nargs not in ("?", "*"):
            return text  # a required positional argument has no default
        shown = " ".join(map(str, default)) if isinstance(default, (list, tuple)) else str(default)
        return f"{text} (default: {shown.replace('%', '%%')})"


class Parser(argparse.ArgumentParser):
    """An argument parser (and, through ``add_subparsers``, every subcommand's) with :class:`HelpFormatter`."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)


def out_file(*suffixes: str) -> Callable[[str], str]:
    """An argparse ``type`` for an output file of one of ``suffixes`` (``".png"``): another is a usage error
    before any work is done, naming the suffixes."""

    def check(path: str) -> str:
        if not path.lower().endswith(suffixes):
            raise argparse.ArgumentTypeError(f"expected a {' or '.join(suffixes)} file, got {path!r}")
        return path

    return check


def add_ray_arguments(p: argparse.ArgumentParser, what: str) -> None:
    """``--ray`` (``what`` it does) and ``--address``, as every command that can use Ray workers has them."""
    p.add_argument("--ray", action="store_true", help=what)
    p.add_argument("--address", metavar="ADDR", help="with --ray: a running Ray cluster's HEAD:PORT")
