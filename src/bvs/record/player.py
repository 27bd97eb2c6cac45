"""Replay logic: a recording as a sequence of frames, with a position to move.

A *frame* is one message set: a run of consecutive messages (in write order) on
the selected topics in which no topic repeats. A Recorder writes one round's
values together, so its frames are its rounds; a stereo camera's left/right
messages pair up the same way. :class:`Timeline` holds the frames and the
position of the next frame to emit; :meth:`Timeline.back` and :meth:`seek`
move it, and the frames are re-read from the file, so an earlier frame comes
back exactly as the first time.
"""

from __future__ import annotations

import bisect
import threading
import time
from collections.abc import Sequence

from .reader import Bag, BagError, Record


class Timeline:
    """The frames of ``bag`` on ``topics``, between ``start`` and ``end`` seconds.

    Parameters
    ----------
    bag : Bag
        The recording.
    topics : sequence of str, optional
        Topics to replay, in output order; all topics in file order when empty.
    start, end : float
        Offsets in seconds from the recording's first message; frames before
        ``start`` or at/after ``end`` are left out (``end`` 0: to the end).
    """

    def __init__(self, bag: Bag, topics: Sequence[str] = (), start: float = 0.0,
                 end: float = 0.0) -> None:
        self.bag = bag
        known = bag.topics()
        self.topics = list(topics) or known
        missing = [t for t in self.topics if t not in known]
        if missing:
            raise BagError(f"{bag.path}: no channel {', '.join(map(repr, missing))}; "
                           f"channels: {', '.join(known) or 'none'}")
        want = set(self.topics)
        t0 = bag.start_time or 0
        lo = t0 + int(start * 1e9)
        hi = t0 + int(end * 1e9) if end > 0 else None
        self.frames: list[list[int]] = []
        frame: list[int] = []
        in_frame: set[str] = set()
        for i, e in enumerate(bag.entries):
            topic = bag.channels[e.channel].topic
            if topic not in want:
                continue
            if topic in in_frame:
                self._close(frame, lo, hi)
                frame, in_frame = [], set()
            frame.append(i)
            in_frame.add(topic)
        self._close(frame, lo, hi)
        self.times = [min(bag.entries[i].log_time for i in f) for f in self.frames]
        self.pos = 0
        self.lock = threading.RLock()

    def _close(self, frame: list[int], lo: int, hi: int | None) -> None:
        if frame:
            t = min(self.bag.entries[i].log_time for i in frame)
            if t >= lo and (hi is None or t < hi):
                self.frames.append(frame)

    def __len__(self) -> int:
        return len(self.frames)

    def read(self, index: int) -> list[Record]:
        """The messages of frame ``index``, decoded."""
        return [self.bag.read(i) for i in self.frames[index]]

    def next(self) -> list[Record] | None:
        """The frame at the position (then one further), None at the end."""
        with self.lock:
            if self.pos >= len(self.frames):
                return None
            self.pos += 1
            return self.read(self.pos - 1)

    def seek(self, seconds: float) -> int:
        """Position at the first frame at or after ``seconds`` from the recording's start."""
        with self.lock:
            t = (self.bag.start_time or 0) + int(seconds * 1e9)
            self.pos = bisect.bisect_left(self.times, t)
            return self.pos

    def skip(self, n: int = 1) -> int:
        """Leave out the next ``n`` frames."""
        with self.lock:
            self.pos = min(len(self.frames), self.pos + max(0, n))
            return self.pos

    def back(self, n: int = 1) -> int:
        """Step back: the next frame is the one ``n`` before the last one emitted."""
        with self.lock:
            self.pos = max(0, self.pos - 1 - max(0, n))
            return self.pos

    def rewind(self) -> int:
        """Back to the first frame."""
        with self.lock:
            self.pos = 0
            return 0


class Pacer:
    """Sleep so that frames come out at their recorded pace times ``rate``."""

    def __init__(self, rate: float = 1.0, clock=time.monotonic, sleep=time.sleep) -> None:
        self.rate = rate
        self._clock, self._sleep = clock, sleep
        self._anchor: tuple[float, int] | None = None

    def reset(self) -> None:
        """Take the next frame as the new reference (after a seek or a rate change)."""
        self._anchor = None

    def wait(self, log_time: int) -> float:
        """Sleep until ``log_time`` is due; returns the seconds slept."""
        now = self._clock()
        if self._anchor is None:
            self._anchor = (now, log_time)
            return 0.0
        wall0, log0 = self._anchor
        due = wall0 + (log_time - log0) / 1e9 / self.rate
        if log_time < log0:           # time went backwards (looped or stepped): re-anchor
            self._anchor = (now, log_time)
            return 0.0
        rest = due - now
        if rest > 0:
            self._sleep(rest)
            return rest
        return 0.0
