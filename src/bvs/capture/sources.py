"""Frame sources: image sequences, video files and cameras (thesis 3.4.1).

Every source has ``open()`` (raises :class:`~bvs.errors.BVSError` naming the missing
file or device), ``read() -> FrameSet | None`` (``None`` = end of data) and ``close()``.
A :class:`FrameSet` holds one image per node; an entry is ``None`` when that frame was
unreadable (the caller warns and skips it). When some nodes run out of data before the
others, all stop together with a warning.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import BVSError
from .pattern import expand_pattern
from .quiet import opencv_messages

__all__ = ["CameraSource", "FrameSet", "ImageSequenceSource", "VideoSource", "read_all"]

_log = logging.getLogger("bvs.capture")


@dataclass
class FrameSet:
    """One frame of every node: ``images[i]`` is node ``i + 1`` (None = unreadable)."""

    counter: int
    images: list[np.ndarray | None] = field(default_factory=list)
    stamp: int | None = None
    """Grab time in ns since the Unix epoch (video and camera sources), else None."""

    @property
    def complete(self) -> bool:
        return all(im is not None for im in self.images)


class ImageSequenceSource:
    """Numbered image files, one pattern per node.

    Parameters
    ----------
    patterns : list of str
        One pattern per node with ``{FRAME}``, ``{NODE}``, ``{FOLDER}`` placeholders
        (see :func:`~bvs.capture.expand_pattern`). A pattern without ``{FRAME}`` is a
        single still image.
    start, end, step : int
        Frame counters ``start, start + step, ...`` up to ``end`` inclusive; ``end < 0``
        reads until the first missing file.
    loop : bool
        Start again at ``start`` after the last frame.
    padding : int
        Digits of ``{FRAME}``.
    folder : str
        Replacement of ``{FOLDER}``.
    flags : int
        ``cv2.imread`` flags (default colour BGR; ``cv2.IMREAD_UNCHANGED`` keeps 16-bit).

    Notes
    -----
    A file that exists but cannot be decoded gives ``None`` for that node (skipped).
    With ``end >= 0`` a frame missing for all nodes inside the range is skipped with a
    warning; with ``end < 0`` it ends the sequence. A frame missing for only some nodes
    ends the sequence for all, with a warning.
    """

    def __init__(self, patterns: list[str], start: int = 0, end: int = -1, step: int = 1,
                 loop: bool = False, padding: int = 5, folder: str = "",
                 flags: int = cv2.IMREAD_COLOR, log: logging.Logger | None = None) -> None:
        if step <= 0:
            raise BVSError(f"stepSize must be positive, not {step}")
        self.patterns = list(patterns)
        self.start, self.end, self.step = int(start), int(end), int(step)
        self.loop, self.padding, self.folder, self.flags = loop, padding, folder, flags
        self.log = log or _log
        self.counter = self.start
        self.still = not any("{FRAME}" in p for p in self.patterns)
        self._done = False

    def path(self, node: int, counter: int) -> str:
        """File of 0-based ``node`` at frame ``counter``."""
        return expand_pattern(self.patterns[node], counter, node + 1, self.padding, self.folder)

    def open(self) -> None:
        for i in range(len(self.patterns)):
            p = self.path(i, self.start)
            if not os.path.isfile(p):
                raise BVSError(f"image file not found: {p} (node {i + 1}, frame {self.start}, "
                               f"pattern {self.patterns[i]!r})")
        self.counter = self.start
        self._done = False

    def _past_end(self, c: int) -> bool:
        return self.end >= 0 and c > self.end

    def read(self) -> FrameSet | None:
        while not self._done:
            c = self.counter
            if self._past_end(c) or (self.still and c != self.start):
                if not self.loop:
                    self._done = True
                    return None
                self.counter = c = self.start
            paths = [self.path(i, c) for i in range(len(self.patterns))]
            exists = [os.path.isfile(p) for p in paths]
            self.counter = c + self.step
            if not all(exists):
                missing = [p for p, e in zip(paths, exists) if not e]
                if any(exists):
                    self.log.warning("nodes out of sync at frame %d: %s missing while other "
                                     "nodes have the frame; stopping all nodes", c,
                                     ", ".join(missing))
                    self._done = True
                    return None
                if self.end >= 0:
                    self.log.warning("frame %d missing (%s); skipped", c, missing[0])
                    continue
                if self.loop and c != self.start:
                    self.counter = self.start
                    continue
                self._done = True
                return None
            images = []
            for p in paths:
                img = cv2.imread(p, self.flags)
                if img is None:
                    self.log.warning("cannot decode image %s (frame %d); skipped", p, c)
                images.append(img)
            return FrameSet(c, images)
        return None

    def close(self) -> None:
        self._done = True


class _CaptureSource:
    """Shared part of video and camera sources: grab all nodes, then retrieve all."""

    def __init__(self, log: logging.Logger | None = None) -> None:
        self.log = log or _log
        self.caps: list[cv2.VideoCapture] = []
        self.counter = 0
        self._done = False
        self.names: list[str] = []

    def _rewind(self) -> bool:
        return False

    def read(self) -> FrameSet | None:
        if self._done:
            return None
        stamp = time.time_ns()  # grab time of every node's frame (grabbed together)
        grabbed = [cap.grab() for cap in self.caps]
        if not all(grabbed):
            if any(grabbed):
                ended = [n for n, g in zip(self.names, grabbed) if not g]
                self.log.warning("nodes out of sync: %s ended at frame %d while the others "
                                 "go on; stopping all nodes", ", ".join(ended), self.counter)
            elif self._rewind():
                grabbed = [cap.grab() for cap in self.caps]
            if not all(grabbed):
                self._done = True
                return None
        images = []
        for name, cap in zip(self.names, self.caps):
            ok, img = cap.retrieve()
            if not ok or img is None:
                self.log.warning("cannot decode frame %d of %s; skipped", self.counter, name)
                img = None
            images.append(img)
        fs = FrameSet(self.counter, images, stamp)
        self.counter += 1
        return fs

    def close(self) -> None:
        for cap in self.caps:
            cap.release()
        self.caps = []
        self._done = True


class VideoSource(_CaptureSource):
    """Video files, one per node, read with ``cv2.VideoCapture`` (FFmpeg backend).

    The frame counter starts at 0. ``loop`` rewinds all files at the end.
    """

    def __init__(self, files: list[str], loop: bool = False, folder: str = "",
                 log: logging.Logger | None = None) -> None:
        super().__init__(log)
        self.files = [expand_pattern(f, None, i + 1, folder=folder) for i, f in enumerate(files)]
        self.names = self.files
        self.loop = loop

    def open(self) -> None:
        for f in self.files:
            problem = ""
            if "://" not in f and not os.path.isfile(f):
                problem = f"video file not found: {f}"
            else:
                with opencv_messages() as msgs:
                    cap = cv2.VideoCapture(f)
                if cap.isOpened():
                    self.caps.append(cap)
                    continue
                problem = f"cannot open video file: {f}" + _reason(msgs)
            self.close()  # release the files already opened
            raise BVSError(problem)
        self.counter = 0

    @property
    def frame_count(self) -> int:
        """Smallest frame count of the files as the container reports it (may be 0)."""
        return min(int(c.get(cv2.CAP_PROP_FRAME_COUNT)) for c in self.caps) if self.caps else 0

    def _rewind(self) -> bool:
        if not self.loop or self.counter == 0:
            return False
        for c in self.caps:
            c.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self.counter = 0
        return True


class CameraSource(_CaptureSource):
    """Live cameras: a device index (``"0"``) or a stream URL per node.

    ``width``, ``height``, ``fps`` <= 0 keep the driver's defaults. Each round grabs
    all cameras first and then decodes them, so the frames are as simultaneous as
    the driver allows.
    """

    def __init__(self, devices: list[str | int], width: int = 0, height: int = 0,
                 fps: float = 0, log: logging.Logger | None = None) -> None:
        super().__init__(log)
        self.devices = [str(d) for d in devices]
        self.names = [f"camera {d}" for d in self.devices]
        self.width, self.height, self.fps = width, height, fps

    def open(self) -> None:
        for d in self.devices:
            with opencv_messages() as msgs:
                cap = cv2.VideoCapture(int(d)) if d.lstrip("-").isdigit() else \
                    cv2.VideoCapture(d)
            if not cap.isOpened():
                self.close()
                raise BVSError(f"cannot open camera {d!r} (device index or URL)" + _reason(msgs))
            if self.width > 0:
                cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
            if self.height > 0:
                cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
            if self.fps > 0:
                cap.set(cv2.CAP_PROP_FPS, self.fps)
            self.caps.append(cap)
        self.counter = 0


def _reason(msgs: list[str]) -> str:
    """OpenCV's explanation, as a suffix of a one-line error (empty when it gave none)."""
    return f": {'; '.join(msgs)}" if msgs else ""


def read_all(source) -> list[FrameSet]:
    """Open ``source``, read every frame set to the end, close it.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> for k in range(3):
    ...     _ = cv2.imwrite(os.path.join(d, f"f{k:02d}.png"), np.full((4, 4), k, np.uint8))
    >>> src = ImageSequenceSource([os.path.join(d, "f{FRAME}.png")], padding=2,
    ...                           flags=cv2.IMREAD_GRAYSCALE)
    >>> [(fs.counter, int(fs.images[0][0, 0])) for fs in read_all(src)]
    [(0, 0), (1, 1), (2, 2)]
    """
    source.open()
    try:
        out = []
        while (fs := source.read()) is not None:
            out.append(fs)
        return out
    finally:
        source.close()
