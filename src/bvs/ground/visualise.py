"""Pictures of the ground detection: the module's ``out1`` overlay and the prediction
classes of thesis figure 4.8."""

from __future__ import annotations

import cv2
import numpy as np

from .section import GroundResult

__all__ = ["PREDICTION_COLOURS", "colour_disparity", "prediction_classes", "render"]

#: BGR colours of figure 4.8: TP green, FN yellow, FP red, TN blue.
PREDICTION_COLOURS = {
    "TP": (0, 255, 0),
    "FN": (0, 255, 255),
    "FP": (0, 0, 255),
    "TN": (255, 0, 0),
}


def prediction_classes(prediction: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """BGR image of the four prediction classes (thesis figure 4.8).

    Examples
    --------
    >>> img = prediction_classes(np.array([[1, 1, 0, 0]]), np.array([[1, 0, 1, 0]]))
    >>> img[0].tolist()
    [[0, 255, 0], [0, 0, 255], [0, 255, 255], [255, 0, 0]]
    """
    p = np.asarray(prediction).astype(bool)
    t = np.asarray(truth).astype(bool)
    out = np.empty(p.shape + (3,), np.uint8)
    out[p & t] = PREDICTION_COLOURS["TP"]
    out[~p & t] = PREDICTION_COLOURS["FN"]
    out[p & ~t] = PREDICTION_COLOURS["FP"]
    out[~p & ~t] = PREDICTION_COLOURS["TN"]
    return out


def colour_disparity(disparity: np.ndarray, dmax: float | None = None) -> np.ndarray:
    """Colour-mapped disparity (BGR uint8, jet from 0 to ``dmax``, default the
    largest valid value), invalid pixels black."""
    d = np.asarray(disparity, dtype=np.float32)
    valid = (d >= 0) & np.isfinite(d)
    top = dmax if dmax else (float(d[valid].max()) if valid.any() else 1.0)
    scaled = np.zeros(d.shape, np.uint8)
    scaled[valid] = np.clip(d[valid] * (255.0 / max(top, 1e-6)), 0, 255).astype(np.uint8)
    out = cv2.applyColorMap(scaled, cv2.COLORMAP_JET)
    out[~valid] = 0
    return out


def _to_bgr(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img.copy()


def tint_mask(mask: np.ndarray, disparity: np.ndarray | None = None,
              image: np.ndarray | None = None, alpha: float = 0.45) -> np.ndarray:
    """BGR picture: ``mask`` tinted green over the image (resized to the mask), else over
    the coloured disparity, else over black.

    Examples
    --------
    >>> tint_mask(np.array([[True, False]]))[0].tolist()
    [[0, 114, 0], [0, 0, 0]]
    """
    h, w = mask.shape
    if image is not None:
        img = np.asarray(image)
        if img.shape[:2] != (h, w) and img.dtype == np.uint8 and img.ndim == 2:
            # a grey image is resized before it is made BGR: the same pixels (channels
            # are resized alike), a third of the work
            img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        base = _to_bgr(img)
        if base.shape[:2] != (h, w):
            base = cv2.resize(base, (w, h), interpolation=cv2.INTER_AREA)
    elif disparity is not None:
        base = colour_disparity(disparity)
    else:
        base = np.zeros((h, w, 3), np.uint8)
    # The tint of every grey level, computed as a float32 blend of each pixel would
    # (same expression, same types, stored as float32, truncated), then looked up: the
    # same picture at a fraction of the cost (issue 14).
    levels = np.arange(256, dtype=np.float32)[:, None]
    blend = levels * (1 - alpha) + np.array((0, 255, 0), np.float32) * alpha
    lut = blend.astype(np.float32).astype(np.uint8)
    tinted = cv2.LUT(base, lut.reshape(256, 1, 3))
    cv2.copyTo(tinted, np.ascontiguousarray(mask, dtype=bool).view(np.uint8), base)
    return base


def render(result: GroundResult, disparity: np.ndarray | None = None,
           image: np.ndarray | None = None, alpha: float = 0.45, grid: bool = True
           ) -> np.ndarray:
    """BGR visualisation: the accessible section tinted green over the image (or over
    the colour-mapped disparity when no image is given), with the block grid.

    Parameters
    ----------
    result : GroundResult
        From :func:`bvs.ground.detect`.
    disparity : ndarray, optional
        Background when ``image`` is None (colour-mapped); black if both are None.
    image : ndarray, optional
        Grey or BGR image of the map's size.
    alpha : float
        Tint strength.
    grid : bool
        Draw the block grid.
    """
    h, w = result.shape
    out = tint_mask(result.mask, disparity, image, alpha)
    if grid:
        b = result.block_size
        colour = (128, 128, 128)
        for y in range(result.row0, h, b):
            out[y, :] = colour
        for x in range(0, w - (w % b) + 1, b):
            out[:, min(x, w - 1)] = colour
    return out
