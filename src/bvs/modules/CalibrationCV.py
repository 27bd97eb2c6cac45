"""CalibrationCV: (stereo) camera calibration and rectification (thesis 3.4.2).

A thin adapter over :mod:`bvs.calib`. When ``directory/calibrationFile`` exists it is
loaded and the inputs ``in1..N`` are rectified to ``out1..N``. Otherwise the module
calibrates live with a :class:`~bvs.calib.session.CalibrationSession`: it looks for the
pattern (half resolution first, confirmed at full resolution), takes shots automatically
every ``autoShotDelay`` seconds (0: only on ``inShot`` or ``set <id>.takeShot=1``),
optionally guided through a 3x3 grid of image sectors (preview on ``outPreview``), then
solves, saves the file and starts rectifying. With ``useSavedImages`` it calibrates from
the shots in ``shotDirectory`` and returns SHUTDOWN.

What can be checked before round 0 is checked in ``setup()``, as a one-line
:class:`~bvs.errors.ModuleConfigError` naming the option: the pattern, missing or too few
saved shots, a missing (``requireCalibration``) or unreadable calibration file, a
calibration folder that cannot be written.
"""

from __future__ import annotations

import os
import time

import cv2
import numpy as np

import bvs
from bvs.calib import (
    PATTERNS,
    CalibrationGuide,
    PatternSpec,
    StereoCalibration,
    StereoReport,
    draw_grid_overlay,
    is_identity_map,
    load_calibration,
    load_shots,
    rectify_maps,
    rectify_pair,
)
from bvs.calib.session import CalibrationSession
from bvs.errors import BVSError, ModuleConfigError


