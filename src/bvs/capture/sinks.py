"""Frame sinks: video files and numbered images (thesis 3.4.1, "store captured data").

A :class:`VideoSink` opens its ``cv2.VideoWriter`` lazily at the first frame, so the
size need not be configured, and must be closed (the CaptureCV module does it in
``teardown``, which the framework also runs on Ctrl-C / SIGTERM) so the container
index is written and the file plays. Whether the codec and container work at all is
known before that: :meth:`VideoSink.check_codec` opens a tiny probe writer in a
temporary folder (:func:`probe_video_writer`). A frame the writer refuses later (disk
full, encoder failure) raises instead of being dropped.

A process killed with SIGKILL never closes its writer: FFmpeg keeps the last 256 KB or
more in its buffer (measured: a flat 640x480 MJPG or FFV1 AVI killed after 3 s is 0
bytes), though an AVI cut off that way still plays up to what reached the disk. With
``segment_duration`` the sink closes its file that many seconds after opening it
(a timer thread does it also while no frame comes) and starts the next one,
``NAME_000.avi``, ``NAME_001.avi``, ...; every closed segment is complete, so a kill
loses at most the segment being written. ``NAME.ffconcat`` lists the segments, so that
``ffplay NAME.ffconcat``, ``ffmpeg -i NAME.ffconcat -c copy NAME.avi`` and
``cv2.VideoCapture("NAME.ffconcat")`` play them as one video (docs/modules.md).
"""

from __future__ import annotations

import logging
import os
import tempfile
import threading
import time

import cv2
import numpy as np

from ..errors import BVSError
from .pattern import expand_pattern
from .quiet import opencv_messages

__all__ = ["ImageSink", "VideoSink", "lossless_fourcc", "probe_video_writer",
           "segment_path", "segment_playlist"]

_log = logging.getLogger("bvs.capture")

#: Codecs this OpenCV/FFmpeg build writes without loss (checked in the tests).
LOSSLESS_FOURCCS = ("FFV1", "HFYU", "png ")


def lossless_fourcc(fourcc: str) -> bool:
    """Whether ``fourcc`` is one of the lossless codecs (FFV1, HuffYUV, PNG)."""
    return fourcc in LOSSLESS_FOURCCS


def probe_video_writer(extension: str, fourcc: str, fps: float = 25.0, color: bool = True,
                       size: tuple[int, int] = (64, 48)) -> str | None:
    """Whether this OpenCV/FFmpeg build writes ``fourcc`` video into ``extension`` files.

    Opens a ``cv2.VideoWriter`` for a ``size`` (w, h) probe file in a temporary folder,
    writes one black frame and removes it. Returns ``None`` when that worked, else the
    reason (FFmpeg's own words when it gave some).

    Examples
    --------
    >>> probe_video_writer(".avi", "FFV1") is None
    True
    >>> "XXXX" in probe_video_writer(".avi", "XXXX")
    True
    """
    if len(fourcc) != 4:
        return f"a FOURCC has four characters, not {fourcc!r}"
    if not extension:
        return "the file name has no extension, so the container is unknown (e.g. .avi)"
    w, h = size
    with tempfile.TemporaryDirectory(prefix="bvs-probe-") as d:
        path = os.path.join(d, "probe" + extension)
        with opencv_messages() as msgs:
            wr = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*fourcc), fps, (w, h), color)
            ok = wr.isOpened()
            if ok:
                frame = np.zeros((h, w, 3) if color else (h, w), np.uint8)
                ok = bool(wr.write(frame) is not False)
            wr.release()
    if ok:
        return None
    why = "; ".join(m for m in msgs if m)
    return (f"this OpenCV/FFmpeg build cannot write codec {fourcc!r} into {extension} files"
            + (f" ({why})" if why else ""))


def segment_path(file: str, index: int) -> str:
    """File of segment ``index`` of the video ``file``: ``walk.avi`` -> ``walk_003.avi``."""
    root, ext = os.path.splitext(file)
    return f"{root}_{index:03d}{ext}"


def segment_playlist(file: str) -> str:
    """The ffconcat playlist of a segmented video ``file``: ``walk.avi`` -> ``walk.ffconcat``."""
    return os.path.splitext(file)[0] + ".ffconcat"


def _write_playlist(file: str, segments: int) -> None:
    """(Re)write ``file``'s playlist listing its first ``segments`` segments, atomically."""
    names = [os.path.basename(segment_path(file, i)) for i in range(segments)]
    text = "ffconcat version 1.0\n" + "".join(
        "file '" + n.replace("'", "'\\''") + "'\n" for n in names)
    path = segment_playlist(file)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _to_bgr8(img: np.ndarray, color: bool) -> np.ndarray:
    img = np.asarray(img)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    if color and img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif color and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    elif not color and img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    return np.ascontiguousarray(img)


