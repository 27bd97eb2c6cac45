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

The three inputs of one frame are paired by capture stamp (``Input.stamp``): with the
ground detector in another pool its mask arrives a round or more after the disparity, so
the disparities (and images) wait a few values for the mask of the same frame. A mask
whose stamp matches no disparity (a source that stamps on its own) is paired with the
newest disparity instead, with one warning.
"""

from __future__ import annotations

import numpy as np

import bvs
from bvs.errors import BVSError
from bvs.guide import Advice, Camera, advise
from bvs.guide.draw import draw_advice

from ._stamped import StampedValues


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
        self.disparities = StampedValues()
        self.images = StampedValues()
        self.mask: np.ndarray | None = None
        self.unpaired = 0       # frames advised on without a stamp match

    def setup(self) -> None:
        if not self.calibrationFile:
            raise BVSError(f"module {self.id!r} (Guide): option calibrationFile is empty; "
                           "give the rig's calibration file (e.g. data/sample/calib.yml)")
        camera = Camera.from_calibration(self.calibrationFile)
        self.camera = camera if self.imageScale in (0.0, 1.0) else camera.scaled(self.imageScale)
        self.log.info("camera f = %.1f px, B = %.3f m from %s", self.camera.focal_px,
                      self.camera.baseline_m, self.calibrationFile)

    def _pair(self):
        """``(stamp, disparity, mask)`` of the frame to advise on now, or None."""
        d = self.inDisparity.receive()
        if d is not None:
            self.disparities.add(self.inDisparity.stamp, d)
        mask = self.inMask.receive()
        if mask is not None:
            self.mask = mask
            paired = self.disparities.take(self.inMask.stamp)
            if paired is not None:
                return self.inMask.stamp, paired, mask
        if d is None or self.mask is None:
            return None
        if mask is None and not self.unpaired:
            return None     # this frame's mask is still on its way
        self.unpaired += 1
        if self.unpaired == 1:
            self.log.warning("%s: the inMask stamps match no inDisparity value; each "
                             "disparity is paired with the newest mask", self.id)
        self.disparities.take(self.inDisparity.stamp)
        return self.inDisparity.stamp, d, self.mask

    def _image(self, stamp: int, shape) -> np.ndarray | None:
        """The inImage value of ``stamp`` (else the newest one) if it has ``shape``."""
        image = self.images.take(stamp)
        if image is None and self.inImage.connected:
            image = self.inImage.peek()
        return image if image is not None and np.shape(image)[:2] == shape else None

    def execute(self):
        if self.inImage.connected:
            image = self.inImage.receive()
            if image is not None:
                self.images.add(self.inImage.stamp, image)
        frame = self._pair()
        if frame is None:
            return bvs.Status.NOINPUT
        stamp, d, mask = frame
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
        self.outAdvice.send(self.advice, stamp=stamp)
        if self.out1.active:
            image = self._image(stamp, np.shape(d))
            if image is None:
                image = np.clip(np.asarray(d), 0, None)
            self.out1.send(draw_advice(self.advice, self.camera, image), stamp=stamp)
        return bvs.Status.OK
