"""OpenCV stereo matchers behind one interface (thesis section 3.4.3).

Every matcher returns the disparity of the LEFT image as float32 pixels, with
invalid pixels set to :data:`INVALID` (-10), the same convention as StereoELAS.
OpenCV's block matcher and SGBM return fixed-point int16 disparities scaled by 16
(``cv2.StereoMatcher_DISP_SCALE``) with invalid = ``(minDisparity - 1) * 16``; they are
converted here.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ..errors import BVSError
from ..suggest import did_you_mean
from .params import ALGORITHMS, CPU_ALGORITHMS, CUDA_ALGORITHMS, PARAMETERS

__all__ = [
    "ALGORITHMS", "CPU_ALGORITHMS", "CUDA_ALGORITHMS", "DEFAULTS", "INVALID", "PARAMETERS",
    "Matcher", "cuda_available", "make_matcher", "match", "match_pair", "to_gray",
]

INVALID = -10.0
_SGBM_MODES = {
    "sgbm": cv2.StereoSGBM_MODE_SGBM,
    "sgbm3way": cv2.StereoSGBM_MODE_SGBM_3WAY,
    "hh": cv2.StereoSGBM_MODE_HH,
    "hh4": cv2.StereoSGBM_MODE_HH4,
}

#: Default parameters by name, derived from :data:`PARAMETERS`.
DEFAULTS: dict[str, Any] = PARAMETERS.defaults()


def cuda_available() -> bool:
    """True when this OpenCV build sees at least one CUDA device."""
    try:
        return cv2.cuda.getCudaEnabledDeviceCount() > 0
    except (AttributeError, cv2.error):
        return False


def to_gray(img: np.ndarray, what: str = "image") -> np.ndarray:
    """Return a 2-D uint8 image from a grey, BGR or BGRA one.

    16-bit images keep their top 8 bits, floats in [0, 1] are scaled by 255, other
    values are clipped to [0, 255]. ``what`` names the image in the error raised for
    any other shape.
    """
    img = np.asarray(img)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    elif img.ndim == 3 and img.shape[2] in (3, 4):
        code = cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        img = cv2.cvtColor(img, code)
    elif img.ndim != 2:
        raise BVSError(f"{what}: expected a grey or colour image, got shape {img.shape}")
    if img.dtype != np.uint8:
        if img.dtype == np.uint16:
            img = (img >> 8).astype(np.uint8)
        elif np.issubdtype(img.dtype, np.floating) and img.size and float(img.max()) <= 1.0:
            img = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
        else:
            img = np.clip(img, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


def _to8(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


@dataclass
class Matcher:
    """A configured matcher; call it with ``(left, right)`` to get the left disparity."""

    algorithm: str
    params: dict[str, Any]
    _impl: Any = None

    def __post_init__(self) -> None:
        a = self.algorithm = self.algorithm.lower()
        if a not in ALGORITHMS:
            raise BVSError(f"unknown stereo algorithm '{self.algorithm}' "
                           f"(choose from {', '.join(ALGORITHMS)})")
        unknown = sorted(set(self.params) - set(DEFAULTS))
        if unknown:
            hint = did_you_mean(unknown[0], DEFAULTS) if len(unknown) == 1 else ""
            raise BVSError(f"unknown stereo parameter(s) {', '.join(unknown)}{hint} "
                           f"(known: {', '.join(DEFAULTS)})")
        for name, value in self.params.items():  # typed values only: text is parsed upstream
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise BVSError(f"stereo parameter {name} must be an int, got {value!r} "
                               f"({type(value).__name__})")
        p = {**DEFAULTS, **self.params}
        nd = int(p["numDisparities"])
        if nd <= 0 or nd % 16:
            raise BVSError(f"numDisparities must be a positive multiple of 16, not {nd}")
        bs = int(p["blockSize"])
        if bs < 1 or bs % 2 == 0:
            raise BVSError(f"blockSize must be odd and positive, not {bs}")
        if a == "bm" and bs < 5:
            raise BVSError(f"blockSize must be >= 5 for bm, not {bs}")
        self.params = p
        if a in CUDA_ALGORITHMS and not cuda_available():
            raise BVSError(f"stereo algorithm '{a}' needs OpenCV with CUDA and a CUDA device, "
                           "but cv2.cuda.getCudaEnabledDeviceCount() is 0; use bm, sgbm, "
                           "sgbm3way or hh")
        self._impl = self._build()

    def _build(self) -> Any:
        a, p = self.algorithm, self.params
        nd, bs = int(p["numDisparities"]), int(p["blockSize"])
        if a == "bm":
            m = cv2.StereoBM_create(numDisparities=nd, blockSize=bs)
            m.setMinDisparity(int(p["minDisparity"]))
            m.setPreFilterCap(max(1, min(63, int(p["preFilterCap"]))))
            m.setPreFilterSize(int(p["preFilterSize"]))
            m.setTextureThreshold(int(p["textureThreshold"]))
            m.setUniquenessRatio(int(p["uniquenessRatio"]))
            m.setSpeckleWindowSize(int(p["speckleWindowSize"]))
            m.setSpeckleRange(int(p["speckleRange"]))
            m.setDisp12MaxDiff(int(p["disp12MaxDiff"]))
            return m
        if a in _SGBM_MODES:
            return cv2.StereoSGBM_create(
                minDisparity=int(p["minDisparity"]), numDisparities=nd, blockSize=bs,
                P1=int(p["P1"]), P2=int(p["P2"]), disp12MaxDiff=int(p["disp12MaxDiff"]),
                preFilterCap=int(p["preFilterCap"]), uniquenessRatio=int(p["uniquenessRatio"]),
                speckleWindowSize=int(p["speckleWindowSize"]),
                speckleRange=int(p["speckleRange"]), mode=_SGBM_MODES[a])
        if a == "cuda_bm":  # pragma: no cover - needs a CUDA build
            return cv2.cuda.createStereoBM(nd, bs)
        if a == "cuda_bp":  # pragma: no cover
            return cv2.cuda.createStereoBeliefPropagation(nd, int(p["iterations"]),
                                                          int(p["levels"]))
        return cv2.cuda.createStereoConstantSpaceBP(  # pragma: no cover
            nd, int(p["iterations"]), int(p["levels"]))

    def __call__(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        if left.shape[:2] != right.shape[:2]:
            raise BVSError(f"stereo images differ in size: {left.shape[:2]} vs {right.shape[:2]}")
        a, p = self.algorithm, self.params
        if a in _SGBM_MODES:
            L, R = _to8(left), _to8(right)
            if L.ndim != R.ndim:
                L, R = to_gray(L), to_gray(R)
            cn = 1 if L.ndim == 2 else L.shape[2]
            bs = int(p["blockSize"])
            if int(p["P1"]) <= 0 or int(p["P2"]) <= 0:
                self._impl.setP1(int(p["P1"]) if int(p["P1"]) > 0 else 8 * cn * bs * bs)
                self._impl.setP2(int(p["P2"]) if int(p["P2"]) > 0 else 32 * cn * bs * bs)
            raw = self._impl.compute(L, R)
        elif a == "bm":
            raw = self._impl.compute(to_gray(left), to_gray(right))
        else:  # pragma: no cover - CUDA
            gl, gr = cv2.cuda_GpuMat(), cv2.cuda_GpuMat()
            gl.upload(to_gray(left))
            gr.upload(to_gray(right))
            d = self._impl.compute(gl, gr).download().astype(np.float32)
            d[d <= 0] = INVALID
            return d
        d = raw.astype(np.float32) / float(cv2.StereoMatcher_DISP_SCALE)
        d[raw < int(p["minDisparity"]) * cv2.StereoMatcher_DISP_SCALE] = INVALID
        return d


def make_matcher(algorithm: str = "sgbm3way", **params: Any) -> Matcher:
    """Build a reusable :class:`Matcher` (raises ``BVSError`` for bad names or values)."""
    return Matcher(algorithm, dict(params))


def match(left: np.ndarray, right: np.ndarray, algorithm: str = "sgbm3way",
          **params: Any) -> np.ndarray:
    """Disparity of the left image of a rectified pair with an OpenCV matcher.

    Parameters
    ----------
    left, right : ndarray
        Rectified images, grey or BGR, same size (colour is converted to grey for ``bm``
        and the CUDA matchers; SGBM uses all channels).
    algorithm : {"bm", "sgbm", "sgbm3way", "hh", "hh4", "cuda_bm", "cuda_bp", "cuda_csbp"}
        ``cv2.StereoBM`` [Konolige 1997], ``cv2.StereoSGBM`` (semi-global matching,
        Hirschmüller 2008) in 5-path, 3-way, full 8-path (HH) or 4-path mode, or the
        CUDA matchers when available.
    **params
        ``minDisparity``, ``numDisparities`` (multiple of 16), ``blockSize`` (odd),
        ``P1``, ``P2`` (0 = 8·cn·bs² / 32·cn·bs²), ``disp12MaxDiff``, ``preFilterCap``,
        ``uniquenessRatio``, ``speckleWindowSize``, ``speckleRange``,
        ``textureThreshold``/``preFilterSize`` (bm), ``iterations``/``levels`` (CUDA BP).

    Returns
    -------
    ndarray
        float32 ``(h, w)`` disparity in pixels; invalid pixels are -10.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> right = (rng.random((40, 120)) * 255).astype(np.uint8)
    >>> left = np.roll(right, 8, axis=1)          # true disparity 8
    >>> d = match(left, right, "sgbm3way", numDisparities=16, blockSize=5)
    >>> float(np.median(d[5:-5, 30:-5]))
    8.0
    """
    return make_matcher(algorithm, **params)(left, right)


def match_pair(left: np.ndarray, right: np.ndarray, algorithm: str = "sgbm3way",
               **params: Any) -> tuple[np.ndarray, np.ndarray]:
    """Left and right disparity maps; the right one by matching the mirrored pair."""
    m = make_matcher(algorithm, **params)
    dl = m(left, right)
    dr = m(np.ascontiguousarray(right[:, ::-1]), np.ascontiguousarray(left[:, ::-1]))
    return dl, np.ascontiguousarray(dr[:, ::-1])
