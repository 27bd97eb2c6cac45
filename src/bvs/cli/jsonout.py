"""``--json`` output of the subcommands: one JSON document on stdout, nothing else.

While the work runs, whatever would go to stdout (a library's print, a child process,
a C library writing to file descriptor 1) goes to stderr instead, next to the progress
bars and logs; the JSON document is then the only thing written to stdout.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
from collections.abc import Iterator
from typing import Any

__all__ = ["emit", "stdout_to_stderr"]


def _fd(stream: Any) -> int | None:
    try:
        return stream.fileno()
    except (AttributeError, OSError, io.UnsupportedOperation, ValueError):
        return None   # not a real file (captured in a test, embedded): Python level only


@contextlib.contextmanager
def stdout_to_stderr(enabled: bool = True) -> Iterator[None]:
    """Send stdout to stderr inside the block (when ``enabled``), at the Python level and,
    where stdout is a real file, at the file-descriptor level (children inherit it)."""
    if not enabled:
        yield
        return
    fd, err = _fd(sys.stdout), _fd(sys.stderr)
    saved = None
    try:
        if fd is not None and err is not None:
            sys.stdout.flush()
            saved = os.dup(fd)
            os.dup2(err, fd)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        if saved is not None:
            sys.stderr.flush()
            os.dup2(saved, fd)
            os.close(saved)


def emit(data: Any) -> None:
    """Print ``data`` as one JSON document (strict: NaN must have become null first)."""
    print(json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False, default=str))
