"""``bvs run CONF``: start a system with the interactive shell, or headless.

The run ends with a one-line summary on stderr (:meth:`bvs.info.RunSummary.line`) and
exit status 0 for a clean stop, 1 when a module went wrong (see ``EXIT_CODES``).
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
import traceback
from collections.abc import Iterator
from typing import TYPE_CHECKING

from .common import add_config_arguments, load_config, non_negative_int

if TYPE_CHECKING:  # the framework is imported by `run`, not by every bvs call's parser
    from ..framework import BVS


class _Terminated(BaseException):
    """SIGTERM in shell mode; a BaseException that module error handling does not catch."""


EXIT_CODES = """\
exit status:
  0    a clean stop: --rounds reached, SHUTDOWN from a module (e.g. a source at the end
       of its data), Ctrl-C, SIGTERM, or quit/EOF in the shell
  1    a module went wrong: it raised in execute() (whatever its onError), failed in
       setup(), reported a fault (Module.fault, e.g. a recorder that could not write),
       exceeded maxExecuteTime, failed in teardown(), or was abandoned stuck in execute()
  2    the command line or the config is wrong; nothing was started
  130  interrupted twice (a second Ctrl-C/SIGTERM while the round was still running)
the last line on stderr sums the run up, e.g.
  bvs: 120 rounds run, stopped by SHUTDOWN from c after 2 module exceptions (calib: 2)"""


def register(sub) -> None:
    p = sub.add_parser("run", help="run a system (interactive shell unless --no-shell)",
                       description="Run a system: the interactive shell, or headless with "
                                   "--no-shell.",
                       epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config_arguments(p)
    p.add_argument("--no-shell", action="store_true",
                   help="run headless until SHUTDOWN, --rounds, Ctrl-C or SIGTERM")
    p.add_argument("--rounds", type=non_negative_int, default=None,
                   help="stop after N rounds (headless)")
    p.add_argument("--debug", action="store_true",
                   help="print the traceback of a module's failed setup, not just its line")
    # The live browser view (docs/gui.md); bvs.web.gui is imported only when asked for.
    p.add_argument("--gui", action="store_true",
                   help="serve the live browser view and print its URL (also with --no-shell)")
    p.add_argument("--gui-port", type=non_negative_int, default=None, metavar="N",
                   help="port of the GUI (default: a free one); implies --gui")
    p.add_argument("--gui-host", default=None, metavar="ADDR",
                   help="address of the GUI (default 127.0.0.1); any other makes the system "
                        "controllable from the network (prints a warning); implies --gui")
    p.add_argument("--gui-open", action="store_true",
                   help="open the GUI in the default browser; implies --gui")
    p.add_argument("--gui-cpu", type=_percent, default=None, metavar="PERCENT",
                   help="share of one core the GUI's viewports may use for their frames "
                        "(default 5; beyond it their frame rates go down, so the rounds "
                        "keep their speed); implies --gui")
    p.set_defaults(func=run)


def _percent(text: str) -> float:
    """``--gui-cpu``: a percentage of one core, above 0 and at most 100."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a percentage, got {text!r}") from None
    if not 0.0 < value <= 100.0:
        raise argparse.ArgumentTypeError(f"must be above 0 and at most 100, got {text!r}")
    return value


def run(args) -> int:
    from ..check import check_config
    from ..errors import SetupError
    from ..framework import BVS
    from ..info import RunSummary

    cfg = load_config(args)
    # What `bvs config CONF --check` finds, before anything is set up: all errors at once.
    problems = check_config(cfg)
    if any(p.severity == "error" for p in problems):
        for p in problems:
            print(f"bvs run: {p}", file=sys.stderr)
        print("bvs run: nothing was started; `bvs config CONF --check` lists these problems",
              file=sys.stderr)
        return 2
    try:
        system = BVS(config=cfg)
    except SetupError as exc:  # one line naming the module; exit 1, not a usage error
        if args.debug:
            traceback.print_exc()
        print(f"bvs run: error: {exc}", file=sys.stderr)
        failed = {getattr(exc, "module_id", None) or "?": str(exc)}
        print(RunSummary(rounds=0, ended_by="not run", setup_failures=failed).line(),
              file=sys.stderr)
        return 1
    abandon = [False]  # set when the user gave up on a module stuck in execute()
    try:
        if args.no_shell:
            _headless(system, args.rounds, abandon, args)
        else:
            _interactive(system, abandon, args)
    finally:
        system.quit(abandon=abandon[0])
        if "bvs.web.gui" in sys.modules:  # the GUI was started (--gui or the shell's gui)
            sys.modules["bvs.web.gui"].stop_guis(system)
        print(system.outcome().line(), file=sys.stderr)
    return system.outcome().exit_code


def _gui_requested(args) -> bool:
    return args is not None and bool(args.gui or args.gui_port is not None or args.gui_host
                                     or args.gui_open or args.gui_cpu is not None)


def _interactive(system: BVS, abandon: list[bool], args=None) -> None:
    from ..shell import Shell
    from ..shell.repl import request_exit, run_shell
    shell = Shell(system)
    if _gui_requested(args):
        from ..web.gui import start_gui_from_args

        start_gui_from_args(shell, args)

    def terminate(signum, frame):
        # The interactive prompt ends as on EOF; raising inside prompt_toolkit's
        # event loop would leave it half built.
        if not request_exit():
            abandon[0] = shell.quit_pending  # a quit already waits for a stuck module
            raise _Terminated  # piped commands: unwinds to system.quit(), teardown runs

    old = signal.signal(signal.SIGTERM, terminate)
    try:
        run_shell(system, shell=shell)
    except _Terminated:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        if not system.stopped and system.info.round:
            system.control.ended_by = "quit"  # the user's quit, not the last step's count


def _headless(system: BVS, rounds: int | None, abandon: list[bool], args=None) -> None:
    interrupted = []
    shell = None
    if _gui_requested(args):
        from ..shell import Shell
        from ..web.gui import run_until_quit, start_gui_from_args

        shell = Shell(system)
        start_gui_from_args(shell, args)

    def stop(signum, frame):
        name = signal.Signals(signum).name
        if interrupted:  # second signal: give up waiting for the round to end
            abandon[0] = True
            print(f"\nbvs: {name} again: not waiting for the round to end", file=sys.stderr)
            raise KeyboardInterrupt
        interrupted.append(signum)
        print(f"\nbvs: {name}: stopping after this round", file=sys.stderr)
        system.request_stop(name)

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        if shell is not None:
            run_until_quit(system, shell, rounds)  # a pause from the GUI keeps it alive
            if shell.done and not system.stopped:
                system.control.ended_by = "quit"  # the GUI's quit, not the pause it made
        else:
            with progress_lines(system):
                system.run(rounds=rounds)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def progress_lines(system: BVS, every: float = 10.0, stream=None) -> Iterator[None]:
    """While the block runs, write ``bvs: round N, R rounds/s`` to ``stream`` (stderr) every
    ``every`` seconds, so that a long headless run shows it is alive; only on a terminal
    unless ``stream`` is given (scripts and logs keep their output as it was)."""
    out = stream if stream is not None else sys.stderr
    if stream is None and not out.isatty():
        yield
        return
    done = threading.Event()

    def report() -> None:
        while not done.wait(every):
            info = system.info
            print(f"bvs: round {info.round}, {info.fps:.1f} rounds/s", file=out, flush=True)

    thread = threading.Thread(target=report, name="bvs-progress", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join(1.0)
