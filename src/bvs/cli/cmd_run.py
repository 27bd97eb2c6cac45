"""``bvs run CONF``: start a system with the interactive shell, or headless."""

from __future__ import annotations

import signal
import sys

from ..check import check_config
from ..framework import BVS
from .common import add_config_arguments, load_config, non_negative_int


class _Terminated(BaseException):
    """SIGTERM in shell mode; a BaseException that module error handling does not catch."""


def register(sub) -> None:
    p = sub.add_parser("run", help="run a system (interactive shell unless --no-shell)")
    add_config_arguments(p)
    p.add_argument("--no-shell", action="store_true",
                   help="run headless until SHUTDOWN, --rounds, Ctrl-C or SIGTERM")
    p.add_argument("--rounds", type=non_negative_int, default=None,
                   help="stop after N rounds (headless)")
    p.set_defaults(func=run)


def run(args) -> int:
    cfg = load_config(args)
    # What `bvs config CONF --check` finds, before anything is set up: all errors at once.
    problems = check_config(cfg)
    if any(p.severity == "error" for p in problems):
        for p in problems:
            print(f"bvs run: {p}", file=sys.stderr)
        print("bvs run: nothing was started; `bvs config CONF --check` lists these problems",
              file=sys.stderr)
        return 2
    system = BVS(config=cfg)
    try:
        if args.no_shell:
            return _headless(system, args.rounds)
        from ..shell.repl import request_exit, run_shell

        def terminate(signum, frame):
            # The interactive prompt ends as on EOF; raising inside prompt_toolkit's
            # event loop would leave it half built.
            if not request_exit():
                raise _Terminated  # piped commands: unwinds to system.quit(), teardown runs

        old = signal.signal(signal.SIGTERM, terminate)
        try:
            run_shell(system)
        except _Terminated:
            pass
        finally:
            signal.signal(signal.SIGTERM, old)
        return 0
    finally:
        system.quit()


def _headless(system: BVS, rounds: int | None) -> int:
    interrupted = []

    def stop(signum, frame):
        if interrupted:  # second signal: give up waiting for the round to end
            raise KeyboardInterrupt
        interrupted.append(signum)
        print(f"\nbvs: {signal.Signals(signum).name}: stopping after this round",
              file=sys.stderr)
        system.request_stop()

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        n = system.run(rounds=rounds)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    print(f"bvs: {n} rounds run, "
          f"{'stopped by SHUTDOWN' if system.stopped else 'stopped'}", file=sys.stderr)
    return 0
