"""The live-calibration state machine of CalibrationCV (thesis 3.4.2), without the framework.

A :class:`CalibrationSession` is offered one set of frames (one per camera) at a time.
It decides when a shot is due (every ``auto_shot_delay`` seconds of its injected
``clock``, or on :meth:`~CalibrationSession.request_shot`), looks for the pattern
(:func:`~bvs.calib.patterns.detect_two_stage`), lets the optional
:class:`~bvs.calib.guide.CalibrationGuide` accept or refuse the shot, and once enough
shots are in, solves (:func:`~bvs.calib.calibrate.calibrate_stereo` or
:func:`~bvs.calib.calibrate.calibrate_single`) and saves the calibration file. A failed
solve is logged and the session starts over, as the original module did.

:meth:`~CalibrationSession.load_saved` does the same from saved shots, for the
``useSavedImages`` mode.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import BVSError
from .calibfile import StereoCalibration, save_calibration
from .calibrate import MIN_VIEWS, StereoReport, calibrate_single, calibrate_stereo
from .guide import CalibrationGuide
from .patterns import Detection, PatternSpec, detect, detect_two_stage
from .shots import save_shot

__all__ = ["CalibrationSession", "StepResult"]

_log = logging.getLogger("bvs.calib")


@dataclass
class StepResult:
    """What one :meth:`CalibrationSession.step` did.

    ``shot_taken``: a shot was accepted; ``preview``: the BGR preview (only when asked
    for); ``report``: the solve's report when this step finished the calibration;
    ``error``: why the solve failed (the session started over).
    """

    shot_taken: bool = False
    preview: np.ndarray | None = None
    report: StereoReport | None = None
    error: str | None = None


class CalibrationSession:
    """Collect pattern shots from live frames, then calibrate and save.

    Parameters
    ----------
    spec : PatternSpec
        The calibration target.
    num_nodes : int
        1 (single camera) or 2 (stereo pair, node 1 = left).
    num_detections : int
        Shots to take without the guide.
    auto_shot_delay : float
        Seconds of ``clock`` between automatic shots; 0: only on :meth:`request_shot`.
    use_guide : bool
        Guide the shots through the 3x3 image sectors; then ``sector_detections`` shots
        per sector are taken.
    detection_scale : float
        Scale of the fast first detection pass (1: full resolution only).
    fisheye, max_view_error, rectify_alpha
        Passed to the solver (see :func:`~bvs.calib.calibrate.calibrate_stereo`).
    calibration_path : str, optional
        Where the solved calibration is saved (not saved when ``None``).
    shot_directory : str, optional
        Where accepted shots are saved while ``save_images`` is true.
    clock : callable
        Returns the current time in seconds; ``time.monotonic`` by default, a fake in tests.
    log : logging.Logger, optional
        Where progress goes (default ``bvs.calib``).

    Examples
    --------
    >>> t = [0.0]
    >>> s = CalibrationSession(PatternSpec(), 1, auto_shot_delay=2.0, clock=lambda: t[0])
    >>> s.shot_due(), s.wanted
    (True, 20)
    """

    def __init__(self, spec: PatternSpec, num_nodes: int = 2, *, num_detections: int = 20,
                 auto_shot_delay: float = 1.0, use_guide: bool = False,
                 sector_detections: int = 3, detection_scale: float = 0.5,
                 fisheye: bool = False, max_view_error: float = 1.0, rectify_alpha: float = 0.0,
                 calibration_path: str | None = None, shot_directory: str | None = None,
                 save_images: bool = False, clock: Callable[[], float] = time.monotonic,
                 log: logging.Logger | None = None) -> None:
        if num_nodes not in (1, 2):
            raise BVSError(f"calibration needs 1 or 2 cameras, not {num_nodes}")
        self.spec = spec
        self.num_nodes = num_nodes
        self.num_detections = num_detections
        self.auto_shot_delay = auto_shot_delay
        self.use_guide = use_guide
        self.sector_detections = sector_detections
        self.detection_scale = detection_scale
        self.fisheye, self.max_view_error, self.rectify_alpha = (
            fisheye, max_view_error, rectify_alpha)
        self.calibration_path = calibration_path
        self.shot_directory = shot_directory
        self.save_images = save_images
        self.clock = clock
        self.log = log or _log
        self.shots: list[list[Detection]] = []
        self.guide: CalibrationGuide | None = None
        self.report: StereoReport | None = None
        self.calibration: StereoCalibration | None = None
        self.image_size: tuple[int, int] | None = None
        self._last_shot = -np.inf
        self._requested = False

    # -- state ----------------------------------------------------------------------

    @property
    def wanted(self) -> int:
        """Shots needed before solving."""
        if self.guide is not None:
            return self.guide.total
        if self.use_guide:
            return self.sector_detections * 9
        return self.num_detections

    @property
    def done(self) -> bool:
        """Whether a calibration has been solved."""
        return self.calibration is not None

    def request_shot(self) -> None:
        """Take the next shot in which the pattern is found (manual mode)."""
        self._requested = True

    def shot_due(self, now: float | None = None) -> bool:
        """Whether frames offered at ``now`` (default: the clock's time) would be a shot:
        the delay has passed since the last shot (automatic mode), or a shot was requested
        (``auto_shot_delay <= 0``)."""
        if self.auto_shot_delay > 0:
            now = self.clock() if now is None else now
            return now - self._last_shot >= self.auto_shot_delay
        return self._requested

    def reset(self) -> None:
        """Drop the shots and the guide's progress (a new calibration starts)."""
        self.shots = []
        self.guide = None

    # -- live frames ----------------------------------------------------------------

    def step(self, frames: Sequence[np.ndarray], preview: bool = False) -> StepResult:
        """Offer one frame per camera.

        Detects the pattern when a shot is due (or a preview is wanted), takes the shot
        when every camera sees it (and the guide accepts its centre), and solves once
        :attr:`wanted` shots are in. Does nothing but the preview once :attr:`done`.

        Raises
        ------
        BVSError
            When the frames differ in size or their number is not ``num_nodes``.
        """
        if len(frames) != self.num_nodes:
            raise BVSError(f"calibration of {self.num_nodes} camera(s) got {len(frames)} "
                           "frames")
        sizes = {f.shape[:2] for f in frames}
        if len(sizes) > 1:
            raise BVSError(f"input images differ in size: {sorted(sizes)}")
        h, w = frames[0].shape[:2]
        result = StepResult()
        if self.done:
            return result
        if self.use_guide and self.guide is None:
            self.guide = CalibrationGuide(self.sector_detections, (w, h))
        now = self.clock()
        due = self.shot_due(now)
        dets = None
        if due or preview:
            dets = [detect_two_stage(f, self.spec, self.detection_scale) for f in frames]
            if any(d is None for d in dets):
                dets = None
        if due and dets is not None and (self.guide is None or self.guide.offer(dets[0].centre)):
            self._accept(frames, dets, now)
            result.shot_taken = True
        if preview:
            result.preview = self.draw_preview(frames[0], dets)
        if len(self.shots) >= self.wanted:
            try:
                rep = self._calibrate((w, h))
            except BVSError as e:
                self.log.error("calibration failed (%s); starting over", e)
                result.error = str(e)
                self.reset()
            else:   # a file that cannot be written is the caller's error, not a restart
                result.report = self._finish(rep)
        return result

    def _accept(self, frames: Sequence[np.ndarray], dets: list[Detection], now: float) -> None:
        self.shots.append(dets)
        self._last_shot = now
        self._requested = False
        if self.save_images and self.shot_directory:
            save_shot(self.shot_directory, len(self.shots) - 1, list(frames))
        self.log.info("shot %d/%d accepted", len(self.shots), self.wanted)

    def draw_preview(self, frame: np.ndarray, dets: list[Detection] | None) -> np.ndarray:
        """BGR copy of ``frame`` with the detected points, the guide and the progress."""
        img = frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        img = np.ascontiguousarray(img[:, :, :3]).copy()
        if dets is not None:
            for x, y in dets[0].image_points.reshape(-1, 2):
                cv2.circle(img, (int(x), int(y)), 3, (0, 0, 255), -1)
        if self.guide is not None:
            return self.guide.draw(img, dets[0].centre if dets is not None else None)
        cv2.putText(img, f"shots {len(self.shots)}/{self.wanted}", (8, img.shape[0] - 10),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
        return img

    # -- saved shots ----------------------------------------------------------------

    def load_saved(self, shots: Sequence[Sequence[np.ndarray]], where: str = "saved shots"
                   ) -> int:
        """Detect the pattern (full resolution) in saved shots ``shots[k][node]`` and keep
        those seen by every camera as the session's shots; returns how many.

        Raises
        ------
        BVSError
            When the images differ in size, or fewer than the solver's minimum of views
            show the pattern; ``where`` names the shots in the message.
        """
        sizes = {img.shape[:2] for s in shots for img in s}
        if len(sizes) > 1:
            raise BVSError(f"{where}: images differ in size: {sorted(sizes)}")
        usable = []
        for k, s in enumerate(shots):
            dets = [detect(img, self.spec) for img in s]
            if any(d is None for d in dets):
                self.log.warning("shot %d: pattern not found in every image; skipped", k)
                continue
            usable.append(dets)
        self.log.info("%d of %d saved shots usable", len(usable), len(shots))
        if len(usable) < MIN_VIEWS:
            gx, gy = self.spec.grid
            raise BVSError(f"{where}: only {len(usable)} of {len(shots)} shots show the "
                           f"{self.spec.kind} {gx}x{gy} pattern in every image; calibration "
                           f"needs at least {MIN_VIEWS}")
        h, w = sizes.pop()
        self.image_size = (w, h)
        self.shots = usable
        return len(usable)

    # -- solving --------------------------------------------------------------------

    def solve(self, size: tuple[int, int] | None = None) -> StereoReport:
        """Calibrate from the shots taken, save the file (if a path is set) and return
        the report. ``size`` is ``(width, height)`` (default: that of the saved shots).

        Raises
        ------
        BVSError
            When the solver fails (too few usable views) or the file cannot be written.
        """
        return self._finish(self._calibrate(size or self.image_size))

    def _calibrate(self, size: tuple[int, int] | None) -> StereoReport:
        if size is None:
            raise BVSError("calibration: no image size (no frames or shots seen yet)")
        dets = [[s[n] for s in self.shots] for n in range(self.num_nodes)]
        args = (size, self.fisheye, self.max_view_error, self.rectify_alpha)
        if self.num_nodes == 2:
            rep = calibrate_stereo(dets[0], dets[1], *args, log=self.log)
        else:
            rep = calibrate_single(dets[0], *args, log=self.log)
        return rep

    def _finish(self, rep: StereoReport) -> StereoReport:
        self.log.info("calibrated: %s", rep.summary())
        self.log.info("per-view RMS errors (px): %s",
                      ", ".join(f"{i}:{e.max():.3f}" for i, e in zip(rep.kept, rep.view_errors)))
        if self.calibration_path:
            save_calibration(self.calibration_path, rep.calibration)
            self.log.info("saved %s", self.calibration_path)
        self.report = rep
        self.calibration = rep.calibration
        self.shots = []
        return rep
