"""StereoCV: OpenCV stereo matchers, switchable at runtime (thesis 3.4.3).

A thin adapter over :func:`bvs.stereo.make_matcher`. ``set stereo.algorithm=sgbm`` (or
any parameter) in the shell rebuilds the matcher before the next round. The CUDA
matchers (``cuda_bm``, ``cuda_bp``, ``cuda_csbp``) need an OpenCV build with CUDA and a
device; otherwise selecting them logs a clear error and the previous matcher stays.
"""

from __future__ import annotations

import numpy as np

import bvs
from bvs.errors import BVSError
from bvs.stereo import ALGORITHMS, DEFAULTS, cuda_available, make_matcher, receive_pair

_PARAMS = ("minDisparity", "numDisparities", "blockSize", "P1", "P2", "disp12MaxDiff",
           "preFilterCap", "uniquenessRatio", "speckleWindowSize", "speckleRange",
           "textureThreshold", "preFilterSize", "iterations", "levels")


class StereoCV(bvs.Module):
    """Disparity of rectified stereo pairs with OpenCV (float32 px, invalid = -10)."""

    inL = bvs.Input(np.ndarray, doc="left rectified image (grey or BGR)")
    inR = bvs.Input(np.ndarray, doc="right rectified image")
    outL = bvs.Output(np.ndarray, doc="left disparity, float32 px, invalid -10")
    outR = bvs.Output(np.ndarray, doc="right disparity (computed only when connected)")

    algorithm = bvs.Option(str, "sgbm3way", "bm, sgbm, sgbm3way, hh, hh4, cuda_bm, cuda_bp, "
                           "cuda_csbp", choices=ALGORITHMS)
    minDisparity = bvs.Option(int, DEFAULTS["minDisparity"], "smallest disparity searched")
    numDisparities = bvs.Option(int, DEFAULTS["numDisparities"], "disparity range, a multiple "
                                "of 16")
    blockSize = bvs.Option(int, DEFAULTS["blockSize"], "odd matching window edge (bm: >= 5)")
    P1 = bvs.Option(int, DEFAULTS["P1"], "SGBM small-change penalty (0: 8*channels*block^2)")
    P2 = bvs.Option(int, DEFAULTS["P2"], "SGBM large-change penalty (0: 32*channels*block^2)")
    disp12MaxDiff = bvs.Option(int, DEFAULTS["disp12MaxDiff"], "left-right check tolerance "
                               "(px; < 0 off)")
    preFilterCap = bvs.Option(int, DEFAULTS["preFilterCap"], "clip of the prefiltered image")
    uniquenessRatio = bvs.Option(int, DEFAULTS["uniquenessRatio"], "margin in % the best cost "
                                 "must win by")
    speckleWindowSize = bvs.Option(int, DEFAULTS["speckleWindowSize"], "max speckle area "
                                   "removed (0: off)")
    speckleRange = bvs.Option(int, DEFAULTS["speckleRange"], "disparity variation within a "
                              "speckle")
    textureThreshold = bvs.Option(int, DEFAULTS["textureThreshold"], "bm: minimum texture")
    preFilterSize = bvs.Option(int, DEFAULTS["preFilterSize"], "bm: prefilter window")
    iterations = bvs.Option(int, DEFAULTS["iterations"], "cuda_bp/cuda_csbp: iterations")
    levels = bvs.Option(int, DEFAULTS["levels"], "cuda_bp/cuda_csbp: pyramid levels")

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.matcher = None
        self._dirty = True

    def _build(self):
        params = {k: getattr(self, k) for k in _PARAMS}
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
        self.outL.send(self.matcher(left, right))
        if self.outR.active:
            r = self.matcher(np.ascontiguousarray(right[:, ::-1]),
                             np.ascontiguousarray(left[:, ::-1]))
            self.outR.send(np.ascontiguousarray(r[:, ::-1]))
        return bvs.Status.OK
