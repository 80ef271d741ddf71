"""What every ``m2r`` command's parser shares: help that shows the defaults, output-file checks, the gain set,
Ray options."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from m2r_gym.control.config import DEFAULT_GAINS, GAIN_SETS, controller_config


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


def gains(text: str) -> str:
    """An argparse ``type`` for a gain set: the name of a shipped one (:data:`~m2r_gym.control.config.GAIN_SETS`)
    or a YAML file of their format (``m2r tune --out FILE``), read now, so that a missing or malformed file is a
    usage error before any work is done. Returns ``text`` itself, which every ``gains`` argument takes."""
    try:
        controller_config(text)
    except ValueError as exc:  # ConfigError: a missing or malformed file, a wrong suffix
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def add_gains_argument(p: argparse.ArgumentParser, what: str) -> None:
    """``--gains NAME|FILE``, ``what`` they are the gains of, as every command that runs a controller has it."""
    p.add_argument("--gains", type=gains, default=DEFAULT_GAINS, metavar="NAME|FILE",
                   help=f"{what}: a shipped gain set ({', '.join(GAIN_SETS)}) or a YAML file that m2r tune "
                   "--out wrote")  # fmt: skip


def add_ray_arguments(p: argparse.ArgumentParser, what: str) -> None:
    """``--ray`` (``what`` it does) and ``--address``, as every command that can use Ray workers has them."""
    p.add_argument("--ray", action="store_true", help=what)
    p.add_argument("--address", metavar="ADDR", help="with --ray: a running Ray cluster's HEAD:PORT")
