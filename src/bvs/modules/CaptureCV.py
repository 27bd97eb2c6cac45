"""CaptureCV: cameras, video files and image sequences in and out (thesis 3.4.1).

A thin adapter over :mod:`bvs.capture`. ``mode`` picks the job:

- ``camera``, ``video``, ``image`` read ``numNodes`` synchronous streams and send them
  on ``out1..N``, with the frame counter on ``outFrame``;
- ``record`` (video files) and ``save`` (numbered images) write the inputs ``in1..N``.

``mode = auto`` (the default) takes the mode from the config section name, so thesis
figure 4.1 reads unchanged: ``cap(CaptureCV.video)`` reads videos and
``vid(CaptureCV.video_writer).in1(ground.out1)`` records one (see
:func:`mode_from_section`).

Off the round's critical path (:mod:`bvs.capture.threaded`): ``prefetch = N`` decodes
images or video frames N frame sets ahead in a thread, ``writeQueue = N`` writes in a
thread (both keep the order and raise the thread's errors in the round);
``grabThread = on`` grabs a camera at its own rate and counts and reports the frames
slow rounds drop. ``sideBySide = on`` splits the frames of one stereo device into
``out1``/``out2``.
"""

from __future__ import annotations

import re
import time

import cv2
import numpy as np

import bvs
from bvs.capture import (
    CameraSource,
    ImageSequenceSource,
    ImageSink,
    Prefetcher,
    SideBySide,
    VideoSink,
    VideoSource,
    WriteBehind,
    node_patterns,
)
from bvs.errors import BVSError, ModuleConfigError

READ_MODES = ("camera", "video", "image")
WRITE_MODES = ("record", "save")
#: The option naming the device or files of each mode (what a failed open is about).
_FILE_OPTION = {"camera": "cameraIndex", "video": "videoFiles", "image": "imageFiles",
                "record": "videoFiles", "save": "imageFiles"}


def mode_from_section(section: str) -> str:
    """The mode of ``mode = auto``: guessed from the config section name, so thesis
    figure 4.1 (``CaptureCV.video``, ``CaptureCV.video_writer``) reads unchanged.

    Examples
    --------
    >>> [mode_from_section(s) for s in ("video", "video_writer", "images", "image_saver", "x")]
    ['video', 'record', 'image', 'save', 'camera']
    """
    s = section.lower()
    writing = any(w in s for w in ("writer", "record", "save", "output"))
    if "image" in s or "save" in s:
        return "save" if writing else "image"
    if "video" in s or "record" in s:
        return "record" if writing else "video"
    return "camera"


