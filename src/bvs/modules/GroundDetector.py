"""GroundDetector: the accessible section of a disparity map (thesis 4.1.3–4.1.4).

A thin adapter over :func:`bvs.ground.detect`; figure 4.1 connects it as
``ground(GroundDetector.GroundDetector).in(elas.outL)``. Its options ``blockSize``,
``maxDeviation``, ``maxDeviationDegrees`` and ``minValidFraction`` are derived from the
detector's one parameter declaration, :data:`bvs.ground.PARAMETERS`. ``method`` picks
any detector of :mod:`bvs.ground.registry` (default ``thesis``); the others' parameters
are the options ``<method><Param>`` (``refinedCell``, see :mod:`bvs.ground.method`).
Each round only the outputs that something reads (a connected input or a
:meth:`bvs.BVS.tap`, see ``Output.active``) are built; figure 4.1 reads ``out1`` alone.

The overlay of ``out1`` is drawn on the ``inImage`` value whose capture stamp equals the
disparity's (``Input.stamp``), never on another frame's image: the module keeps the last
few images by stamp, so the image may arrive rounds before its disparity (rectification
in another pool than ELAS, ``examples/ground_detection_threaded.conf``). Without a
matching image the overlay is drawn on the coloured disparity. Every output carries the
disparity's stamp.
"""

from __future__ import annotations

import numpy as np

import bvs
from bvs import ground
from bvs.ground import method as methods
from bvs.parameters import attach

from ._stamped import StampedValues


class GroundDetector(bvs.Module):
    """Accessible section by block gradients and an upward search (thesis chapter 4.1)."""

    inDisparity = bvs.Input(np.ndarray, name="in", doc="disparity map (float px, < 0 invalid)")
    inImage = bvs.Input(np.ndarray, doc="optional left image for the overlay")
    out1 = bvs.Output(np.ndarray, doc="BGR uint8 visualisation: section tinted, block grid")
    outMask = bvs.Output(np.ndarray, doc="accessible section, uint8 0/255 at image size")
    outScore = bvs.Output(np.ndarray, doc="critical threshold per pixel, float32 (inf: never)")
    outAngles = bvs.Output(np.ndarray, doc="block angles θ in [0, π], float64 (NaN: rejected)")

    method = bvs.Option(str, "thesis", "ground detector (bvs.ground.registry): thesis, "
                        "vdisparity, ransac_plane, normals, refined",
                        choices=ground.registry.names())
    calibration = bvs.Option(str, "", "calibration file, for detectors that need the camera")
    # blockSize, maxDeviation, maxDeviationDegrees, minValidFraction and the other
    # detectors' parameters (refinedCell, ...): attached below

    def setup(self) -> None:
        methods.check_method(self)
        self.images.clear()

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.result: ground.GroundResult | None = None
        self.images = StampedValues()   # inImage values waiting for their disparity
        self.unmatched = 0      # disparities drawn without their image (inImage connected)

    @property
    def threshold(self) -> float:
        """The threshold in use: ``maxDeviationDegrees`` when > 0, else ``maxDeviation``."""
        return ground.max_deviation(self.maxDeviation, self.maxDeviationDegrees)

    def overlay_image(self, stamp: int | None) -> np.ndarray | None:
        """The received ``inImage`` value of capture stamp ``stamp``, else None."""
        if not self.inImage.connected:
            return None
        image = self.images.take(stamp)
        if image is None:
            self.unmatched += 1
            if self.unmatched == 1:
                self.log.warning("%s: no inImage value with the disparity's capture stamp; "
                                 "out1 drawn on the coloured disparity", self.id)
        return image

    def execute(self):
        # images first: in a pipeline the image arrives before its disparity
        image = self.inImage.receive() if self.inImage.connected else None
        if image is not None:
            self.images.add(self.inImage.stamp, image)
        d = self.inDisparity.receive()
        if d is None:
            return bvs.Status.NOINPUT
        # every output carries the disparity's stamp (the pass-on rule would take the
        # newest received this round, which may be a later frame's image)
        stamp = self.inDisparity.stamp
        if self.method != "thesis":
            # some detectors read the image too: the same frame's, as for the overlay
            methods.execute_method(self, d, self.overlay_image(stamp), stamp)
            return bvs.Status.OK
        r = ground.detect(d, self.blockSize, self.threshold, self.minValidFraction)
        self.result = r
        # only the outputs something reads are built (figure 4.1 reads out1 alone)
        if self.outMask.active:
            self.outMask.send(r.mask.astype(np.uint8) * 255, stamp=stamp)
        if self.outScore.active:
            self.outScore.send(r.score.astype(np.float32, copy=False), stamp=stamp)
        if self.outAngles.active:
            self.outAngles.send(r.theta, stamp=stamp)  # the result is frozen: no copy
        if self.out1.active:
            self.out1.send(ground.render(r, d, self.overlay_image(stamp)), stamp=stamp)
        return bvs.Status.OK


attach(GroundDetector, {p.option_name: bvs.Option(p.type, p.default, p.doc, min=p.low, max=p.high)
                        for p in ground.PARAMETERS})
attach(GroundDetector, methods.method_options(bvs.Option))
