"""Reading and writing frames in a thread of their own, off the round's critical path.

- :class:`Prefetcher` wraps a source (``open`` / ``read`` / ``close``): a thread reads
  frame sets ahead into a bounded queue, so decoding overlaps the rest of the round.
  For files it blocks when the queue is full (nothing is lost); for a live camera
  (``drop_oldest=True``) it keeps grabbing at the device's rate and drops the oldest
  queued frame set when the rounds are slower, counting every drop in ``dropped``.
- :class:`WriteBehind` wraps a sink (``open`` / ``write`` / ``close``): frames go through
  a bounded queue to a writer thread, in order; ``write`` blocks when the queue is full.
- :class:`SideBySide` wraps a source whose every frame holds left and right views side
  by side (one UVC stereo camera): each frame becomes two nodes.

All three are deterministic: frames come out in the order they went in, and an
exception in the thread is raised again, unchanged, by the next call of the caller
(``read``, ``write`` or ``close``), never swallowed.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from typing import Any

import numpy as np

from ..errors import BVSError
from .sources import FrameSet

__all__ = ["Prefetcher", "SideBySide", "WriteBehind", "split_side_by_side"]

_log = logging.getLogger("bvs.capture")
_END = object()  # end-of-data marker in the queue


class _Failure:
    """An exception raised in the thread, queued in order behind the frames before it."""

    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


class Prefetcher:
    """Read a source ahead in a thread, through a queue of at most ``depth`` frame sets.

    Parameters
    ----------
    source
        Any frame source (``open()``, ``read() -> FrameSet | None``, ``close()``).
    depth : int
        Frame sets kept ready (>= 1).
    drop_oldest : bool
        False (files): the thread waits while the queue is full. True (a live camera):
        it keeps reading and drops the oldest queued frame set, counted in
        :attr:`dropped`, so the device's buffer never fills and drops silently.
    name : str
        Thread name.

    Examples
    --------
    >>> class Count:
    ...     def __init__(self): self.i = 0
    ...     def open(self): pass
    ...     def close(self): pass
    ...     def read(self):
    ...         self.i += 1
    ...         return FrameSet(self.i, []) if self.i <= 3 else None
    >>> p = Prefetcher(Count(), depth=2)
    >>> p.open()
    >>> [p.read().counter for _ in range(3)], p.read(), p.dropped
    ([1, 2, 3], None, 0)
    >>> p.close()
    """

    def __init__(self, source: Any, depth: int = 2, drop_oldest: bool = False,
                 name: str = "bvs-prefetch") -> None:
        if depth < 1:
            raise BVSError(f"prefetch depth must be >= 1, not {depth}")
        self.source = source
        self.depth = int(depth)
        self.drop_oldest = bool(drop_oldest)
        self.name = name
        self.dropped = 0
        """Frame sets dropped because the queue was full (``drop_oldest`` only)."""
        self.grabbed = 0
        """Frame sets the thread read from the source."""
        self.finished = threading.Event()
        """Set when the thread has ended (end of data, an error or :meth:`close`)."""
        self._queue: deque = deque()
        self._cond = threading.Condition()
        self._stop = False
        self._ended = False
        self._thread: threading.Thread | None = None

    def __getattr__(self, name: str) -> Any:  # frame_count, names, ... of the source
        if name == "source":
            raise AttributeError(name)
        return getattr(self.source, name)

    def open(self) -> None:
        """Open the source (errors raised here, in the caller's thread) and start reading."""
        self.source.open()
        self._stop = self._ended = False
        self.finished.clear()
        self._thread = threading.Thread(target=self._loop, name=self.name, daemon=True)
        self._thread.start()

    def _put(self, item: Any, marker: bool = False) -> bool:
        with self._cond:
            if not marker:
                if self.drop_oldest:
                    while len(self._queue) >= self.depth:
                        self._queue.popleft()
                        self.dropped += 1
                else:
                    while len(self._queue) >= self.depth and not self._stop:
                        self._cond.wait()
            if self._stop:
                return False
            self._queue.append(item)
            self._cond.notify_all()
            return True

    def _loop(self) -> None:
        try:
            while not self._stop:
                try:
                    fs = self.source.read()
                except BaseException as exc:  # noqa: BLE001 - handed to the reader
                    self._put(_Failure(exc), marker=True)
                    return
                if fs is None:
                    self._put(_END, marker=True)
                    return
                self.grabbed += 1
                if not self._put(fs):
                    return
        finally:
            self.finished.set()
            with self._cond:
                self._cond.notify_all()

    def read(self) -> FrameSet | None:
        """The next frame set in order; ``None`` at the end of data. Blocks until the
        thread has one. An exception the source raised in the thread is raised here."""
        if self._ended:
            return None
        with self._cond:
            while not self._queue:
                if self.finished.is_set() or self._thread is None:
                    self._ended = True
                    return None
                self._cond.wait()
            item = self._queue.popleft()
            self._cond.notify_all()
        if item is _END:
            self._ended = True
            return None
        if isinstance(item, _Failure):
            self._ended = True
            raise item.exc
        return item

    def close(self, timeout: float = 5.0) -> None:
        """Stop the thread, wait for it (at most ``timeout`` s), close the source."""
        with self._cond:
            self._stop = True
            self._queue.clear()
            self._cond.notify_all()
        t, self._thread = self._thread, None
        if t is not None:
            t.join(timeout)
            if t.is_alive():
                _log.warning("%s: reader thread still in read() after %.0f s; closing the "
                             "source anyway", self.name, timeout)
        self.source.close()


class WriteBehind:
    """Write to a sink in a thread, through a queue of at most ``depth`` calls, in order.

    ``write(*args)`` and ``advance()`` are queued and run by the thread in the order of
    the calls; ``write`` blocks while the queue is full, so no frame is dropped to keep
    up. When the sink raises, the thread stops writing: the exception is raised again
    by the next ``write`` or by ``close``, and the frames queued behind it are not
    written, counted in :attr:`lost`.

    Examples
    --------
    >>> class Collect:
    ...     def __init__(self): self.got = []
    ...     def open(self): pass
    ...     def close(self): pass
    ...     def write(self, node, img): self.got.append((node, img))
    >>> sink = Collect()
    >>> w = WriteBehind(sink, depth=2)
    >>> w.open()
    >>> for k in range(5):
    ...     w.write(0, k)
    >>> w.close()
    >>> [img for _, img in sink.got], w.lost
    ([0, 1, 2, 3, 4], 0)
    """

    def __init__(self, sink: Any, depth: int = 2, name: str = "bvs-writer") -> None:
        if depth < 1:
            raise BVSError(f"write queue depth must be >= 1, not {depth}")
        self.sink = sink
        self.depth = int(depth)
        self.name = name
        self.lost = 0
        """Queued calls not run because the sink had raised before them."""
        self._queue: deque = deque()
        self._cond = threading.Condition()
        self._error: BaseException | None = None
        self._reported = False
        self._thread: threading.Thread | None = None

    def __getattr__(self, name: str) -> Any:  # codec_problem, files, frames, ... of the sink
        if name == "sink":
            raise AttributeError(name)
        return getattr(self.sink, name)

    def open(self) -> None:
        self.sink.open()
        self._thread = threading.Thread(target=self._loop, name=self.name, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._queue:
                    self._cond.wait()
                item = self._queue[0]
            if item is _END:
                return
            name, args = item
            try:
                getattr(self.sink, name)(*args)
            except BaseException as exc:  # noqa: BLE001 - raised again in the caller
                with self._cond:
                    self._error = exc
                    self._queue.popleft()
                    self.lost += sum(1 for it in self._queue if it is not _END)
                    self._queue.clear()
                    self._cond.notify_all()
                return
            with self._cond:
                self._queue.popleft()
                self._cond.notify_all()

    def _raise_error(self) -> None:
        if self._error is not None and not self._reported:
            self._reported = True
            raise self._error

    def _submit(self, name: str, args: tuple) -> None:
        if self._thread is None:
            raise BVSError(f"{self.name}: {name}() before open() or after close()")
        with self._cond:
            while len(self._queue) >= self.depth and self._error is None:
                self._cond.wait()
            if self._error is None:
                self._queue.append((name, args))
                self._cond.notify_all()
                return
            if self._reported:  # already raised once: count what keeps coming
                self.lost += 1
                return
        self._raise_error()

    def write(self, *args: Any) -> None:
        """Queue ``sink.write(*args)``; raises the sink's exception of an earlier write."""
        self._submit("write", args)

    def advance(self) -> None:
        """Queue ``sink.advance()`` (the image sink's frame counter)."""
        self._submit("advance", ())

    def flush(self) -> None:
        """Wait until every queued call has run; raise the sink's exception if one failed."""
        with self._cond:
            while self._queue and self._error is None:
                self._cond.wait()
        self._raise_error()

    def close(self) -> None:
        """Write what is queued, stop the thread, close the sink; then raise the sink's
        exception if a queued write failed and it was not raised yet."""
        t, self._thread = self._thread, None
        if t is not None:
            with self._cond:
                self._queue.append(_END)
                self._cond.notify_all()
            t.join()
        self.sink.close()
        self._raise_error()


def split_side_by_side(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left and right halves of a side-by-side stereo frame (views, no copy).

    Raises
    ------
    BVSError
        When the width is odd, so the halves are not the same size.

    Examples
    --------
    >>> f = np.arange(8).reshape(2, 4)
    >>> [h.tolist() for h in split_side_by_side(f)]
    [[[0, 1], [4, 5]], [[2, 3], [6, 7]]]
    """
    w = image.shape[1]
    if w % 2:
        raise BVSError(f"sideBySide: frame width {w} is odd, so it does not split into two "
                       "equal views")
    half = w // 2
    return image[:, :half], image[:, half:]


class SideBySide:
    """A source of one node whose frames hold left|right views, as a source of two nodes.

    A frame set ``[frame]`` becomes ``[left, right]``; an unreadable frame (``None``)
    becomes ``[None, None]``. Every other attribute is the wrapped source's.
    """

    def __init__(self, source: Any) -> None:
        self.source = source

    def __getattr__(self, name: str) -> Any:
        if name == "source":
            raise AttributeError(name)
        return getattr(self.source, name)

    def open(self) -> None:
        self.source.open()

    def read(self) -> FrameSet | None:
        fs = self.source.read()
        if fs is None:
            return None
        if len(fs.images) != 1:
            raise BVSError(f"sideBySide: expected one frame per grab, got {len(fs.images)}")
        img = fs.images[0]
        fs.images = [None, None] if img is None else list(split_side_by_side(img))
        return fs

    def close(self) -> None:
        self.source.close()