class VideoSink:
    """Write one video file per node.

    Parameters
    ----------
    files : list of str
        Output file per node (``{NODE}``/``{FOLDER}`` are expanded).
    fourcc : str
        Four-character codec code; ``"FFV1"`` (lossless, the default of CaptureCV),
        ``"MJPG"``, ``"mp4v"``, ...
    fps : float
        Frame rate stored in the file.
    color : bool
        Write BGR (True) or grey (False) frames; inputs are converted as needed.
    segment_duration : float
        Seconds after which a file is closed and the next segment begun (0: one file
        per node); see the module docstring.
    """

    def __init__(self, files: list[str], fourcc: str = "FFV1", fps: float = 25.0,
                 color: bool = True, folder: str = "", log: logging.Logger | None = None,
                 segment_duration: float = 0.0) -> None:
        if len(fourcc) != 4:
            raise BVSError(f"recordFOURCC must have four characters, not {fourcc!r}")
        if fps <= 0:
            raise BVSError(f"recordFPS must be positive, not {fps}")
        if segment_duration < 0:
            raise BVSError(f"segmentDuration must be >= 0, not {segment_duration}")
        self.files = [expand_pattern(f, None, i + 1, folder=folder) for i, f in enumerate(files)]
        self.fourcc, self.fps, self.color = fourcc, float(fps), bool(color)
        self.log = log or _log
        self.writers: list[cv2.VideoWriter | None] = [None] * len(self.files)
        self.sizes: list[tuple[int, int] | None] = [None] * len(self.files)
        self.frames = [0] * len(self.files)
        self.segment_duration = float(segment_duration)
        #: Per node the segments begun so far (segmented) and when the open one began.
        self.segments = [0] * len(self.files)
        self._opened_at: list[float | None] = [None] * len(self.files)
        self._lock = threading.Lock()  # the segment timer closes files between writes
        self._stop = threading.Event()
        self._timer: threading.Thread | None = None
        self._reported: set[int] = set()

    def open(self) -> None:
        """Check that every output folder exists or can be created."""
        for f in self.files:
            d = os.path.dirname(os.path.abspath(f))
            try:
                os.makedirs(d, exist_ok=True)
            except OSError as e:
                raise BVSError(f"cannot create folder for video file {f}: {e}") from None

    def codec_problem(self) -> tuple[str, str] | None:
        """What keeps the files from being written, found before the first frame: ``None``,
        or ``(culprit, message)`` with culprit ``"fourcc"`` (the codec does not go into
        this container) or ``"files"`` (no codec goes into it: a missing or unknown
        extension). Probed once per extension with :func:`probe_video_writer`."""
        for ext in sorted({os.path.splitext(f)[1].lower() for f in self.files}):
            why = probe_video_writer(ext, self.fourcc, self.fps, self.color)
            if why is None:
                continue
            name = next(f for f in self.files if os.path.splitext(f)[1].lower() == ext)
            if not ext or (self.fourcc != "MJPG" and
                           probe_video_writer(ext, "MJPG", self.fps, self.color) is not None):
                return "files", f"{name}: no video codec writes {ext or 'extension-less'} files"
            return "fourcc", f"{why}; file {name}"
        return None

    def check_codec(self) -> None:
        """Raise :class:`~bvs.errors.BVSError` with :meth:`codec_problem`'s message."""
        problem = self.codec_problem()
        if problem is not None:
            raise BVSError(problem[1])

    def write(self, node: int, img: np.ndarray) -> None:
        """Append ``img`` to the file of 0-based ``node`` (opening it at the first frame).

        Raises
        ------
        BVSError
            When the writer does not open for this frame size, the size changes, or the
            backend refuses the frame (disk full, encoder error): nothing is dropped
            silently.
        """
        frame = _to_bgr8(img, self.color)
        with self._lock:
            self._write(node, frame)

    def _write(self, node: int, frame: np.ndarray) -> None:
        h, w = frame.shape[:2]
        if self.sizes[node] is not None and self.sizes[node] != (w, h):
            raise BVSError(f"frame size {w}x{h} differs from {self.sizes[node][0]}x"
                           f"{self.sizes[node][1]} of the video {self.files[node]} being written")
        opened = self._opened_at[node]
        if opened is not None and time.monotonic() - opened >= self.segment_duration:
            self._close_segment(node)  # due: do not wait for the timer (a starved thread)
        if self.writers[node] is None:
            self._open_writer(node, w, h)
        if self.writers[node].write(frame) is False:
            raise BVSError(f"video writer refused frame {self.frames[node]} of "
                           f"{self.files[node]} (disk full, or the encoder failed)")
        self.frames[node] += 1

    def _open_writer(self, node: int, w: int, h: int) -> None:
        path = self.files[node]
        if self.segment_duration > 0:
            path = segment_path(path, self.segments[node])
        with opencv_messages() as msgs:
            wr = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*self.fourcc), self.fps, (w, h),
                                 self.color)
        if not wr.isOpened():
            why = "; ".join(msgs)
            raise BVSError(f"cannot open video writer for {path} "
                           f"(codec {self.fourcc!r}, {w}x{h})" + (f": {why}" if why else ""))
        self.writers[node], self.sizes[node] = wr, (w, h)
        if self.segment_duration > 0:
            self.segments[node] += 1
            self._opened_at[node] = time.monotonic()
            _write_playlist(self.files[node], self.segments[node])
            if self._timer is None:
                self._timer = threading.Thread(target=self._close_due, daemon=True,
                                               name="bvs-video-segments")
                self._timer.start()

    def _close_due(self) -> None:
        """Timer thread: close each segment ``segment_duration`` s after it was opened, also
        when no frame comes (a paused system), so that a kill cannot lose older frames."""
        tick = min(0.1, self.segment_duration / 4)
        while not self._stop.wait(tick):
            now = time.monotonic()
            with self._lock:
                for i, t in enumerate(self._opened_at):
                    if t is not None and now - t >= self.segment_duration:
                        self._close_segment(i)

    def _close_segment(self, node: int) -> None:
        self.writers[node].release()
        self.writers[node], self._opened_at[node] = None, None

    def close(self) -> None:
        """Finalise every open file (idempotent)."""
        self._stop.set()
        if self._timer is not None:
            self._timer.join()
            self._timer = None
        with self._lock:
            for i, wr in enumerate(self.writers):
                if wr is not None:
                    wr.release()
                self.writers[i], self._opened_at[i] = None, None
                if self.segment_duration <= 0:
                    if wr is not None:
                        self.log.info("wrote %d frames to %s", self.frames[i], self.files[i])
                elif self.segments[i] and i not in self._reported:
                    self._reported.add(i)
                    # name the files written: NAME.avi itself never exists
                    n = self.segments[i]
                    names = os.path.basename(segment_path(self.files[i], 0))
                    if n > 1:
                        names += f" .. {os.path.basename(segment_path(self.files[i], n - 1))}"
                    self.log.info("wrote %d frames in %d segment(s) (%s), listed in %s",
                                  self.frames[i], n, names, segment_playlist(self.files[i]))


