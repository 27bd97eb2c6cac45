"""The line editor around :class:`~.commands.Shell`: prompt_toolkit on a terminal
(history, tab completion of commands, module ids and modules' commands), plain lines from a pipe."""

from __future__ import annotations

import os
import sys
import threading
import time

from ..framework import BVS
from .commands import Shell


def _completer(shell: Shell):
    from prompt_toolkit.completion import Completer, Completion

    takes_id = {"hotswap", "hs", "unload"}

    class ShellCompleter(Completer):
        def get_completions(self, document, complete_event):
            text = document.text_before_cursor
            words = text.split()
            if len(words) <= 1 and not text.endswith(" "):
                prefix = words[0] if words else ""
                for name in shell.command_names:
                    if name.startswith(prefix):
                        yield Completion(name, -len(prefix))
                return
            cmd = words[0]
            prefix = "" if text.endswith(" ") else words[-1]
            if cmd in takes_id:
                for mid in shell.system.modules:
                    if mid.startswith(prefix):
                        yield Completion(mid, -len(prefix))
            elif len(words) - (not text.endswith(" ")) == 1 and cmd in shell.module_commands():
                # a module's command: the ids of the modules that have it (seek player2 3.5)
                for mid, _ in shell.module_commands()[cmd]:
                    if mid.startswith(prefix):
                        yield Completion(mid, -len(prefix))
            elif cmd == "set":
                for h in shell.system.modules.values():
                    for opt in h.instance.declared_options():
                        cand = f"{h.instance.section}.{opt.name}="
                        if cand.lower().startswith(prefix.lower()):
                            yield Completion(cand, -len(prefix))

    return ShellCompleter()


def run_shell(system: BVS, stdin=None, stdout=None, shell: Shell | None = None) -> None:
    """Read commands until ``quit`` or EOF."""
    stdin = stdin or sys.stdin
    stdout = stdout or sys.stdout
    shell = shell or Shell(system)
    if stdin.isatty() and stdout.isatty():
        _run_prompt_toolkit(shell)
    else:
        for line in stdin:
            if shell.done:  # a pending quit completed while we waited for this line
                break
            out = shell.execute(line.strip())
            if out:
                print(out, file=stdout, flush=True)
            if shell.done:
                break


# The interactive session, so that a signal handler can end its prompt.
_session = None
_exit_requested = threading.Event()


def request_exit() -> bool:
    """End the interactive shell as EOF would (safe from a signal handler).

    Returns False when no interactive prompt is in use (piped commands). The
    prompt may be between two reads when the signal lands, so a helper thread
    waits for it to be running before asking it to exit.
    """
    session = _session
    if session is None:
        return False
    _exit_requested.set()

    def close_prompt() -> None:
        app = session.app
        for _ in range(500):  # up to 5 s
            if app.is_running and app.loop is not None:
                app.loop.call_soon_threadsafe(lambda: app.exit(exception=EOFError()))
                return
            time.sleep(0.01)

    threading.Thread(target=close_prompt, name="bvs-shell-exit", daemon=True).start()
    return True


def _run_prompt_toolkit(shell: Shell) -> None:
    from prompt_toolkit import PromptSession
    from prompt_toolkit.history import FileHistory, InMemoryHistory
    from prompt_toolkit.patch_stdout import patch_stdout

    hist_path = os.path.join(os.path.expanduser("~"), ".bvs_history")
    try:
        history = FileHistory(hist_path)
    except OSError:
        history = InMemoryHistory()
    session = PromptSession(history=history, completer=_completer(shell))
    global _session
    _session = session
    shell.wake = request_exit  # a pending quit that completes ends the prompt
    print("BVS shell: 'help' lists the commands; an empty line steps one round.")
    with patch_stdout(raw=True):
        while not shell.done and not _exit_requested.is_set():
            try:
                line = session.prompt("bvs> ")
            except EOFError:
                break
            except KeyboardInterrupt:
                if shell.quit_pending:  # Ctrl-C after a waiting quit abandons, like quit again
                    print(shell.execute("quit"))
                elif shell.system.running:
                    print(shell.execute("pause"))
                continue
            try:
                out = shell.execute(line.strip())
            except KeyboardInterrupt:
                out = "interrupted"
            if out:
                print(out)