class CaptureCV(bvs.Module):
    """Frame source or sink with ``numNodes`` nodes (``out1..N`` or ``in1..N``)."""

    outFrame = bvs.Output(int, doc="frame counter of the frames just sent (reading modes)")
    inFrame = bvs.Input(int, doc="optional frame counter naming saved images (save mode)")

    mode = bvs.Option(str, "auto", "camera, video, image (read) or record, save (write); "
                      "auto: from the config section name", choices=("auto",) + READ_MODES +
                      WRITE_MODES, mutable=False)
    numNodes = bvs.Option(int, 1, "number of nodes: outputs out1..N or inputs in1..N",
                          mutable=False, min=1)
    cameraIndex = bvs.Option(list[str], [], "per node: device index or stream URL "
                             "(default 0..N-1)", mutable=False)
    cameraWidth = bvs.Option(int, 0, "requested camera width (0: driver default)", mutable=False,
                             min=0)
    cameraHeight = bvs.Option(int, 0, "requested camera height (0: driver default)",
                              mutable=False, min=0)
    cameraFPS = bvs.Option(float, 0.0, "requested camera frame rate (0: driver default)",
                           mutable=False, min=0)
    videoFiles = bvs.Option(list[str], [], "video file per node (or one with {NODE}); "
                            "read in video mode, written in record mode", mutable=False,
                            path=True)
    imageFiles = bvs.Option(list[str], [], "image pattern per node (or one with {NODE}); "
                            "placeholders {FRAME} {NODE} {FOLDER}", mutable=False, path=True)
    folder = bvs.Option(str, "", "replacement of {FOLDER} in file names", mutable=False)
    frameNumberPadding = bvs.Option(int, 5, "digits of {FRAME}", mutable=False, min=0)
    counterStart = bvs.Option(int, 0, "first frame number (image/save modes)", mutable=False,
                              min=0)
    counterEnd = bvs.Option(int, -1, "last frame number, inclusive (-1: until a file is "
                            "missing)", mutable=False, min=-1)
    stepSize = bvs.Option(int, 1, "frame number increment (image/save modes)", mutable=False,
                          min=1)
    loop = bvs.Option(bool, False, "restart at the beginning after the last frame "
                      "(video/image modes)", mutable=False)
    recordFOURCC = bvs.Option(str, "FFV1", "codec of recorded videos (FFV1 lossless, MJPG, "
                              "mp4v, ...)", mutable=False)
    recordFPS = bvs.Option(float, 25.0, "frame rate of recorded videos", mutable=False)
    recordColor = bvs.Option(bool, True, "record BGR (true) or grey (false) video",
                             mutable=False)
    segmentDuration = bvs.Option(float, 0.0, "record mode: close each video file this many "
                                 "seconds after opening it and go on in NAME_001.avi, ... "
                                 "(listed in NAME.ffconcat), so that a killed process loses "
                                 "at most that much (0: one file)", mutable=False, min=0.0)
    readColor = bvs.Option(bool, True, "image mode: read BGR (true) or grey (false)",
                           mutable=False)
    sideBySide = bvs.Option(bool, False, "camera/video modes: one device (file) whose frames "
                            "hold left|right side by side, split into out1/out2 "
                            "(numNodes = 2)", mutable=False)
    grabThread = bvs.Option(bool, False, "camera mode: grab in a thread of its own at the "
                            "device's rate; frames the rounds are too slow for are dropped, "
                            "counted and reported", mutable=False)
    grabQueue = bvs.Option(int, 1, "camera mode with grabThread: newest frame sets kept",
                           mutable=False, min=1)
    prefetch = bvs.Option(int, 0, "image/video modes: frame sets decoded ahead in a thread "
                          "(0: in the round)", mutable=False, min=0)
    writeQueue = bvs.Option(int, 0, "record/save modes: frames queued to a writer thread, "
                            "written in order (0: in the round)", mutable=False, min=0)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.mode == "auto":
            self.mode = mode_from_section(self.section)
        if self.numNodes < 1:
            raise bvs.ConfigError(f"module {self.id!r}: numNodes must be >= 1, "
                                  f"not {self.numNodes}")
        writing = self.mode in WRITE_MODES
        for i in range(1, self.numNodes + 1):
            if writing:
                self.add_input(f"in{i}", np.ndarray, f"frames of node {i} to write")
            else:
                self.add_output(f"out{i}", np.ndarray, f"frames of node {i}")
        self.source = None
        self.sink = None
        self._drops_reported = 0
        self._drops_logged_at = 0.0
        self._ended = False
        self._read_count = 0      # frame sets sent, and the counter of the last one
        self._last_counter: int | None = None

    # -- lifecycle --------------------------------------------------------------

    def setup(self) -> None:
        """Open the source or sink; a user error is a one-line
        :class:`~bvs.errors.ModuleConfigError` naming the option (a camera or file that
        does not open, a codec the video writer refuses), raised here, before round 0."""
        try:
            part = self._make_part()
        except BVSError as e:
            raise ModuleConfigError(self.id, self._option_in(str(e)), str(e)) from None
        try:
            part.open()
        except BVSError as e:
            raise ModuleConfigError(self.id, _FILE_OPTION[self.mode], str(e)) from None
        if isinstance(getattr(part, "sink", part), VideoSink):
            problem = part.codec_problem()
            if problem is not None:
                culprit, message = problem
                raise ModuleConfigError(
                    self.id, "recordFOURCC" if culprit == "fourcc" else "videoFiles", message)

    def _make_part(self):
        n, m = self.numNodes, self.mode
        if self.sideBySide and m in ("camera", "video"):
            if n != 2:
                raise BVSError(f"sideBySide needs numNodes = 2, not {n}")
            n = 1  # one device or file, split into two nodes
        if m == "camera":
            devices = self.cameraIndex or [str(i) for i in range(n)]
            if len(devices) != n:
                raise BVSError(f"cameraIndex has {len(devices)} entries for {n} nodes")
            self.source = CameraSource(devices, self.cameraWidth, self.cameraHeight,
                                       self.cameraFPS, log=self.log)
        elif m == "video":
            files = node_patterns(self.videoFiles, n, f"{self.section}.videoFiles")
            self.source = VideoSource(files, loop=self.loop, folder=self.folder, log=self.log)
        elif m == "image":
            pats = node_patterns(self.imageFiles, n, f"{self.section}.imageFiles")
            flags = cv2.IMREAD_COLOR if self.readColor else cv2.IMREAD_GRAYSCALE
            self.source = ImageSequenceSource(
                pats, self.counterStart, self.counterEnd, self.stepSize, self.loop,
                self.frameNumberPadding, self.folder, flags=flags, log=self.log)
        elif m == "record":
            files = node_patterns(self.videoFiles, n, f"{self.section}.videoFiles")
            self.sink = VideoSink(files, self.recordFOURCC, self.recordFPS, self.recordColor,
                                  folder=self.folder, log=self.log,
                                  segment_duration=self.segmentDuration)
        else:
            pats = node_patterns(self.imageFiles, n, f"{self.section}.imageFiles")
            self.sink = ImageSink(pats, self.counterStart, self.stepSize,
                                  self.frameNumberPadding, self.folder)
        if self.source is not None:
            if m == "camera" and self.grabThread:
                self.source = Prefetcher(self.source, self.grabQueue, drop_oldest=True,
                                         name=f"bvs-grab-{self.id}")
            elif m != "camera" and self.prefetch > 0:
                self.source = Prefetcher(self.source, self.prefetch, name=f"bvs-read-{self.id}")
            if self.sideBySide and m != "image":
                self.source = SideBySide(self.source)
        elif self.writeQueue > 0:
            self.sink = WriteBehind(self.sink, self.writeQueue, name=f"bvs-write-{self.id}")
        return self.source or self.sink

    def _option_in(self, message: str) -> str:
        """The option a core error is about: the first camelCase option named in it (the
        cores word their errors with the option names), else the mode's file option."""
        for opt in self.declared_options():
            if opt.name != opt.name.lower() and re.search(rf"\b{opt.name}\b", message):
                return opt.name
        return _FILE_OPTION[self.mode]

    def execute(self) -> bvs.Status:
        if self.source is not None:
            return self._read()
        return self._write()

    @property
    def dropped(self) -> int:
        """Frame sets the grab thread dropped because the rounds were slower than the
        camera (``grabThread``; 0 otherwise)."""
        return int(getattr(self.source, "dropped", 0) or 0)

    def _report_drops(self, final: bool = False) -> None:
        dropped = self.dropped
        now = time.monotonic()
        if dropped > self._drops_reported and (final or now - self._drops_logged_at >= 1.0):
            self.log.warning("dropped %d camera frame(s) (%d in all, %d grabbed): the rounds "
                             "are slower than the camera", dropped - self._drops_reported,
                             dropped, getattr(self.source, "grabbed", 0))
            self._drops_reported, self._drops_logged_at = dropped, now

    def teardown(self) -> None:
        self._report_drops(final=True)
        for part in (self.source, self.sink):
            if part is not None:
                part.close()

    # -- work -------------------------------------------------------------------

    def _read(self) -> bvs.Status:
        stamp = time.time_ns()  # capture stamp of every node's frame (grabbed together)
        fs = self.source.read()
        self._report_drops()
        if fs is None:
            if not self._ended:  # once, not again in every round of the drain
                # the source's own counter is already past the end (an image source skips
                # ahead), so name what was actually read
                last = "" if self._last_counter is None else f" (last frame {self._last_counter})"
                self.log.info("end of data after %d frame(s)%s", self._read_count, last)
                self._ended = True
            return bvs.Status.SHUTDOWN
        if not fs.complete:
            return bvs.Status.NOINPUT
        if fs.stamp is not None:  # the grab time (a grab thread grabs before the round)
            stamp = fs.stamp
        for i, img in enumerate(fs.images, start=1):
            self.outputs[f"out{i}"].send(img, stamp=stamp)
        self.outFrame.send(fs.counter, stamp=stamp)
        self._read_count += 1
        self._last_counter = fs.counter
        return bvs.Status.OK

    def _write(self) -> bvs.Status:
        frames = [self.inputs[f"in{i}"].receive() for i in range(1, self.numNodes + 1)]
        if all(f is None for f in frames):
            return bvs.Status.NOINPUT
        counter = self.inFrame.receive() if self.inFrame.connected else None
        if counter is None and self.inFrame.connected:
            counter = self.inFrame.peek()
        for node, img in enumerate(frames):
            if img is None:
                continue
            if self.mode == "save":
                self.sink.write(node, img, counter)
            else:
                self.sink.write(node, img)
        if self.mode == "save":
            self.sink.advance()
        return bvs.Status.OK
