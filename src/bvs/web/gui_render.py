"""How the GUI's viewports show a value: images as they are, float maps colour-mapped,
masks as overlays, anything else as text. Pure functions on arrays (no web, no system).

Runs in the web server's threads, never on the round thread; the value is only read.
The rules (:func:`render`):

* ``uint8`` ``HxW`` (grey), ``HxWx3`` (BGR) and ``HxWx4`` (BGRA): as they are;
* a mask -- ``bool``, or ``uint8`` holding only 0/1 or 0/255 -- as an overlay: RGBA with
  the set pixels tinted and the rest transparent (the page lays it over another view);
* any other numeric ``HxW`` array (disparity, depth, scores, angles): colour-mapped
  (turbo) over the range of its valid pixels, with a colour bar and the range printed
  under the image. Invalid pixels -- not finite, or the negative sentinel of a map
  whose negatives all have one value (ELAS' -10) -- are a grey checkerboard;
* everything else (numbers, strings, small objects): its text, drawn into the image.

Every image is scaled down first (area averaging by the whole factor, then linear for
the rest; nearest for float maps, so that invalid values do not bleed) to at most
``max_width`` x ``max_height``, so colour-mapping and overlays touch only those pixels.

Examples
--------
>>> import numpy as np
>>> r = render(np.linspace(0, 5, 12, dtype=np.float32).reshape(3, 4), 64, 64)
>>> r.kind, r.image.dtype, r.range
('colormap', dtype('uint8'), (0.0, 5.0))
>>> render(np.array([[0, 255]], np.uint8), 64, 64).kind
'mask'
>>> render(42, 64, 64).text
'42'
"""

from __future__ import annotations

import functools
import reprlib
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

KINDS = ("image", "colormap", "mask", "text")
#: BGRA tint of the set pixels of a mask overlay.
MASK_TINT = (0, 220, 60, 140)
BAR_HEIGHT = 22
_repr = reprlib.Repr()
_repr.maxstring = 300
_repr.maxother = 300


@dataclass
class Rendered:
    """A value as the viewport shows it."""

    kind: str
    """One of :data:`KINDS`."""
    image: np.ndarray
    """BGR or BGRA uint8, ready to encode."""
    text: str = ""
    """What the value is, in one line (shape and dtype, the text of a scalar ...)."""
    range: tuple[float, float] | None = None
    """The colour map's range (colormap only)."""
    shape: tuple[int, ...] | None = None
    """Shape of the array rendered (None for text)."""


def describe(value: Any) -> str:
    """One line about ``value``: ``float32 384x514`` for arrays, the repr otherwise."""
    if isinstance(value, np.ndarray):
        return f"{value.dtype} {'x'.join(map(str, value.shape))}"
    if isinstance(value, bytes | bytearray):
        return _repr.repr(bytes(value[:300]))
    return value if isinstance(value, str) and len(value) <= 300 else _repr.repr(value)


def _scale(shape: tuple[int, ...], max_w: int, max_h: int) -> tuple[int, int]:
    h, w = shape[:2]
    f = min(1.0, max_w / max(w, 1), max_h / max(h, 1))
    return max(1, round(w * f)), max(1, round(h * f))


