"""Options shared by the subcommands that read a system config."""

from __future__ import annotations

import argparse

from ..config import Config
from ..errors import ConfigError


def add_config_arguments(p: argparse.ArgumentParser, required: bool = True) -> None:
    # CONF is optional for argparse even when required: --bvs.config=FILE may give it
    # instead, and load_config reports when neither does.
    p.add_argument("conf", nargs="?", metavar="CONF",
                   help="config file (thesis figure 3.2 syntax)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.OPTION=VALUE",
                   help="override an option (repeatable; lists as a,b,c)")
    p.add_argument("--bvs.config", dest="bvs_config", metavar="FILE",
                   help="config file (the original BVS spelling)")
    p.add_argument("--bvs.options", dest="bvs_options", action="append", default=[],
                   metavar="SEC.OPT=VAL:SEC.OPT2=A,B",
                   help="colon-separated overrides (the original BVS spelling)")


def split_bvs_options(text: str) -> list[str]:
    # Colons separate assignments; a colon inside a value would split it, as in the original.
    return [a for a in text.split(":") if a.strip()]


def load_config(args: argparse.Namespace) -> Config:
    path = args.conf or args.bvs_config
    if not path:
        raise ConfigError("no config file given (CONF or --bvs.config=FILE)")
    cfg = Config.from_file(path)
    for text in args.bvs_options:
        cfg.apply_overrides(split_bvs_options(text), "--bvs.options")
    cfg.apply_overrides(args.overrides, "--set")
    return cfg


def _whole_number(text: str, low: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}")
    return value


def non_negative_int(text: str) -> int:
    """argparse ``type=`` for counts that may be 0 (``--rounds``, ``--start``).

    Examples
    --------
    >>> non_negative_int("3")
    3
    >>> non_negative_int("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: '-1' is not a whole number >= 0
    """
    return _whole_number(text, 0, "a whole number >= 0")


def positive_int(text: str) -> int:
    """argparse ``type=`` for counts of at least 1 (``--workers``, ``--step``)."""
    return _whole_number(text, 1, "a whole number >= 1")
