"""Shell commands: one line in, text out. The line editor is in :mod:`.repl`."""

from __future__ import annotations

import shlex
import threading
from collections.abc import Callable

from ..errors import BVSError
from ..framework import BVS, waiting_text
from ..log import set_level
from .module_commands import ModuleCommand, declared_commands, reply

#: Seconds in execute() after which pause, quit, step and stats name the module waited for.
STUCK_AFTER = 0.5
#: Seconds in execute() after which load, unload, set and hotswap give up (not applied).
COMMAND_PATIENCE = 3.0

HELP = """\
commands:
  run | r | continue | c      run rounds continuously (in the background)
  step | s | <empty line> [N] run one round (or N rounds)
  pause | p                   pause after the current round
  hotswap | hs ID             reload the source of module ID, keep its state
  load SPEC                   load a module, e.g. load +x(Multiply).inValue(counter.out)
  unload ID                   unload a module
  set SECTION.OPTION=VALUE    change an option (applied between rounds)
  stats                       module and pool timings and counters
  modules                     ids, libraries, pools and connections
  log LOGGER LEVEL            set a logger's level (0 error .. 3 debug, 4+ user)
  gui                         start the live browser view and print its URL
  NAME [ID] [ARGS]            a command of a loaded module, e.g. a Player's seek T,
                              skip N, back N, rewind, rate R (ID: which module, needed
                              when several have the command)
  help | h                    this text
  quit | q                    stop and tear down (EOF also quits); while a module
                              is stuck in execute(), quit again to abandon it"""


# Commands whose argument is config text (quotes and spaces significant).
RAW_ARGUMENT = frozenset({"set", "load"})


