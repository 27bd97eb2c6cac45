"""Running the ``bvs`` command in a fresh process, as a user or a script would."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def bvs_command() -> list[str]:
    """The argv that starts ``bvs``: the script installed beside this Python, else
    ``python -m bvs.cli.main``."""
    script = Path(sys.executable).parent / "bvs"
    return [str(script)] if script.exists() else [sys.executable, "-m", "bvs.cli.main"]


def run_bvs(*args, input=None, timeout=60, cwd=None) -> subprocess.CompletedProcess:
    """Run ``bvs ARGS...`` to its end; text stdout and stderr are captured."""
    return subprocess.run([*bvs_command(), *map(str, args)], input=input, capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


def popen_bvs(*args, **kwargs) -> subprocess.Popen:
    """Start ``bvs ARGS...``; ``kwargs`` go to :class:`subprocess.Popen`."""
    return subprocess.Popen([*bvs_command(), *map(str, args)], **kwargs)


@contextmanager
def bvs_process(*args, **kwargs) -> Iterator[subprocess.Popen]:
    """``bvs ARGS...`` running for the block (text stdout and stderr piped unless ``kwargs``
    say otherwise); killed when the block leaves it running (a failed assert, a timeout)."""
    kwargs = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True, **kwargs}
    proc = popen_bvs(*args, **kwargs)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
