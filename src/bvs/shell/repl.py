"""The line editor around :class:`~.commands.Shell`: prompt_toolkit on a terminal
(history, tab completion of commands and module ids), plain lines from a pipe."""

from __future__ import annotations

import os
import sys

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
            elif cmd == "set":
                for h in shell.system.modules.values():
                    for opt in h.instance.declared_options():
                        cand = f"{h.instance.section}.{opt.name}="
                        if cand.lower().startswith(prefix.lower()):
                            yield Completion(cand, -len(prefix))

    return ShellCompleter()


def run_shell(system: BVS, stdin=None, stdout=None) -> None:
    """Read commands until ``quit`` or EOF."""
    stdin = stdin or sys.stdin
    stdout = stdout or sys.stdout
    shell = Shell(system)
    if stdin.isatty() and stdout.isatty():
        _run_prompt_toolkit(shell)
    else:
        for line in stdin:
            out = shell.execute(line.strip())
            if out:
                print(out, file=stdout, flush=True)
            if shell.done:
                break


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
    print("BVS shell: 'help' lists the commands; an empty line steps one round.")
    with patch_stdout(raw=True):
        while not shell.done:
            try:
                line = session.prompt("bvs> ")
            except EOFError:
                break
            except KeyboardInterrupt:
                if shell.system.running:
                    print(shell.execute("pause"))
                continue
            out = shell.execute(line.strip())
            if out:
                print(out)