class CalibrationCV(bvs.Module):
    """Calibrate one camera or a stereo pair and rectify its images."""

    outPreview = bvs.Output(np.ndarray, doc="BGR preview of node 1 while calibrating: "
                            "detection, guide sector, progress")
    inShot = bvs.Input(object, doc="any new value takes a shot (manual mode)")

    pattern = bvs.Option(str, "chessboard", "chessboard, circles, acircles or charuco",
                         choices=PATTERNS, mutable=False)
    gridX = bvs.Option(int, 9, "pattern points per row (charuco: squares per row)",
                       mutable=False, min=1)
    gridY = bvs.Option(int, 6, "pattern rows (charuco: squares per column)", mutable=False,
                       min=1)
    gridBlobSize = bvs.Option(float, 0.025, "square edge or circle spacing in metres",
                              mutable=False, min=0)
    charucoDictionary = bvs.Option(str, "DICT_5X5_100", "ArUco dictionary of the ChArUco "
                                   "board", mutable=False)
    numNodes = bvs.Option(int, 2, "1 (single camera) or 2 (stereo pair)", choices=(1, 2),
                          mutable=False)
    directory = bvs.Option(str, "calibration", "folder of the calibration file", mutable=False,
                           path=True)
    calibrationFile = bvs.Option(str, "stereoCalibration.yml", "calibration file name in "
                                 "directory (OpenCV YAML)", mutable=False)
    shotDirectory = bvs.Option(str, "", "folder of saved shots (default directory/shots)",
                               mutable=False, path=True)
    autoShotDelay = bvs.Option(float, 1.0, "seconds between automatic shots (0: manual)",
                               min=0)
    numDetections = bvs.Option(int, 20, "shots to take without the guide", min=1)
    useCalibrationGuide = bvs.Option(bool, False, "guide shots through 3x3 image sectors",
                                     mutable=False)
    sectorDetections = bvs.Option(int, 3, "shots per guide sector", mutable=False, min=1)
    saveImages = bvs.Option(bool, False, "save accepted shots to shotDirectory")
    useSavedImages = bvs.Option(bool, False, "calibrate from the saved shots, then SHUTDOWN",
                                mutable=False)
    rectifyOutput = bvs.Option(bool, True, "send rectified images (false: pass through)")
    addGridOverlay = bvs.Option(bool, False, "draw horizontal lines on the outputs")
    fisheye = bvs.Option(bool, False, "use the fisheye camera model", mutable=False)
    maxViewError = bvs.Option(float, 1.0, "reject views with RMS reprojection error above "
                              "this (px; 0: keep all)", mutable=False, min=0)
    rectifyAlpha = bvs.Option(float, 0.0, "stereoRectify alpha: 0 valid pixels only, 1 all "
                              "source pixels", mutable=False)
    detectionScale = bvs.Option(float, 0.5, "scale of the fast live detection pass",
                                mutable=False)
    takeShot = bvs.Option(bool, False, "set to 1 to take a shot now (manual mode)")
    requireCalibration = bvs.Option(bool, False, "a missing calibration file is an error "
                                    "(instead of calibrating live)", mutable=False)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        for i in range(1, self.numNodes + 1):
            self.add_input(f"in{i}", np.ndarray, f"camera {i} image")
            self.add_output(f"out{i}", np.ndarray, f"camera {i} image, rectified")
        self.calib: StereoCalibration | None = None
        self.maps = None
        self.identity: dict = {}  # (camera, dtype): remap leaves such images unchanged
        self.session: CalibrationSession | None = None
        self._offline_done = False

    # -- paths and state ------------------------------------------------------------

    @property
    def calibration_path(self) -> str:
        return os.path.join(self.directory, self.calibrationFile)

    @property
    def shot_path(self) -> str:
        return self.shotDirectory or os.path.join(self.directory, "shots")

    @property
    def shots(self) -> list:
        """Shots taken so far by the live calibration."""
        return self.session.shots if self.session is not None else []

    @property
    def guide(self) -> CalibrationGuide | None:
        return self.session.guide if self.session is not None else None

    @property
    def report(self) -> StereoReport | None:
        """Report of the last calibration solved by this module."""
        return self.session.report if self.session is not None else None

    # -- lifecycle --------------------------------------------------------------

    def setup(self) -> None:
        self.spec = self._pattern_spec()
        self.calib, self.maps, self.session = None, None, None
        if self.useSavedImages:
            self.session = self._new_session()
            try:  # detection happens here, so missing or unusable shots fail before round 0
                self.session.load_saved(load_shots(self.shot_path, self.numNodes),
                                        where=self.shot_path)
            except BVSError as e:
                raise ModuleConfigError(self.id, "shotDirectory", str(e)) from None
            return
        if os.path.isfile(self.calibration_path):
            try:
                self.calib = load_calibration(self.calibration_path)
            except BVSError as e:
                raise ModuleConfigError(self.id, "calibrationFile", str(e)) from None
            self.log.info("using calibration %s (%dx%d, RMS %.3f px)", self.calibration_path,
                          *self.calib.image_size, self.calib.rms)
            return
        if self.requireCalibration:
            raise ModuleConfigError(self.id, "calibrationFile",
                                    f"{self.calibration_path}: calibration file not found "
                                    "(requireCalibration = on; calibrate first)")
        _check_writable(self.id, "directory", self.directory)
        if self.saveImages:
            _check_writable(self.id, "shotDirectory", self.shot_path)
        self.session = self._new_session()
        self.log.info("no calibration file %s: calibrating live (%s)", self.calibration_path,
                      "guide" if self.useCalibrationGuide else f"{self.numDetections} shots")

    def _pattern_spec(self) -> PatternSpec:
        try:
            return PatternSpec(self.pattern, (self.gridX, self.gridY), self.gridBlobSize,
                               self.charucoDictionary)
        except BVSError as e:
            option = ("gridX" if self.gridX < 2 else "gridY" if self.gridY < 2 else
                      "gridBlobSize" if self.gridBlobSize <= 0 else "charucoDictionary")
            raise ModuleConfigError(self.id, option, str(e)) from None

    def _new_session(self) -> CalibrationSession:
        return CalibrationSession(
            self.spec, self.numNodes, num_detections=self.numDetections,
            auto_shot_delay=self.autoShotDelay, use_guide=self.useCalibrationGuide,
            sector_detections=self.sectorDetections, detection_scale=self.detectionScale,
            fisheye=self.fisheye, max_view_error=self.maxViewError,
            rectify_alpha=self.rectifyAlpha, calibration_path=self.calibration_path,
            shot_directory=self.shot_path, save_images=self.saveImages,
            clock=time.monotonic, log=self.log)

    def on_option_changed(self, name: str, old, new) -> None:
        if name == "takeShot" and new:
            self.takeShot = False
            if self.session is not None:
                self.session.request_shot()
        elif self.session is not None and name in _SESSION_OPTIONS:
            setattr(self.session, _SESSION_OPTIONS[name], new)

    def execute(self) -> bvs.Status:
        if self.useSavedImages:
            if not self._offline_done:   # the framework drains one more round after SHUTDOWN
                self._offline_done = True
                self.calibrate_from_saved()
            return bvs.Status.SHUTDOWN
        frames = [self.inputs[f"in{i}"].receive() for i in range(1, self.numNodes + 1)]
        if any(f is None for f in frames):
            return bvs.Status.NOINPUT
        sizes = {f.shape[:2] for f in frames}
        if len(sizes) > 1:
            raise BVSError(f"module {self.id!r}: input images differ in size: {sorted(sizes)}")
        if self.inShot.receive() is not None and self.session is not None:
            self.session.request_shot()
        if self.calib is None:
            step = self.session.step(frames, preview=self.outPreview.active)
            if step.preview is not None:
                self.outPreview.send(step.preview)
            if not self.session.done:
                self._send(frames)
                return bvs.Status.OK
            self.calib, self.maps = self.session.calibration, None
        self._send(self._rectify(frames))
        return bvs.Status.OK

    def calibrate_from_saved(self) -> StereoReport:
        """Calibrate from the saved shots detected in ``setup()``, save; returns the report."""
        try:
            return self.session.solve()
        except BVSError as e:
            raise ModuleConfigError(self.id, "shotDirectory", f"{self.shot_path}: {e}") from None

    # -- rectification ------------------------------------------------------------

    def _rectify(self, frames: list[np.ndarray]) -> list[np.ndarray]:
        h, w = frames[0].shape[:2]
        cw, ch = self.calib.image_size
        if (w, h) != (cw, ch):
            raise BVSError(f"{self.calibration_path}: calibration is for {cw}x{ch} images but "
                           f"module {self.id!r} receives {w}x{h}; recalibrate (delete the file)"
                           " or fix the capture size")
        if not self.rectifyOutput:
            return frames
        if self.maps is None:
            self.maps = rectify_maps(self.calib)
            self.identity = {}
        skip = [self._unchanged(i, f.dtype) for i, f in enumerate(frames)]
        if len(frames) == 2 and not any(skip):
            return list(rectify_pair(frames[0], frames[1], self.maps))
        return [f if skip[i] else cv2.remap(f, self.maps[2 * i], self.maps[2 * i + 1],
                                            cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
                for i, f in enumerate(frames)]

    def _unchanged(self, camera: int, dtype) -> bool:
        """Whether rectifying camera ``camera``'s ``dtype`` images changes nothing (an
        already rectified camera: a simulated one, a rectifying driver), so that they are
        passed on as they are (bit for bit what remap gives, at no cost)."""
        key = (camera, np.dtype(dtype))
        if key not in self.identity:
            self.identity[key] = is_identity_map(self.maps[2 * camera],
                                                 self.maps[2 * camera + 1], dtype)
        return self.identity[key]

    def _send(self, frames: list[np.ndarray]) -> None:
        for i, f in enumerate(frames, start=1):
            self.outputs[f"out{i}"].send(draw_grid_overlay(f) if self.addGridOverlay else f)


#: Runtime-settable options the live session reads, by session attribute.
_SESSION_OPTIONS = {"autoShotDelay": "auto_shot_delay", "numDetections": "num_detections",
                    "saveImages": "save_images"}


def _check_writable(module_id: str, option: str, folder: str) -> None:
    """Refuse a folder that cannot be created or written (checked in setup, before the
    shots are taken, so no calibration is lost at the end)."""
    probe = os.path.abspath(folder or ".")
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe) or not os.access(probe, os.W_OK | os.X_OK):
        raise ModuleConfigError(module_id, option, f"{folder}: cannot create or write this "
                                f"folder ({probe} is not a writable folder)")
