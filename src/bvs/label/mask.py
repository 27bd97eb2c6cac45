"""Label masks from polygons: rasterisation and the bottom-border rule.

A label is a list of polygons, each ``{"mode": "include" | "exclude", "points": [[x, y], ...]}``
in image pixel coordinates (``x`` = column, ``y`` = row, pixel centres at integers).
The label mask is computed in two steps:

1. :func:`rasterize_polygons`: the union of the include polygons minus the union of the
   exclude polygons, each filled with ``cv2.fillPoly`` at image resolution.
2. :func:`connected_to_bottom`: only the 4-connected components of that mask that touch the
   bottom image row are kept (thesis section 4.2.2: "A valid accessible section has to be
   connected to the bottom frame boundary", and regions cut off by obstacles "are not
   directly accessible [...] and should thus not be labeled").

:func:`label_mask` composes the two; the labelling server saves exactly its result.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import cv2
import numpy as np

from ..errors import BVSError

MODES = ("include", "exclude")

#: Most vertices accepted in one polygon (guards the server against absurd requests).
MAX_POINTS = 10000


class LabelError(BVSError):
    """A polygon label is malformed (bad mode, too few vertices, non-finite coordinates)."""


def normalize_polygons(polygons: Any) -> list[dict[str, Any]]:
    """Validate a polygon list and return it in canonical form.

    Parameters
    ----------
    polygons : list of dict
        Each item has ``"mode"`` (``"include"`` or ``"exclude"``, default ``"include"``) and
        ``"points"``, at least 3 ``[x, y]`` pairs of finite numbers.

    Returns
    -------
    list of dict
        ``[{"mode": str, "points": [[float, float], ...]}, ...]``.

    Raises
    ------
    LabelError
        With a message naming the offending polygon index.

    Examples
    --------
    >>> normalize_polygons([{"points": [[0, 0], [4, 0], [4, 3]]}])
    [{'mode': 'include', 'points': [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]]}]
    """
    if not isinstance(polygons, list):
        raise LabelError("'polygons' must be a list")
    out = []
    for i, poly in enumerate(polygons):
        if not isinstance(poly, Mapping):
            raise LabelError(f"polygon {i}: must be an object with 'mode' and 'points'")
        mode = poly.get("mode", "include")
        if mode not in MODES:
            raise LabelError(f"polygon {i}: mode must be 'include' or 'exclude', not {mode!r}")
        pts = poly.get("points")
        if not isinstance(pts, list) or len(pts) < 3:
            raise LabelError(f"polygon {i}: 'points' must be a list of at least 3 [x, y] pairs")
        if len(pts) > MAX_POINTS:
            raise LabelError(f"polygon {i}: more than {MAX_POINTS} points")
        clean = []
        for j, p in enumerate(pts):
            if (not isinstance(p, (list, tuple)) or len(p) != 2
                    or not all(isinstance(c, (int, float)) and not isinstance(c, bool)
                               for c in p)
                    or not all(np.isfinite(c) for c in p)):
                raise LabelError(f"polygon {i}, point {j}: must be [x, y] with finite numbers")
            clean.append([float(p[0]), float(p[1])])
        out.append({"mode": mode, "points": clean})
    return out


def _vertices(points: Sequence[Sequence[float]], shape: tuple[int, int]) -> np.ndarray:
    h, w = shape
    v = np.rint(np.asarray(points, dtype=np.float64))
    v[:, 0] = np.clip(v[:, 0], 0, w - 1)
    v[:, 1] = np.clip(v[:, 1], 0, h - 1)
    return v.astype(np.int32).reshape(-1, 1, 2)


def rasterize_polygons(shape: tuple[int, int],
                       polygons: Iterable[Mapping[str, Any]]) -> np.ndarray:
    """Fill include polygons and cut out exclude polygons.

    Each vertex ``(x, y)`` is rounded to the nearest integer pixel (``numpy.rint``, ties to
    even) and clipped to the image, ``0 <= x < W``, ``0 <= y < H``. Each polygon is filled
    separately with ``cv2.fillPoly(..., lineType=cv2.LINE_8)`` (no sub-pixel shift); a filled
    polygon includes its boundary pixels. The result is

        ``mask = (OR of include fills) AND NOT (OR of exclude fills)``,

    so the order of the polygons does not matter.

    Parameters
    ----------
    shape : (H, W)
        Image size in pixels.
    polygons : iterable of dict
        As accepted by :func:`normalize_polygons`.

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``(H, W)`` with values 0 and 255.

    Examples
    --------
    >>> m = rasterize_polygons((4, 6), [{"mode": "include",
    ...                                  "points": [[1, 1], [4, 1], [4, 3], [1, 3]]}])
    >>> (m // 255).tolist()
    [[0, 0, 0, 0, 0, 0], [0, 1, 1, 1, 1, 0], [0, 1, 1, 1, 1, 0], [0, 1, 1, 1, 1, 0]]
    """
    h, w = int(shape[0]), int(shape[1])
    inc = np.zeros((h, w), np.uint8)
    exc = np.zeros((h, w), np.uint8)
    for poly in normalize_polygons(list(polygons)):
        target = inc if poly["mode"] == "include" else exc
        cv2.fillPoly(target, [_vertices(poly["points"], (h, w))], 255, lineType=cv2.LINE_8)
    return np.where((inc > 0) & (exc == 0), 255, 0).astype(np.uint8)


def connected_to_bottom(mask: np.ndarray) -> np.ndarray:
    """Keep the parts of a mask that are 4-connected to the bottom image row.

    A pixel is kept iff it is set and a path of set pixels, stepping only to the four
    horizontal/vertical neighbours, leads from it to a set pixel in the last row
    (thesis 4.2.2: the accessible section must be connected to the bottom frame boundary).
    Diagonal contact does not connect. Regions reachable only by going up and down again
    around an obstacle are kept (connected components, not a per-column scan).

    Parameters
    ----------
    mask : numpy.ndarray
        2-D array; non-zero means labelled.

    Returns
    -------
    numpy.ndarray
        ``uint8`` array, same shape, values 0 and 255.

    Examples
    --------
    >>> m = np.array([[1, 0, 1],
    ...               [0, 0, 1],
    ...               [1, 0, 1]])
    >>> (connected_to_bottom(m) // 255).tolist()
    [[0, 0, 1], [0, 0, 1], [1, 0, 1]]
    """
    m = (np.asarray(mask) != 0).astype(np.uint8)
    if m.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {m.shape}")
    if m.size == 0:
        return m
    n, labels = cv2.connectedComponents(m, connectivity=4)
    keep = np.zeros(n, bool)
    keep[np.unique(labels[-1][m[-1] > 0])] = True
    keep[0] = False
    return np.where(keep[labels], 255, 0).astype(np.uint8)


def label_mask(shape: tuple[int, int], polygons: Iterable[Mapping[str, Any]]) -> np.ndarray:
    """The saved label: ``connected_to_bottom(rasterize_polygons(shape, polygons))``.

    Examples
    --------
    >>> island = {"mode": "include", "points": [[0, 0], [2, 0], [2, 1]]}
    >>> int(label_mask((5, 5), [island]).max())
    0
    """
    return connected_to_bottom(rasterize_polygons(shape, polygons))
