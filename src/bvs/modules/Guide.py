"""Guide: free path and obstacles in metres from the ground detector's result (issue 12).

A thin adapter over :func:`bvs.guide.advise`: connect the disparity map and the
GroundDetector's ``outMask``::

    guide(Guide).inDisparity(elas.outL).inMask(ground.outMask).inImage(calib.out1)

The camera comes from ``calibrationFile`` (CalibrationCV's file or the ``calib.yml`` of
``bvs sim``), scaled to the disparity map's width when it differs from the calibration's
``image_size`` (StereoELAS ``scalingFactor``) unless ``imageScale`` says otherwise;
the previous round's advice smooths this one (docs/guidance.md).
``out1`` (the advice drawn on ``inImage`` or on the disparity map) is drawn only when
something is connected to it.
"""

from __future__ import annotations

import numpy as np

import bvs
from bvs.errors import BVSError
from bvs.guide import Advice, Camera, advise
from bvs.guide.draw import draw_advice


class Guide(bvs.Module):
    """Free distance, heading and obstacles for the user (bvs.guide.advise)."""

    inDisparity = bvs.Input(np.ndarray, doc="left disparity map (float px, < 0 invalid)")
    inMask = bvs.Input(np.ndarray, doc="accessible section (GroundDetector.outMask, 0/255)")
    inImage = bvs.Input(np.ndarray, doc="optional left image to draw the advice on")
    outAdvice = bvs.Output(Advice, doc="bvs.guide.Advice of the frame")
    out1 = bvs.Output(np.ndarray, doc="BGR uint8: corridor, heading arrow, distance")

    calibrationFile = bvs.Option(str, "", "calibration file of the rig (OpenCV YAML: "
                                 "CalibrationCV or bvs sim calib.yml)", mutable=False,
                                 path=True)
    imageScale = bvs.Option(float, 0.0, "disparity map size / calibration size (0: from "
                            "the map's width and the calibration's image_size)", min=0.0,
                            max=1.0, mutable=False)
    corridorWidth = bvs.Option(float, 0.8, "width of the corridor the user needs (m)",
                               min=0.05)
    stopDistance = bvs.Option(float, 1.5, "blocked below this free distance (m)", min=0.0)
    maxRange = bvs.Option(float, 10.0, "distances are capped here (m)", min=0.5)
    smoothing = bvs.Option(bool, True, "smooth with the previous advice (hysteresis)")

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.camera: Camera | None = None
        self.advice: Advice | None = None

    def setup(self) -> None:
        if not self.calibrationFile:
            raise BVSError(f"module {self.id!r} (Guide): option calibrationFile is empty; "
                           "give the rig's calibration file (e.g. data/sample/calib.yml)")
        camera = Camera.from_calibration(self.calibrationFile)
        self.camera = camera if self.imageScale in (0.0, 1.0) else camera.scaled(self.imageScale)
        self.log.info("camera f = %.1f px, B = %.3f m from %s", self.camera.focal_px,
                      self.camera.baseline_m, self.calibrationFile)

    def execute(self):
        d = self.inDisparity.receive()
        if d is None:
            return bvs.Status.NOINPUT
        mask = self.inMask.receive()
        if mask is None:
            mask = self.inMask.peek()
        if mask is None:
            return bvs.Status.NOINPUT
        if self.camera is None:
            self.setup()
        if self.imageScale == 0.0 and self.camera.image_size is not None and \
                np.shape(d)[1] != self.camera.image_size[0]:
            self.camera = self.camera.for_width(np.shape(d)[1])
            self.log.info("disparity maps are %dx%d: camera scaled to f = %.1f px",
                          np.shape(d)[1], np.shape(d)[0], self.camera.focal_px)
        previous = self.advice if self.smoothing else None
        self.advice = advise(d, mask, self.camera, corridor_width=self.corridorWidth,
                             stop_distance=self.stopDistance, max_range=self.maxRange,
                             previous=previous)
        self.outAdvice.send(self.advice)
        if self.out1.active:
            image = self.inImage.peek() if self.inImage.connected else None
            if image is not None and np.shape(image)[:2] != np.shape(d):
                image = None
            if image is None:
                image = np.clip(np.asarray(d), 0, None)
            self.out1.send(draw_advice(self.advice, self.camera, image))
        return bvs.Status.OK
