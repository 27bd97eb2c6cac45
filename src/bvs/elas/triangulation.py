"""Stages 6-7: Delaunay triangulation of the support points and a plane per triangle.

Geiger et al. 2010, sec. 3.2: the prior mean is "a piecewise linear function given by
interpolating the disparities using the Delaunay triangulation" of the support points.
Support points have integer positions, so the triangulation is this project's exact
integer radial sweep (:mod:`._tri_delaunay`, ~6x faster than OpenCV's
:class:`cv2.Subdiv2D` and ~10x faster than Qhull on the oracle pairs). Co-circular
points (common: the points lie on a 5-px grid) have several Delaunay triangulations;
reference/elas.md accepts any, and the sweep keeps a fixed one of the two diagonals
(docs/elas.md gives the rule and its parity). Positions that are not integers (not made
by the pipeline) go to ``Subdiv2D``, and a result of it that does not cover the points'
convex hull exactly to Qhull (:class:`scipy.spatial.Delaunay`).
"""

from __future__ import annotations

import cv2
import numba as nb
import numpy as np
from scipy.spatial import Delaunay

from . import _tri_delaunay

#: the virtual outer triangle of Subdiv2D lies this many point-set spans away, so that
#: the triangles along the convex hull are the Delaunay ones (10 or more suffice on the
#: oracle pairs; 1 loses hull slivers)
_OUTER = 50


def triangulate(points: np.ndarray, right: bool = False) -> np.ndarray:
    """Delaunay triangles of support points, as a (T, 3) int array of point indices.

    Parameters
    ----------
    points : (N, 3) array of (u, v, d) in left-image coordinates
    right : triangulate at the right-image positions ``(u - d, v)`` instead

    Of points at the same position (possible at the right-image positions) the first is
    used.

    Examples
    --------
    >>> pts = np.array([[0, 0, 1], [10, 0, 1], [0, 10, 1], [10, 10, 1]])
    >>> triangulate(pts).shape
    (2, 3)
    """
    tris = _sweep(points, right)
    if tris is not None:
        return tris
    xy = uv(points, right)
    if len(points) < 3 or np.linalg.matrix_rank(np.c_[xy, np.ones(len(xy))]) < 3:
        return np.zeros((0, 3), np.int64)
    tris = _subdiv(xy)
    if tris is None:
        return Delaunay(xy).simplices.astype(np.int64)
    return tris


def _sweep(points: np.ndarray, right: bool) -> np.ndarray | None:
    """The exact integer sweep of :mod:`._tri_delaunay`, or None where it does not apply
    (non-integer or far-spread positions, or a point it found inside the hull)."""
    if points.dtype.kind not in "iu" and not np.array_equal(points, np.rint(points)):
        return None
    x = points[:, 0].astype(np.int64)
    if right:
        x -= points[:, 2].astype(np.int64)
    return _tri_delaunay.delaunay(x, points[:, 1].astype(np.int64))


def _subdiv(xy: np.ndarray) -> np.ndarray | None:
    """Subdiv2D's triangles as point indices, or None unless they tile the convex hull."""
    lo = np.floor(xy.min(axis=0))
    span = float((xy.max(axis=0) - lo).max()) + 2.0
    x0, y0 = int(lo[0] - _OUTER * span), int(lo[1] - _OUTER * span)
    size = int((2 * _OUTER + 1) * span) + 4
    sub = cv2.Subdiv2D((x0, y0, size, size))
    sub.insert(xy.astype(np.float32))
    corners = sub.getTriangleList().reshape(-1, 3, 2).astype(np.float64)
    # integer positions (support points are pixels): map each corner back to its point
    keys = _key(xy)
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    pos = np.clip(np.searchsorted(sorted_keys, _key(corners)), 0, len(keys) - 1)
    if not (sorted_keys[pos] == _key(corners)).all():
        return None
    tris = order[pos].astype(np.int64)
    a = xy[tris]
    area2 = ((a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1])
             - (a[:, 2, 0] - a[:, 0, 0]) * (a[:, 1, 1] - a[:, 0, 1]))
    hull = cv2.convexHull(xy.astype(np.float32))
    if abs(np.abs(area2).sum() / 2 - cv2.contourArea(hull)) > 1e-6 * max(1.0, span) ** 2:
        return None
    return tris


def _key(xy: np.ndarray) -> np.ndarray:
    r = np.rint(xy).astype(np.int64)
    return (r[..., 0] + (1 << 20)) * (1 << 21) + r[..., 1] + (1 << 20)


def uv(points: np.ndarray, right: bool = False) -> np.ndarray:
    """The (N, 2) float positions of support points in the left or right image."""
    xy = points[:, :2].astype(np.float64)
    if right:
        xy[:, 0] -= points[:, 2]
    return xy


@nb.njit(nogil=True, cache=True)
def _planes(xy, d, tris, out):
    for t in range(tris.shape[0]):
        i, j, k = tris[t, 0], tris[t, 1], tris[t, 2]
        u0, v0, u1, v1, u2, v2 = xy[i, 0], xy[i, 1], xy[j, 0], xy[j, 1], xy[k, 0], xy[k, 1]
        d0, d1, d2 = d[i], d[j], d[k]
        det = u0 * (v1 - v2) - v0 * (u1 - u2) + (u1 * v2 - u2 * v1)
        if abs(det) <= 1e-9:
            # a degenerate (zero-area) triangle covers no pixel: a flat plane, not an error
            out[t, 0] = 0.0
            out[t, 1] = 0.0
            out[t, 2] = (d0 + d1 + d2) / 3.0
            continue
        # Cramer's rule on [u v 1] (a b c)^T = d
        out[t, 0] = (d0 * (v1 - v2) - v0 * (d1 - d2) + (d1 * v2 - d2 * v1)) / det
        out[t, 1] = (u0 * (d1 - d2) - d0 * (u1 - u2) + (u1 * d2 - u2 * d1)) / det
        out[t, 2] = (u0 * (v1 * d2 - v2 * d1) - v0 * (u1 * d2 - u2 * d1)
                     + d0 * (u1 * v2 - u2 * v1)) / det


def planes(points: np.ndarray, triangles: np.ndarray, right: bool = False) -> np.ndarray:
    """Plane ``d = a*u + b*v + c`` through each triangle's three support points.

    Returns a (T, 3) float64 array of (a, b, c), in the coordinates of the image the
    triangles were made in.

    Examples
    --------
    >>> pts = np.array([[0, 0, 5], [10, 0, 15], [0, 10, 5]])
    >>> planes(pts, np.array([[0, 1, 2]])).round(6).tolist()
    [[1.0, 0.0, 5.0]]
    """
    out = np.zeros((len(triangles), 3), np.float64)
    if len(triangles):
        _planes(uv(points, right), points[:, 2].astype(np.float64),
                np.ascontiguousarray(triangles, np.int64), out)
    return out
