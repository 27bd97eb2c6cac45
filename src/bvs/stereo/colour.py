"""Disparity pictures: one colour map for every matcher, with a colour bar."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["BAR_HEIGHT", "colour_bar", "colour_map", "picture", "valid_range"]

#: Rows the colour bar adds below the map.
BAR_HEIGHT = 34
_COLORMAP = cv2.COLORMAP_JET


def valid_range(disparity: np.ndarray) -> tuple[float, float]:
    """Smallest and largest valid (finite, >= 0) disparity; (0, 1) when none is valid.

    Examples
    --------
    >>> valid_range(np.array([[-10.0, 3.0], [7.5, np.inf]]))
    (3.0, 7.5)
    """
    d = np.asarray(disparity, dtype=np.float32)
    valid = d[(d >= 0) & np.isfinite(d)]
    if not valid.size:
        return 0.0, 1.0
    return float(valid.min()), float(valid.max())


def colour_map(disparity: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """BGR uint8 picture of a disparity map: jet from ``lo`` (blue) to ``hi`` (red),
    values outside clipped, invalid pixels (< 0 or not finite) black."""
    d = np.asarray(disparity, dtype=np.float32)
    valid = (d >= 0) & np.isfinite(d)
    span = max(float(hi) - float(lo), 1e-6)
    scaled = np.zeros(d.shape, np.uint8)
    scaled[valid] = np.clip((d[valid] - lo) * (255.0 / span) + 0.5, 0, 255).astype(np.uint8)
    out = cv2.applyColorMap(scaled, _COLORMAP)
    out[~valid] = 0
    return out


def colour_bar(width: int, lo: float, hi: float, label: str = "disparity (px)") -> np.ndarray:
    """A ``BAR_HEIGHT`` x ``width`` BGR strip: the colour ramp from ``lo`` to ``hi``
    with both ends (and the middle, where it fits) written under it."""
    bar = np.zeros((BAR_HEIGHT, width, 3), np.uint8)
    ramp = np.linspace(0, 255, width).astype(np.uint8)[None, :]
    bar[2:14] = cv2.applyColorMap(np.repeat(ramp, 12, axis=0), _COLORMAP)
    font, scale, white = cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255)

    def put(text: str, x: int) -> int:
        (tw, _), _ = cv2.getTextSize(text, font, scale, 1)
        x = int(min(max(0, x), max(0, width - tw)))
        cv2.putText(bar, text, (x, 28), font, scale, white, 1, cv2.LINE_AA)
        return tw

    left, right = f"{lo:.1f}", f"{hi:.1f}"
    put(left, 0)
    put(right, width)
    middle = f"{label}"
    (mw, _), _ = cv2.getTextSize(middle, font, scale, 1)
    (lw, _), _ = cv2.getTextSize(left, font, scale, 1)
    (rw, _), _ = cv2.getTextSize(right, font, scale, 1)
    if lw + rw + mw + 16 <= width:
        put(middle, (width - mw) // 2)
    return bar


def picture(disparity: np.ndarray, value_range: tuple[float, float] | None = None
            ) -> tuple[np.ndarray, tuple[float, float]]:
    """The colour-mapped map with its colour bar below, and the range used.

    ``value_range`` defaults to the map's :func:`valid_range`. The map keeps its size;
    the bar adds :data:`BAR_HEIGHT` rows.
    """
    lo, hi = value_range if value_range is not None else valid_range(disparity)
    img = colour_map(disparity, lo, hi)
    return np.vstack([img, colour_bar(img.shape[1], lo, hi)]), (lo, hi)
