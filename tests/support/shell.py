"""The real interactive ``bvs`` shell in a pseudo-terminal (pexpect), as a user starts it."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from tests.support.cli import bvs_command


def spawn_shell(pexpect, conf, home, cwd="home", dimensions=(50, 200)):
    """``bvs run CONF`` in a pseudo-terminal (HOME and, by default, the working directory
    ``home``), as a user would start it."""
    cmd, *args = bvs_command()
    env = dict(os.environ, PROMPT_TOOLKIT_NO_CPR="1", TERM="xterm", HOME=str(home))
    kw = {"dimensions": dimensions} if dimensions else {}
    return pexpect.spawn(cmd, [*args, "run", str(conf)], env=env, encoding="utf-8", timeout=20,
                         cwd=str(home) if cwd == "home" else cwd, **kw)


@contextmanager
def shell_dialogue(pexpect, conf, home) -> Iterator:
    """A shell of :func:`spawn_shell` for the block to talk to. When the block ends, types
    ``quit`` and expects ``bye`` and the end; the shell is closed in any case; then checks
    that it exited 0 without a traceback."""
    p = spawn_shell(pexpect, conf, home)
    try:
        yield p
        p.sendline("quit")
        p.expect_exact("bye")
        p.expect(pexpect.EOF)
    finally:
        p.close(force=True)
    assert p.exitstatus == 0, p.before
    assert "Traceback" not in (p.before or "")
