"""``bvs`` entry point. Each subcommand lives in ``bvs.cli.cmd_<name>`` and defines
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``func(args) -> int``.

Every call builds every subcommand's parser, so a ``cmd_<name>`` module imports only
light modules at its top: heavy packages (numba, OpenCV, matplotlib, Dask, the web
server) and the registries that pull them in are imported in ``func``; choices and help
texts derived from such a registry go through :mod:`bvs.cli.lazy` (read when used or
shown). ``tests/cli/test_startup.py`` checks this.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from ..errors import BVSError

# Subcommand modules, in the order of ``bvs --help``.
COMMANDS = ("run", "config", "modules", "new_module", "stereo", "eval", "sweep", "dataset",
            "sim", "label", "bag")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bvs", description="BVS: modular vision framework and accessible-section detection")
    parser.add_argument("--version", action="version", version="bvs 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        modname = f"bvs.cli.cmd_{name}"
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:  # a listed command without its module: a broken install
                raise ImportError(f"bvs: subcommand {name!r} is listed in bvs.cli.main.COMMANDS "
                                  f"but its module {modname} is missing") from exc
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if not logging.getLogger().handlers:
        from .. import log as bvslog

        bvslog.configure()  # every tool logs as the framework does: "[level|name] message"
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # the reader of stdout went away (`bvs ... | head`): not an error
        _silence_stdout()
        return 141  # 128 + SIGPIPE, what a pipe writer killed by the signal reports
    except (BVSError, OSError) as exc:  # user errors and unusable files/ports: one line
        print(f"bvs {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"bvs {args.command}: interrupted", file=sys.stderr)
        return 130


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's final flush of what is still
    buffered does not fail on the broken pipe again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # no real stdout (a test's capture): nothing to flush
        pass


if __name__ == "__main__":
    sys.exit(main())