class Shell:
    """Interpret shell command lines against a :class:`BVS` system.

    ``execute(line)`` returns the text to print and never raises for user
    mistakes; ``done`` turns true after ``quit``.
    """

    def __init__(self, system: BVS) -> None:
        self.system = system
        self.done = False
        #: A quit waits for a module stuck in execute(); a second quit abandons it.
        self.quit_pending = False
        #: Called (from another thread) when a pending quit completes by itself.
        self.wake: Callable[[], object] | None = None
        #: The live GUI's server once ``gui`` (or ``bvs run --gui``) started it.
        self.gui = None
        system.command_patience = COMMAND_PATIENCE  # a stuck module must not freeze us
        self._table: dict[str, Callable[[list[str]], str]] = {}
        for names, fn in (
            (("run", "r", "continue", "c"), self.cmd_run),
            (("step", "s"), self.cmd_step),
            (("pause", "p"), self.cmd_pause),
            (("hotswap", "hs"), self.cmd_hotswap),
            (("load",), self.cmd_load),
            (("unload",), self.cmd_unload),
            (("set",), self.cmd_set),
            (("stats",), self.cmd_stats),
            (("modules",), self.cmd_modules),
            (("log",), self.cmd_log),
            (("gui",), self.cmd_gui),
            (("help", "h", "?"), self.cmd_help),
            (("quit", "q", "exit"), self.cmd_quit),
        ):
            for n in names:
                self._table[n] = fn

    @property
    def command_names(self) -> list[str]:
        """The built-in commands and those of the loaded modules."""
        return sorted(set(self._table) | set(self.module_commands()))

    def module_commands(self) -> dict[str, list[tuple[str, ModuleCommand]]]:
        """Command name -> (module id, command) of every loaded module that declares it
        (see :mod:`.module_commands`); a built-in command's name is never a module's."""
        found: dict[str, list[tuple[str, ModuleCommand]]] = {}
        for mid, handle in list(self.system.modules.items()):
            for name, cmd in declared_commands(handle.instance).items():
                if name not in self._table:
                    found.setdefault(name, []).append((mid, cmd))
        return found

    def execute(self, line: str) -> str:
        name, _, rest = line.strip().partition(" ")
        if name.lower() in RAW_ARGUMENT:
            # The config syntax keeps quoted text exactly: hand it over unsplit.
            words = [name, rest.strip()] if rest.strip() else [name]
        else:
            try:
                words = shlex.split(line)
            except ValueError as exc:
                return f"error: {exc}"
        if not words:
            words = ["step"]
        fn = self._table.get(words[0].lower())
        if fn is None:
            if words[0] in self.module_commands():
                return self._guarded(lambda: self.cmd_module(words[0], words[1:]))
            return f"unknown command {words[0]!r}; type 'help' for the list of commands"
        return self._guarded(lambda: fn(words[1:]))

    @staticmethod
    def _guarded(call: Callable[[], str]) -> str:
        try:
            return call()
        except BVSError as exc:
            return f"error: {exc}"
        except Exception as exc:  # a shell never dies of a command
            return f"error: {type(exc).__name__}: {exc}"

    # -- commands -------------------------------------------------------------

    def _stopped_note(self) -> str:
        return "the system has stopped (SHUTDOWN); quit to tear down" if \
            self.system.stopped else ""

    def cmd_help(self, args: list[str]) -> str:
        rows = []
        for name, targets in sorted(self.module_commands().items()):
            ids, cmd = [mid for mid, _ in targets], targets[0][1]
            ident = " [ID]" if len(ids) > 1 else ""
            rows.append((f"{name}{ident} {cmd.usage}".rstrip(), f"{', '.join(ids)}: {cmd.help}"))
        if not rows:
            return HELP
        width = max(28, *(len(usage) + 1 for usage, _ in rows))  # as the list above
        return "\n".join([HELP, "commands of the loaded modules:",
                          *(f"  {usage:<{width}}{text}" for usage, text in rows)])

    def cmd_module(self, name: str, args: list[str]) -> str:
        """``NAME [ID] ARGS``: call a loaded module's command (see :mod:`.module_commands`)."""
        targets = dict(self.module_commands()[name])
        if args and args[0] in targets:
            mid, args = args[0], args[1:]
        elif len(targets) == 1:
            (mid,) = targets
        else:
            return (f"several modules have {name!r} ({', '.join(targets)}); say which: "
                    f"{name} ID {targets[next(iter(targets))].usage}".rstrip())
        cmd = targets[mid]
        try:
            values = cmd.convert(args)
        except ValueError as exc:
            ident = " [ID]" if len(targets) > 1 else ""
            return f"usage: {name}{ident} {cmd.usage}".rstrip() + f" ({exc})"
        module = self.system.module(mid)
        return f"{mid}: {reply(module, getattr(module, name)(*values))}"

    def cmd_run(self, args: list[str]) -> str:
        if self.system.stopped:
            return self._stopped_note()
        if self.system.running:
            return "already running"
        self.system.run(block=False)
        return "running (pause with 'p')"

    def _wait_run_end(self) -> list[tuple[str, float]] | None:
        """Wait for the background run to end; the modules in execute() once one has been
        there :data:`STUCK_AFTER` seconds (the run goes on without us waiting)."""
        while not self.system.wait(0.05):
            stuck = self.system.in_execute(STUCK_AFTER)
            if stuck:
                return stuck
        return None

    def cmd_step(self, args: list[str]) -> str:
        if len(args) > 1 or (args and not (args[0].isdigit() and int(args[0]) > 0)):
            return "usage: step [N] (N >= 1 rounds)"
        n = int(args[0]) if args else 1
        if self.system.running:
            return "running; pause first"
        if self.system.stopped:
            return self._stopped_note()
        start = self.system.info.round
        # In the background, so that a module stuck in execute() cannot freeze the shell.
        self.system.run(rounds=n, block=False)
        stuck = self._wait_run_end()
        if stuck is not None:
            return f"stepping; {waiting_text(stuck)}"
        return f"round {self.system.info.round} ({self.system.info.round - start} run)"

    def cmd_pause(self, args: list[str]) -> str:
        if not self.system.running:
            return f"paused at round {self.system.info.round}"
        self.system.pause(timeout=0)
        stuck = self._wait_run_end()
        if stuck is not None:
            return f"pausing; {waiting_text(stuck)}"
        return f"paused at round {self.system.info.round}"

    def cmd_hotswap(self, args: list[str]) -> str:
        if len(args) != 1:
            return "usage: hotswap ID"
        ok = self.system.hotswap(args[0])
        return f"hot swapped {args[0]}" if ok else (
            f"hotswap of {args[0]} failed; old code kept: {self.system.hotswap_error}")

    def cmd_load(self, args: list[str]) -> str:
        if not args:
            return "usage: load SPEC"
        inst = self.system.load_module("".join(args))
        return f"loaded {inst.id}"

    def cmd_unload(self, args: list[str]) -> str:
        if len(args) != 1:
            return "usage: unload ID"
        self.system.unload_module(args[0])
        return f"unloaded {args[0]}"

    def cmd_set(self, args: list[str]) -> str:
        if not args:
            return "usage: set SECTION.OPTION=VALUE"
        changed = self.system.set_option(" ".join(args))
        return f"set for {', '.join(changed)}" if changed else "stored in the config (no module)"

    def cmd_stats(self, args: list[str]) -> str:
        info = self.system.info
        lines = [f"round {info.round}   last round {info.last_round_ms:.3f} ms   "
                 f"fps {info.fps:.1f}",
                 f"{'module':<16}{'pool':<12}{'last ms':>10}{'mean ms':>10}{'rounds':>8}"
                 f"{'noinput':>9}{'fail':>6}{'exc':>5}"]
        for mid, s in info.modules.items():
            if mid not in self.system.modules:
                continue
            mean = s.total_ms / s.rounds if s.rounds else 0.0
            lines.append(f"{mid:<16}{str(s.pool):<12}{s.last_ms:>10.3f}{mean:>10.3f}"
                         f"{s.rounds:>8}{s.noinput:>9}{s.fail:>6}{s.exceptions:>5}")
        lines.append("pools: " + ", ".join(f"{k} {v:.3f} ms" for k, v in info.pools.items()))
        for mid, seconds in self.system.in_execute(STUCK_AFTER):
            lines.append(f"in execute: {mid} for {seconds:.1f} s")
        return "\n".join(lines)

    def cmd_modules(self, args: list[str]) -> str:
        rows = self.system.describe()
        if not rows:
            return "no modules loaded"
        lines = []
        for r in rows:
            conns = ", ".join(f"{k}<-{v}" for k, v in r["inputs"].items()) or "-"
            lines.append(f"{r['id']:<14} {r['library']:<16} pool={r['pool']:<10} "
                         f"inputs: {conns}")
        return "\n".join(lines)

    def cmd_log(self, args: list[str]) -> str:
        if len(args) != 2 or not args[1].lstrip("-").isdigit():
            return "usage: log LOGGER LEVEL (LEVEL 0 error, 1 warning, 2 info, 3 debug, 4+ user)"
        set_level(args[0], int(args[1]))
        return f"logger {args[0]} at level {args[1]}"

    def cmd_gui(self, args: list[str]) -> str:
        from ..web.gui import gui_line, start_gui_for_shell

        return gui_line(start_gui_for_shell(self))

    def cmd_quit(self, args: list[str]) -> str:
        system = self.system
        if system.running and self.quit_pending:  # quit again: give up on the stuck module
            stuck = system.in_execute()
            system.quit(abandon=True)
            self.done = True
            names = ", ".join(f"module {mid}" for mid, _ in stuck)
            return f"abandoned {names or 'the run'} in execute(); bye"
        if system.running:
            system.pause(timeout=0)
            stuck = self._wait_run_end()
            if stuck is not None:
                self.quit_pending = True
                threading.Thread(target=self._finish_quit, name="bvs-shell-quit",
                                 daemon=True).start()
                return f"{waiting_text(stuck)}; quit again to abandon it"
        self.done = True
        return "bye"

    def _finish_quit(self) -> None:
        """A pending quit completes once the stuck module returns and the run pauses."""
        self.system.wait()
        if not self.done:
            self.done = True
            if self.wake is not None:
                self.wake()