def _resize(img: np.ndarray, size: tuple[int, int], nearest: bool = False) -> np.ndarray:
    if (img.shape[1], img.shape[0]) == size:
        return img
    if nearest:
        return cv2.resize(img, size, interpolation=cv2.INTER_NEAREST)
    # area averaging by the whole factor k first (OpenCV's fast integer path, a few rows
    # and columns cropped), then linear for the rest (< 2x): ~5x cheaper than INTER_AREA
    # at a fractional factor, within a few grey levels of it
    h, w = img.shape[:2]
    k = int(min(w / size[0], h / size[1]))
    if k >= 2:
        img = cv2.resize(img[:h // k * k, :w // k * k], (w // k, h // k),
                         interpolation=cv2.INTER_AREA)
        if (img.shape[1], img.shape[0]) == size:
            return img
        return cv2.resize(img, size, interpolation=cv2.INTER_LINEAR)
    return cv2.resize(img, size, interpolation=cv2.INTER_AREA)


def is_mask(a: np.ndarray) -> bool:
    """``bool``, or 2-D ``uint8`` holding only 0 and one of 1 or 255."""
    if a.dtype == np.bool_:
        return True
    if a.dtype != np.uint8 or a.ndim != 2 or a.size == 0:
        return False
    top = int(a.max())
    return top in (0, 1) or (top == 255 and not np.any((a != 0) & (a != 255)))


def valid_pixels(a: np.ndarray) -> np.ndarray:
    """Finite pixels, minus the negative sentinel of a map whose negatives share one value."""
    valid = np.isfinite(a) if a.dtype.kind == "f" else np.ones(a.shape, bool)
    neg = valid & (a < 0)
    if neg.any():
        vals = a[neg]
        if np.all(vals == vals[0]) and np.any(valid & (a >= 0)):
            valid &= ~neg
    return valid


@functools.lru_cache(maxsize=16)
def checkerboard(h: int, w: int, cell: int = 6) -> np.ndarray:
    """The grey checkerboard that marks invalid pixels (BGR, read-only, cached by size)."""
    yy, xx = np.indices((h, w))
    grey = np.where(((yy // cell) + (xx // cell)) % 2 == 0, 90, 150).astype(np.uint8)
    board = np.repeat(grey[:, :, None], 3, axis=2)
    board.flags.writeable = False
    return board


@functools.lru_cache(maxsize=1)
def _turbo_luts() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The B, G and R 256-entry tables of OpenCV's turbo map (cv2.LUT per channel and a
    merge cost a third of applyColorMap; the colours are the same)."""
    bgr = cv2.applyColorMap(np.arange(256, dtype=np.uint8)[:, None], cv2.COLORMAP_TURBO)
    return tuple(np.ascontiguousarray(bgr[:, 0, c]) for c in range(3))


def turbo(norm: np.ndarray) -> np.ndarray:
    """``cv2.applyColorMap(norm, cv2.COLORMAP_TURBO)`` of a 2-D uint8 array, cheaper."""
    return cv2.merge([cv2.LUT(norm, lut) for lut in _turbo_luts()])


def colormap(a: np.ndarray, max_w: int, max_h: int) -> Rendered:
    """A numeric 2-D array colour-mapped over its valid range, with a colour bar."""
    # scale down first (nearest, on the raw values), so that everything after it touches
    # only the viewport's pixels
    if a.dtype == np.float32:
        small = _resize(a, _scale(a.shape, max_w, max_h), nearest=True)
    else:
        w, h = _scale(a.shape, max_w, max_h)
        rows = (np.arange(h) * (a.shape[0] / h)).astype(np.intp)
        cols = (np.arange(w) * (a.shape[1] / w)).astype(np.intp)
        small = a[rows[:, None], cols[None, :]].astype(np.float32)
    valid = valid_pixels(small)
    h, w = small.shape
    valid_u8 = valid.view(np.uint8)
    n_valid = cv2.countNonZero(valid_u8)
    all_valid = n_valid == valid.size
    if n_valid:   # cv2.minMaxLoc: one pass, no temporaries, GIL released
        lo, hi, _, _ = cv2.minMaxLoc(small, None if all_valid else valid_u8)
        lo, hi = float(lo), float(hi)
    else:
        lo = hi = 0.0
    span = hi - lo if hi > lo else 1.0
    # (v - lo) * 255 / span, saturated to uint8 in OpenCV (no Python-side temporaries)
    norm = cv2.convertScaleAbs(small, alpha=255.0 / span, beta=-lo * 255.0 / span)
    img = turbo(norm)
    if not all_valid:
        cv2.copyTo(checkerboard(h, w), cv2.bitwise_not(valid_u8) & 1, img)   # GIL released
    bar = _colour_bar(w, lo, hi, n_valid / valid.size if valid.size else 0.0)
    return Rendered("colormap", np.vstack([img, bar]), describe(a), (lo, hi), a.shape)


@functools.lru_cache(maxsize=16)
def _bar_ramp(w: int) -> np.ndarray:
    ramp = np.linspace(0, 255, w).astype(np.uint8)[None, :]
    out = cv2.applyColorMap(np.repeat(ramp, 8, axis=0), cv2.COLORMAP_TURBO)
    out.flags.writeable = False
    return out


def _colour_bar(w: int, lo: float, hi: float, valid_fraction: float) -> np.ndarray:
    bar = np.zeros((BAR_HEIGHT, w, 3), np.uint8)
    bar[:8] = _bar_ramp(w)
    font, s = cv2.FONT_HERSHEY_SIMPLEX, 0.35
    left, right = f"{lo:.4g}", f"{hi:.4g}"
    cv2.putText(bar, left, (2, 19), font, s, (255, 255, 255), 1, cv2.LINE_AA)
    (tw, _), _ = cv2.getTextSize(right, font, s, 1)
    cv2.putText(bar, right, (max(0, w - tw - 2), 19), font, s, (255, 255, 255), 1, cv2.LINE_AA)
    mid = f"valid {100 * valid_fraction:.0f}%"
    (mw, _), _ = cv2.getTextSize(mid, font, s, 1)
    if mw + 60 < w:
        cv2.putText(bar, mid, ((w - mw) // 2, 19), font, s, (200, 200, 200), 1, cv2.LINE_AA)
    return bar


def mask_overlay(a: np.ndarray, max_w: int, max_h: int) -> Rendered:
    """A mask as RGBA: set pixels tinted (:data:`MASK_TINT`), the rest transparent."""
    m = np.asarray(a).astype(bool) if a.dtype != np.bool_ else a
    if m.ndim == 3:
        m = m.any(axis=2)
    small = _resize(m.astype(np.uint8) * 255, _scale(m.shape, max_w, max_h)) >= 128
    out = np.zeros((*small.shape, 4), np.uint8)
    out[small] = MASK_TINT
    return Rendered("mask", out, f"{describe(a)} mask, {100 * m.mean():.0f}% set", None,
                    a.shape)


def text_image(text: str, max_w: int) -> np.ndarray:
    """``text`` drawn white on dark grey, wrapped to ``max_w`` pixels (at most 8 lines)."""
    font, s = cv2.FONT_HERSHEY_SIMPLEX, 0.5
    per_line = max(8, (max_w - 12) // 9)
    lines = [text[i:i + per_line] for i in range(0, len(text), per_line)][:8] or [""]
    img = np.full((14 + 20 * len(lines), max(64, min(max_w, 12 + 9 * max(map(len, lines)))),
                   3), 40, np.uint8)
    for i, line in enumerate(lines):
        cv2.putText(img, line, (6, 22 + 20 * i), font, s, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def render(value: Any, max_width: int = 640, max_height: int = 480,
           mode: str | None = None) -> Rendered:
    """Render ``value`` as a viewport shows it (rules in the module docstring).

    Parameters
    ----------
    value : object
        The committed value (only read).
    max_width, max_height : int
        The image is scaled down to fit.
    mode : str, optional
        Force one of :data:`KINDS` instead of choosing by the value ("mask" on a
        float map: its valid pixels; "colormap" on uint8: its values).
    """
    if isinstance(value, np.ndarray) and value.size and value.dtype.kind in "biuf":
        a = value
        if a.ndim == 3 and a.shape[2] == 1:
            a = a[:, :, 0]
        image_like = a.dtype == np.uint8 and (a.ndim == 2 or (a.ndim == 3
                                                               and a.shape[2] in (3, 4)))
        if mode == "mask" and a.ndim in (2, 3):
            return mask_overlay(a if a.dtype.kind in "bu" else valid_pixels(a), max_width,
                                max_height)
        if mode in (None, "mask") and a.ndim == 2 and is_mask(a):
            return mask_overlay(a, max_width, max_height)
        if mode in (None, "image") and image_like:
            return Rendered("image", _resize(a, _scale(a.shape, max_width, max_height)),
                            describe(a), None, a.shape)
        if a.ndim == 2 and a.dtype != np.bool_:
            return colormap(a, max_width, max_height)
        if a.ndim == 3 and a.shape[2] in (3, 4) and mode != "text":
            img = np.clip(a, 0, 255).astype(np.uint8) if a.dtype != np.uint8 else a
            return Rendered("image", _resize(img, _scale(a.shape, max_width, max_height)),
                            describe(a), None, a.shape)
    text = describe(value)
    return Rendered("text", text_image(text, max_width), text)


#: PNG: fastest zlib level, run-length strategy and the "sub" filter only: about 2x
#: cheaper than zlib's default strategy with adaptive filters (lossless all the same).
_PNG = [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE,
        cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_SUB]


def encode(img: np.ndarray, fmt: str = "png", quality: int = 80) -> bytes:
    """PNG (fast compression) or JPEG bytes of a BGR/BGRA uint8 image."""
    if fmt == "png":
        ok, buf = cv2.imencode(".png", img, _PNG)
    else:
        if img.ndim == 3 and img.shape[2] == 4:   # JPEG has no alpha: tint over black
            alpha = img[:, :, 3:4].astype(np.uint16)
            img = (img[:, :, :3].astype(np.uint16) * alpha // 255).astype(np.uint8)
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError(f"cannot encode a {img.dtype} {img.shape} image as {fmt}")
    return buf.tobytes()
