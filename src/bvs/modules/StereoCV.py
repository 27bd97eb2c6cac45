"""StereoCV: OpenCV stereo matchers, switchable at runtime (thesis 3.4.3).

A thin adapter over :func:`bvs.stereo.make_matcher`; the algorithms and their
parameters are those of the stereo registry (:mod:`bvs.stereo.registry`).
``set stereo.algorithm=sgbm`` (or any parameter) in the shell rebuilds the matcher
before the next round. The first pair after each change is checked against the search
range: a ``numDisparities`` below the pair's estimated largest disparity is warned
(:func:`bvs.stereo.search.search_range_warning`). The CUDA
matchers (``cuda_bm``, ``cuda_bp``, ``cuda_csbp``) need an OpenCV build with CUDA and a
device; otherwise selecting them logs a clear error and the previous matcher stays.
"""

from __future__ import annotations

import numpy as np

import bvs
from bvs.errors import BVSError
from bvs.parameters import attach
from bvs.stereo import PARAMETERS, cuda_available, make_matcher, receive_pair, registry
from bvs.stereo.search import search_range_warning


class StereoCV(bvs.Module):
    """Disparity of rectified stereo pairs with OpenCV (float32 px, invalid = -10)."""

    inL = bvs.Input(np.ndarray, doc="left rectified image (grey or BGR)")
    inR = bvs.Input(np.ndarray, doc="right rectified image")
    outL = bvs.Output(np.ndarray, doc="left disparity, float32 px, invalid -10")
    outR = bvs.Output(np.ndarray, doc="right disparity (computed only when connected)")

    algorithm = bvs.Option(str, "sgbm3way", ", ".join(registry.opencv_names()),
                           choices=registry.opencv_names())
    # the matcher parameters (minDisparity, numDisparities, blockSize, ...) are attached
    # below from bvs.stereo.PARAMETERS, the declaration --set sgbm.NAME=VALUE reads too

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.matcher = None
        self._dirty = True
        self._range_checked = False

    def _build(self):
        params = {p.name: getattr(self, p.name) for p in PARAMETERS}
        return make_matcher(self.algorithm, **params)

    def setup(self) -> None:
        if self.algorithm.startswith("cuda") and not cuda_available():
            raise BVSError(f"module {self.id!r}: algorithm {self.algorithm!r} needs OpenCV "
                           "with CUDA and a CUDA device (cv2.cuda.getCudaEnabledDeviceCount() "
                           "is 0); choose bm, sgbm, sgbm3way or hh")
        self.matcher = self._build()
        self._dirty = False

    def on_option_changed(self, name: str, old, new) -> None:
        self._dirty = True
        self._range_checked = False

    def _check_range(self, left: np.ndarray, right: np.ndarray) -> None:
        """Warn once (per setting) when numDisparities stops short of the pair's range."""
        self._range_checked = True
        p = self.matcher.params
        warning = search_range_warning(left, right, int(p["minDisparity"]),
                                       int(p["numDisparities"]), self.id)
        if warning:
            self.log.warning("%s", warning)

    def execute(self) -> bvs.Status:
        pair = receive_pair(self.inL, self.inR)
        if pair is None:
            return bvs.Status.NOINPUT
        left, right = pair
        if self._dirty or self.matcher is None:
            try:
                self.matcher = self._build()
                self.log.info("matcher: %s", self.algorithm)
            except BVSError as e:
                if self.matcher is None:
                    raise
                self.log.error("%s; keeping %s", e, self.matcher.algorithm)
            self._dirty = False
        if not self._range_checked:
            self._check_range(left, right)
        self.outL.send(self.matcher(left, right))
        if self.outR.active:
            r = self.matcher(np.ascontiguousarray(right[:, ::-1]),
                             np.ascontiguousarray(left[:, ::-1]))
            self.outR.send(np.ascontiguousarray(r[:, ::-1]))
        return bvs.Status.OK


attach(StereoCV, {p.name: bvs.Option(p.type, p.default, p.doc, min=p.low, max=p.high)
                  for p in PARAMETERS})
