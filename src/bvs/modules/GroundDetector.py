"""GroundDetector: the accessible section of a disparity map (thesis 4.1.3–4.1.4).

A thin adapter over :func:`bvs.ground.detect`; figure 4.1 connects it as
``ground(GroundDetector.GroundDetector).in(elas.outL)``.
"""

from __future__ import annotations

import math

import numpy as np

import bvs
from bvs import ground


class GroundDetector(bvs.Module):
    """Accessible section by block gradients and an upward search (thesis chapter 4.1)."""

    inDisparity = bvs.Input(np.ndarray, name="in", doc="disparity map (float px, < 0 invalid)")
    inImage = bvs.Input(np.ndarray, doc="optional left image for the overlay")
    out1 = bvs.Output(np.ndarray, doc="BGR uint8 visualisation: section tinted, block grid")
    outMask = bvs.Output(np.ndarray, doc="accessible section, uint8 0/255 at image size")
    outScore = bvs.Output(np.ndarray, doc="critical threshold per pixel, float32 (inf: never)")
    outAngles = bvs.Output(np.ndarray, doc="block angles θ in [0, π], float64 (NaN: rejected)")

    blockSize = bvs.Option(int, ground.DEFAULT_BLOCK_SIZE, "block edge in pixels")
    maxDeviation = bvs.Option(float, float(ground.DEFAULT_MAX_DEVIATION),
                              "allowed deviation of θ from π/2, radians")
    maxDeviationDegrees = bvs.Option(float, 0.0, "the same in degrees; used when > 0")
    minValidFraction = bvs.Option(float, ground.DEFAULT_MIN_VALID_FRACTION,
                                  "blocks with fewer valid disparities are obstacles")

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.result: ground.GroundResult | None = None

    @property
    def threshold(self) -> float:
        """The threshold in use: ``maxDeviationDegrees`` when > 0, else ``maxDeviation``."""
        if self.maxDeviationDegrees > 0:
            return math.radians(self.maxDeviationDegrees)
        return float(self.maxDeviation)

    def execute(self):
        d = self.inDisparity.receive()
        if d is None:
            return bvs.Status.NOINPUT
        r = ground.detect(d, self.blockSize, self.threshold, self.minValidFraction)
        self.result = r
        # mask, score and angles are cheap (< 1 ms at 1028x768); the picture only on demand
        self.outMask.send(r.mask.astype(np.uint8) * 255)
        self.outScore.send(r.score.astype(np.float32, copy=False))
        self.outAngles.send(r.theta)  # the result is frozen: no copy needed
        if self.out1.active:
            image = self.inImage.peek() if self.inImage.connected else None
            self.out1.send(ground.render(r, d, image))
        return bvs.Status.OK
