"""``ransac_plane``: one ground plane fitted by RANSAC to the 3D points (Se and Brady
2002).

S. Se, M. Brady, "Ground plane estimation, error analysis and applications", Robotics
and Autonomous Systems 39(2), 2002 (a stereo aid for the partially sighted, the approach
the thesis discusses in chapter 2). Every valid disparity is back-projected with the
camera (``Z = f·B/d``, ``X = (u - cx)·Z/f``, ``Y = (v - cy)·Z/f``); ``iterations``
random triples of a subsample of ``samples`` points propose planes, the one with most
points within ``inlier_distance`` metres wins and is refitted to its inliers by least
squares (smallest singular vector). Like the paper, which looks for the ground below a
roughly upright camera, only planes whose normal is within ``max_tilt`` of the image's
down direction (camera y) are hypotheses, so that a large wall is not taken for the
ground. The score of a pixel is its distance to that plane
in metres (invalid disparities: ``+inf``); pixels within ``threshold`` are accessible.
As in the paper, the ground is assumed to be the dominant plane, and points far away
carry the full depth error of ``Z = f·B/d``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..parameters import Param, ParamSet
from .registry import Detector, Output, register

__all__ = ["PARAMETERS", "fit_plane", "points"]

PARAMETERS = ParamSet("ransac_plane parameter", (
    Param("threshold", float, 0.2, "accessible within this distance of the plane, m",
          low=0.0),
    Param("inlier_distance", float, 0.05, "RANSAC inlier distance, m", low=0.0),
    Param("iterations", int, 200, "RANSAC hypotheses", low=1),
    Param("samples", int, 3000, "points the hypotheses are scored on", low=3),
    Param("max_depth", float, 20.0, "points deeper than this are left out of the fit, m",
          low=0.0),
    Param("max_tilt", float, float(np.pi / 4), "largest angle of the ground normal to the "
          "camera's y axis, rad", low=0.0),
    Param("seed", int, 0, "random seed (same seed, same plane)"),
))


def points(disparity: np.ndarray, camera: Any) -> tuple[np.ndarray, np.ndarray]:
    """3D points (camera frame, metres) of the valid disparities, ``(N, 3)``, and the
    mask of the pixels they come from."""
    d = np.asarray(disparity, dtype=np.float64)
    ok = np.isfinite(d) & (d > 0)
    v, u = np.nonzero(ok)
    z = camera.focal_px * camera.baseline_m / d[ok]
    x = (u - camera.cx) * z / camera.focal_px
    y = (v - camera.cy) * z / camera.focal_px
    return np.column_stack((x, y, z)), ok


def fit_plane(pts: np.ndarray, inlier_distance: float = 0.05, iterations: int = 200,
              rng: np.random.Generator | None = None, max_tilt: float = np.pi / 2
              ) -> tuple[np.ndarray, float]:
    """RANSAC plane ``n·X = c`` (unit ``n``) with a least-squares refit on the inliers;
    hypotheses with a normal more than ``max_tilt`` from the y axis are left out.

    Examples
    --------
    >>> g = np.random.default_rng(0)
    >>> p = np.column_stack((g.uniform(-2, 2, 500), np.full(500, 1.4), g.uniform(1, 9, 500)))
    >>> n, c = fit_plane(p)
    >>> np.round(np.abs(n), 3).tolist(), round(abs(c), 3)
    ([0.0, 1.0, 0.0], 1.4)
    """
    rng = rng or np.random.default_rng(0)
    if len(pts) < 3:
        return np.array([np.nan] * 3), float("nan")
    tri = pts[rng.integers(0, len(pts), size=(iterations, 3))]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    good = (norm > 1e-12) & (np.abs(n[:, 1]) >= np.cos(max_tilt) * norm)
    if not good.any():
        return np.array([np.nan] * 3), float("nan")
    n = n[good] / norm[good, None]
    c = np.einsum("ij,ij->i", n, tri[good, 0])
    counts = (np.abs(pts @ n.T - c) <= inlier_distance).sum(axis=0)
    best = int(np.argmax(counts))
    inl = pts[np.abs(pts @ n[best] - c[best]) <= inlier_distance]
    if len(inl) < 3:
        return n[best], float(c[best])
    centre = inl.mean(axis=0)
    normal = np.linalg.svd(inl - centre, full_matrices=False)[2][-1]
    return normal, float(normal @ centre)


def _score(disparity: np.ndarray, p: dict[str, Any], *, image=None, camera=None,
           state=None) -> Output:
    pts, ok = points(disparity, camera)
    score = np.full(ok.shape, np.inf)
    near = pts[pts[:, 2] <= p["max_depth"]]
    if len(near) < 3:
        return Output(pixels=score)
    rng = np.random.default_rng(p["seed"])
    sub = near[rng.choice(len(near), min(p["samples"], len(near)), replace=False)]
    n, c = fit_plane(sub, p["inlier_distance"], p["iterations"], rng, p["max_tilt"])
    if np.isfinite(c):
        score[ok] = np.abs(pts @ n - c)
    return Output(pixels=score, extra=(n, c))


RANSAC_PLANE = register(Detector(
    "ransac_plane", PARAMETERS, _score, "threshold", needs_camera=True,
    summary="RANSAC plane through the 3D points; score = distance to it in metres",
    reference="Se, Brady, Robotics and Autonomous Systems 2002"))
