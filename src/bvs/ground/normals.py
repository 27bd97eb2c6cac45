"""``normals``: per-pixel surface normals from disparity gradients and their angle to the
ground normal (in the spirit of 3F2N, Fan et al. 2021).

R. Fan, H. Wang, B. Xue, H. Huang, Y. Wang, M. Liu, I. Pitas, "Three-Filters-to-Normal:
An Accurate and Ultrafast Surface Normal Estimator", IEEE Robotics and Automation Letters
6(3), 2021. 3F2N gets ``n_x, n_y`` from the image gradients of the inverse depth and
``n_z`` from the neighbouring 3D points. With ``d = f·B/Z`` the inverse depth is the
disparity up to a constant, and for a plane ``n·X = c`` the component ``n_z`` follows in
closed form from the same gradients:

    n ∝ (∂d/∂u, ∂d/∂v, (d - (u - cx)·∂d/∂u - (v - cy)·∂d/∂v) / f),

exact on planes. The gradients are central differences of the disparity smoothed by a
``window``-pixel box filter over the valid pixels only (a normalised convolution). The
ground normal is the normalised median normal of the bottom ``ground_rows`` fraction of
the image (where the thesis, too, assumes the ground); the score of a pixel is the angle
between its normal and the ground normal in radians (invalid disparities: ``+inf``), and
pixels within ``threshold`` are accessible.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from ..parameters import Param, ParamSet
from .registry import Detector, Output, register

__all__ = ["PARAMETERS", "ground_normal", "surface_normals"]

PARAMETERS = ParamSet("normals parameter", (
    Param("threshold", float, 1.0, "accessible within this angle of the ground "
          "normal, rad", low=0.0),
    Param("window", int, 9, "box filter edge before the gradients, px (1: none)", low=1),
    Param("ground_rows", float, 0.1, "bottom fraction of the image the ground normal is "
          "taken from", low=0.0, high=1.0),
))


def surface_normals(disparity: np.ndarray, camera: Any, window: int = 9
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals ``(H, W, 3)`` (camera frame, y down) and the valid mask.

    Examples
    --------
    >>> from bvs.guide import Camera
    >>> y = np.mgrid[0:40, 0:50][0].astype(np.float32)
    >>> n, ok = surface_normals(0.5 * (y - 19.5), Camera(100.0, 0.1, 24.5, 19.5), 3)
    >>> np.round(n[30, 25], 3).tolist()        # level camera: the ground normal is +y
    [0.0, 1.0, 0.0]
    """
    d = np.asarray(disparity, dtype=np.float32)
    ok = np.isfinite(d) & (d >= 0)
    if window > 1:
        k = (int(window), int(window))
        num = cv2.boxFilter(np.where(ok, d, 0).astype(np.float32), -1, k, normalize=False,
                            borderType=cv2.BORDER_REPLICATE)
        den = cv2.boxFilter(ok.astype(np.float32), -1, k, normalize=False,
                            borderType=cv2.BORDER_REPLICATE)
        ds = num / np.maximum(den, 1e-6)
    else:
        ds = np.where(ok, d, 0).astype(np.float32)
    gv, gu = np.gradient(ds)
    h, w = d.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    nz = (ds - (u - camera.cx) * gu - (v - camera.cy) * gv) / camera.focal_px
    n = np.stack((gu, gv, nz), axis=-1)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    return n / np.maximum(norm, 1e-12), ok


def ground_normal(normals: np.ndarray, ok: np.ndarray, ground_rows: float = 0.1
                  ) -> np.ndarray:
    """Normalised median normal of the valid pixels of the bottom ``ground_rows`` of the
    image (NaN when none is valid)."""
    h = normals.shape[0]
    r0 = h - max(1, int(round(ground_rows * h)))
    sel = normals[r0:][ok[r0:]]
    if not len(sel):
        return np.full(3, np.nan)
    g = np.median(sel, axis=0)
    return g / max(float(np.linalg.norm(g)), 1e-12)


def _score(disparity: np.ndarray, p: dict[str, Any], *, image=None, camera=None,
           state=None) -> Output:
    n, ok = surface_normals(disparity, camera, p["window"])
    g = ground_normal(n, ok, p["ground_rows"])
    cos = np.clip(n @ g.astype(n.dtype), -1.0, 1.0)
    score = np.where(ok & np.isfinite(cos), np.arccos(cos), np.inf).astype(np.float64)
    return Output(pixels=score, extra=g)


NORMALS = register(Detector(
    "normals", PARAMETERS, _score, "threshold", needs_camera=True,
    summary="per-pixel normals from disparity gradients; score = angle to the ground "
    "normal (3F2N-like)",
    reference="Fan et al., IEEE RA-L 2021 (3F2N)"))