class ImageSink:
    """Write numbered images, one pattern per node (the syntax of the image source).

    The counter of each saved frame is the given one, or ``start, start + step, ...``.
    """

    def __init__(self, patterns: list[str], start: int = 0, step: int = 1, padding: int = 5,
                 folder: str = "", params: list[int] | None = None) -> None:
        self.patterns = list(patterns)
        self.counter = int(start)
        self.step = int(step)
        self.padding, self.folder = padding, folder
        self.params = params or []
        for p in self.patterns:
            if "{FRAME}" not in p:
                raise BVSError(f"image pattern {p!r} for saving needs a {{FRAME}} placeholder")

    def open(self) -> None:
        """Check that OpenCV writes the patterns' image formats and that every output
        folder exists or can be created."""
        for i, p in enumerate(self.patterns):
            path = expand_pattern(p, 0, i + 1, self.padding, self.folder)
            if not cv2.haveImageWriter(path):
                raise BVSError(f"image pattern {p!r}: OpenCV writes no "
                               f"{os.path.splitext(path)[1] or 'extension-less'} images "
                               "(use .png, .tiff, .jpg, ...)")
            d = os.path.dirname(os.path.abspath(path))
            try:
                os.makedirs(d, exist_ok=True)
            except OSError as e:
                raise BVSError(f"cannot create folder for images {path}: {e}") from None

    def path(self, node: int, counter: int) -> str:
        return expand_pattern(self.patterns[node], counter, node + 1, self.padding, self.folder)

    def write(self, node: int, img: np.ndarray, counter: int | None = None) -> str:
        """Save ``img`` for 0-based ``node``; returns the path written."""
        c = self.counter if counter is None else int(counter)
        path = self.path(node, c)
        try:
            ok = cv2.imwrite(path, np.ascontiguousarray(img), self.params)
        except cv2.error as e:  # e.g. a pixel type the format cannot hold
            raise BVSError(f"cannot write image {path}: {e.err}") from None
        if not ok:
            raise BVSError(f"cannot write image {path}")
        return path

    def advance(self) -> None:
        """Move the default counter to the next frame number."""
        self.counter += self.step

    def close(self) -> None:
        pass
