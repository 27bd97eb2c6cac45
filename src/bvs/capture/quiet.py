"""Catch what OpenCV prints while opening a device or file, so that an error is one line.

OpenCV's video I/O reports why a writer or capture did not open on the process' stderr
(``OpenCV: FFMPEG: tag 0x58585858/'XXXX' is not found ...``, ``[ WARN:0] ... can't open
camera by index``), beside our own error message. :func:`opencv_messages` silences
OpenCV's logger and collects the FFmpeg lines, so the caller can fold the reason into
its one-line error (or log it).
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading
from collections.abc import Iterator

import cv2

__all__ = ["opencv_messages"]

_LOCK = threading.Lock()
_OURS = ("OpenCV", "[ WARN", "[ERROR", "[ INFO")
_FFMPEG_LOG = re.compile(r"^\[[\w:.\- ]+ @ 0x[0-9a-fA-F]+\] ")   # av_log: "[h264 @ 0x5f] ..."


@contextlib.contextmanager
def opencv_messages() -> Iterator[list[str]]:
    """Run the block with OpenCV's messages caught; yields the list they are put in.

    The list is filled when the block ends: OpenCV's non-empty lines, with the
    ``OpenCV: FFMPEG:`` prefix removed. Other text written to the stderr file
    descriptor meanwhile (another thread's log line) is passed on to stderr.

    Examples
    --------
    >>> with opencv_messages() as msgs:
    ...     ok = cv2.VideoWriter("/nonexistent/x.avi", cv2.VideoWriter_fourcc(*"XXXX"), 25,
    ...                          (16, 16)).isOpened()
    >>> ok, any("XXXX" in m for m in msgs)
    (False, True)
    """
    msgs: list[str] = []
    logging_api = getattr(getattr(cv2, "utils", None), "logging", None)
    with _LOCK, tempfile.TemporaryFile(mode="w+b") as buf:
        try:
            sys.stderr.flush()
        except (AttributeError, ValueError, OSError):
            pass
        try:
            saved = os.dup(2)
        except OSError:  # no stderr descriptor (embedded interpreter): nothing to catch
            yield msgs
            return
        level = logging_api.getLogLevel() if logging_api is not None else None
        try:
            if logging_api is not None:
                logging_api.setLogLevel(logging_api.LOG_LEVEL_SILENT)
            os.dup2(buf.fileno(), 2)
            yield msgs
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if level is not None:
                logging_api.setLogLevel(level)
            buf.seek(0)
            other = []
            for line in buf.read().decode("utf-8", "replace").splitlines():
                text = line.strip()
                if not text:
                    continue
                if text.startswith(_OURS):
                    msgs.append(text.removeprefix("OpenCV: FFMPEG:").strip())
                elif _FFMPEG_LOG.match(text):
                    msgs.append(_FFMPEG_LOG.sub("", text))
                else:
                    other.append(line)
            if other:
                print("\n".join(other), file=sys.stderr)
