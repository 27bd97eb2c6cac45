"""CalibrationCV: (stereo) camera calibration and rectification (thesis 3.4.2).

A thin adapter over :mod:`bvs.calib`. When ``directory/calibrationFile`` exists it is
loaded and the inputs ``in1..N`` are rectified to ``out1..N``. Otherwise the module
calibrates live: it looks for the pattern (half resolution first, confirmed at full
resolution), takes shots automatically every ``autoShotDelay`` seconds (0: only on
``inShot`` or ``set <id>.takeShot=1``), optionally guided through a 3x3 grid of image
sectors (preview on ``outPreview``), then solves, saves the file and starts rectifying.
With ``useSavedImages`` it calibrates from the shots in ``shotDirectory`` and returns
SHUTDOWN.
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
    calibrate_single,
    calibrate_stereo,
    detect,
    detect_two_stage,
    draw_grid_overlay,
    load_calibration,
    load_shots,
    rectify_maps,
    save_calibration,
    save_shot,
)
from bvs.calib.calibfile import rectify_pair
from bvs.errors import BVSError


class CalibrationCV(bvs.Module):
    """Calibrate one camera or a stereo pair and rectify its images."""

    outPreview = bvs.Output(np.ndarray, doc="BGR preview of node 1 while calibrating: "
                            "detection, guide sector, progress")
    inShot = bvs.Input(object, doc="any new value takes a shot (manual mode)")

    pattern = bvs.Option(str, "chessboard", "chessboard, circles, acircles or charuco",
                         choices=PATTERNS, mutable=False)
    gridX = bvs.Option(int, 9, "pattern points per row (charuco: squares per row)",
                       mutable=False)
    gridY = bvs.Option(int, 6, "pattern rows (charuco: squares per column)", mutable=False)
    gridBlobSize = bvs.Option(float, 0.025, "square edge or circle spacing in metres",
                              mutable=False)
    charucoDictionary = bvs.Option(str, "DICT_5X5_100", "ArUco dictionary of the ChArUco "
                                   "board", mutable=False)
    numNodes = bvs.Option(int, 2, "1 (single camera) or 2 (stereo pair)", choices=(1, 2),
                          mutable=False)
    directory = bvs.Option(str, "calibration", "folder of the calibration file", mutable=False)
    calibrationFile = bvs.Option(str, "stereoCalibration.yml", "calibration file name in "
                                 "directory (OpenCV YAML)", mutable=False)
    shotDirectory = bvs.Option(str, "", "folder of saved shots (default directory/shots)",
                               mutable=False)
    autoShotDelay = bvs.Option(float, 1.0, "seconds between automatic shots (0: manual)")
    numDetections = bvs.Option(int, 20, "shots to take without the guide")
    useCalibrationGuide = bvs.Option(bool, False, "guide shots through 3x3 image sectors",
                                     mutable=False)
    sectorDetections = bvs.Option(int, 3, "shots per guide sector", mutable=False)
    saveImages = bvs.Option(bool, False, "save accepted shots to shotDirectory")
    useSavedImages = bvs.Option(bool, False, "calibrate from the saved shots, then SHUTDOWN",
                                mutable=False)
    rectifyOutput = bvs.Option(bool, True, "send rectified images (false: pass through)")
    addGridOverlay = bvs.Option(bool, False, "draw horizontal lines on the outputs")
    fisheye = bvs.Option(bool, False, "use the fisheye camera model", mutable=False)
    maxViewError = bvs.Option(float, 1.0, "reject views with RMS reprojection error above "
                              "this (px; 0: keep all)", mutable=False)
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
        self.calib = None
        self.maps = None
        self.shots: list[list] = []
        self.guide: CalibrationGuide | None = None
        self._last_shot = -np.inf
        self._shot_requested = False
        self._offline_done = False

    # -- paths ------------------------------------------------------------------

    @property
    def calibration_path(self) -> str:
        return os.path.join(self.directory, self.calibrationFile)

    @property
    def shot_path(self) -> str:
        return self.shotDirectory or os.path.join(self.directory, "shots")

    # -- lifecycle --------------------------------------------------------------

    def setup(self) -> None:
        self.spec = PatternSpec(self.pattern, (self.gridX, self.gridY), self.gridBlobSize,
                                self.charucoDictionary)
        if self.useSavedImages:
            return
        if os.path.isfile(self.calibration_path):
            self.calib = load_calibration(self.calibration_path)
            self.log.info("using calibration %s (%dx%d, RMS %.3f px)", self.calibration_path,
                          *self.calib.image_size, self.calib.rms)
        elif self.requireCalibration:
            raise BVSError(f"{self.calibration_path}: calibration file not found (module "
                           f"{self.id!r} has requireCalibration = on; calibrate first)")
        else:
            self.log.info("no calibration file %s: calibrating live (%s)",
                          self.calibration_path,
                          "guide" if self.useCalibrationGuide else f"{self.numDetections} shots")

    def on_option_changed(self, name: str, old, new) -> None:
        if name == "takeShot" and new:
            self._shot_requested = True
            self.takeShot = False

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
        if self.inShot.receive() is not None:
            self._shot_requested = True
        if self.calib is None:
            self._live_step(frames)
            if self.calib is None:
                self._send(frames)
                return bvs.Status.OK
        self._send(self._rectify(frames))
        return bvs.Status.OK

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
        if len(frames) == 2:
            return list(rectify_pair(frames[0], frames[1], self.maps))
        return [cv2.remap(frames[0], self.maps[0], self.maps[1], cv2.INTER_LINEAR)]

    def _send(self, frames: list[np.ndarray]) -> None:
        for i, f in enumerate(frames, start=1):
            port = self.outputs[f"out{i}"]
            if port.active or self.info is None:
                port.send(draw_grid_overlay(f) if self.addGridOverlay else f)

    # -- live calibration ---------------------------------------------------------

    def _wanted(self) -> int:
        return self.guide.total if self.guide is not None else self.numDetections

    def _live_step(self, frames: list[np.ndarray]) -> None:
        h, w = frames[0].shape[:2]
        if self.useCalibrationGuide and self.guide is None:
            self.guide = CalibrationGuide(self.sectorDetections, (w, h))
        now = time.monotonic()
        if self.autoShotDelay > 0:
            due = now - self._last_shot >= self.autoShotDelay
        else:
            due = self._shot_requested
        preview = self.outPreview.active or self.info is None
        dets = None
        if due or preview:
            dets = [detect_two_stage(f, self.spec, self.detectionScale) for f in frames]
            if any(d is None for d in dets):
                dets = None
        if due and dets is not None:
            centre = dets[0].centre
            if self.guide is None or self.guide.offer(centre):
                self._accept(frames, dets)
                self._last_shot = now
                self._shot_requested = False
        if preview:
            self.outPreview.send(self._preview(frames[0], dets))
        if len(self.shots) >= self._wanted():
            try:
                self._solve((w, h))
            except BVSError as e:
                self.log.error("calibration failed (%s); starting over", e)
                self.shots = []
                self.guide = None

    def _accept(self, frames, dets) -> None:
        self.shots.append(dets)
        if self.saveImages:
            save_shot(self.shot_path, len(self.shots) - 1, frames)
        self.log.info("shot %d/%d accepted", len(self.shots), self._wanted())

    def _preview(self, frame: np.ndarray, dets) -> np.ndarray:
        img = frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        img = np.ascontiguousarray(img[:, :, :3]).copy()
        if dets is not None:
            for x, y in dets[0].image_points.reshape(-1, 2):
                cv2.circle(img, (int(x), int(y)), 3, (0, 0, 255), -1)
        if self.guide is not None:
            return self.guide.draw(img, dets[0].centre if dets is not None else None)
        cv2.putText(img, f"shots {len(self.shots)}/{self._wanted()}", (8, img.shape[0] - 10),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
        return img

    # -- solving --------------------------------------------------------------------

    def _solve(self, size: tuple[int, int]) -> None:
        dets = [[s[n] for s in self.shots] for n in range(self.numNodes)]
        if self.numNodes == 2:
            rep = calibrate_stereo(dets[0], dets[1], size, self.fisheye, self.maxViewError,
                                   self.rectifyAlpha, log=self.log)
        else:
            rep = calibrate_single(dets[0], size, self.fisheye, self.maxViewError,
                                   self.rectifyAlpha, log=self.log)
        self.report = rep
        self.log.info("calibrated: %s", rep.summary())
        self.log.info("per-view RMS errors (px): %s",
                      ", ".join(f"{i}:{e.max():.3f}" for i, e in zip(rep.kept, rep.view_errors)))
        save_calibration(self.calibration_path, rep.calibration)
        self.log.info("saved %s", self.calibration_path)
        self.calib = rep.calibration
        self.maps = None
        self.shots = []

    def calibrate_from_saved(self):
        """Detect the pattern in every saved shot, calibrate, save; returns the report."""
        shots = load_shots(self.shot_path, self.numNodes)
        sizes = {img.shape[:2] for s in shots for img in s}
        if len(sizes) > 1:
            raise BVSError(f"{self.shot_path}: saved shots differ in size: {sorted(sizes)}")
        h, w = sizes.pop()
        usable = []
        for k, s in enumerate(shots):
            dets = [detect(img, self.spec) for img in s]
            if any(d is None for d in dets):
                self.log.warning("shot %d: pattern not found in every image; skipped", k)
                continue
            usable.append(dets)
        self.log.info("%d of %d saved shots usable", len(usable), len(shots))
        self.shots = usable
        self._solve((w, h))
        return self.report
