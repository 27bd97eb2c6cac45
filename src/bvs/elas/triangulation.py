"""Stages 6-7: Delaunay triangulation of the support points and a plane per triangle.

Geiger et al. 2010, sec. 3.2: the prior mean is "a piecewise linear function given by
interpolating the disparities using the Delaunay triangulation" of the support points.
The triangulation uses Qhull through :class:`scipy.spatial.Delaunay`; on co-circular
support points it may split a quadrilateral differently from the reference (Triangle).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay


def triangulate(points: np.ndarray, right: bool = False) -> np.ndarray:
    """Delaunay triangles of support points, as a (T, 3) int array of point indices.

    Parameters
    ----------
    points : (N, 3) array of (u, v, d) in left-image coordinates
    right : triangulate at the right-image positions ``(u - d, v)`` instead

    Examples
    --------
    >>> pts = np.array([[0, 0, 1], [10, 0, 1], [0, 10, 1], [10, 10, 1]])
    >>> triangulate(pts).shape
    (2, 3)
    """
    xy = uv(points, right)
    if len(points) < 3 or np.linalg.matrix_rank(np.c_[xy, np.ones(len(xy))]) < 3:
        return np.zeros((0, 3), np.int64)
    return Delaunay(xy).simplices.astype(np.int64)


def uv(points: np.ndarray, right: bool = False) -> np.ndarray:
    """The (N, 2) float positions of support points in the left or right image."""
    xy = points[:, :2].astype(np.float64)
    if right:
        xy[:, 0] -= points[:, 2]
    return xy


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
    if len(triangles) == 0:
        return np.zeros((0, 3))
    xy = uv(points, right)
    a = np.concatenate([xy[triangles], np.ones(triangles.shape + (1,))], axis=2)
    d = points[:, 2].astype(np.float64)[triangles]
    # a degenerate (zero-area) triangle covers no pixel; give it a flat plane, not an error
    ok = np.abs(np.linalg.det(a)) > 1e-9
    out = np.zeros(triangles.shape, np.float64)
    out[~ok, 2] = d[~ok].mean(axis=1)
    if ok.any():
        out[ok] = np.linalg.solve(a[ok], d[ok][..., None])[..., 0]
    return out
