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

Every value is scaled down FIRST, by decimation (nearest neighbour: the cheapest scaling,
and invalid values of a map do not bleed into valid ones) to at most ``max_width`` x
``max_height`` -- the size the page shows -- so that colour-mapping, overlays and encoding
touch only those pixels. A caller that renders the same viewport again passes the same
``buffers`` dict: the small arrays are then reused instead of allocated each frame (the
image returned is valid until the next render with those buffers).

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


def _buffer(buffers: dict | None, name: str, shape: tuple[int, ...], dtype: Any) -> np.ndarray:
    """A scratch array: reused from ``buffers`` (per caller) when its shape and type fit."""
    if buffers is None:
        return np.empty(shape, dtype)
    key = (name, shape, np.dtype(dtype).str)
    buf = buffers.get(key)
    if buf is None:
        if len(buffers) > 32:   # a viewport whose size keeps changing: start afresh
            buffers.clear()
        buf = buffers[key] = np.empty(shape, dtype)
    return buf


#: dtypes cv2.resize decimates as they are (others go through numpy indexing).
_CV_DEPTHS = frozenset(np.dtype(t) for t in (np.uint8, np.int8, np.uint16, np.int16, np.int32,
                                             np.float32, np.float64))


def _resize(img: np.ndarray, size: tuple[int, int], buffers: dict | None = None,
            name: str = "small") -> np.ndarray:
    """``img`` decimated (nearest neighbour) to ``size`` = (w, h); ``img`` itself if it fits."""
    if (img.shape[1], img.shape[0]) == size:
        return img
    w, h = size
    if img.dtype in _CV_DEPTHS and img.ndim in (2, 3) and (img.ndim == 2 or img.shape[2] <= 4):
        out = _buffer(buffers, name, (h, w) + img.shape[2:], img.dtype)
        got = cv2.resize(img, size, dst=out, interpolation=cv2.INTER_NEAREST)
        return got
    rows = (np.arange(h) * (img.shape[0] / h)).astype(np.intp)
    cols = (np.arange(w) * (img.shape[1] / w)).astype(np.intp)
    return np.take(np.take(img, rows, axis=0), cols, axis=1)


def is_mask(a: np.ndarray) -> bool:
    """``bool``, or 2-D ``uint8`` holding only 0 and one of 1 or 255."""
    if a.dtype == np.bool_:
        return True
    if a.dtype != np.uint8 or a.ndim != 2 or a.size == 0:
        return False
    top = int(cv2.minMaxLoc(a)[1])
    if top in (0, 1):
        return True
    if top != 255:
        return False
    probe = a[::8, ::8]   # an image (not 0/255 only) nearly always shows it in a sample
    if np.any((probe != 0) & (probe != 255)):
        return False
    return cv2.countNonZero(cv2.inRange(a, 1, 254)) == 0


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


def turbo(norm: np.ndarray, out: np.ndarray | None = None,
          buffers: dict | None = None) -> np.ndarray:
    """``cv2.applyColorMap(norm, cv2.COLORMAP_TURBO)`` of a 2-D uint8 array, cheaper
    (written into ``out``, an ``HxWx3`` uint8 array, when given)."""
    planes = [cv2.LUT(norm, lut, dst=_buffer(buffers, f"turbo{i}", norm.shape, np.uint8))
              for i, lut in enumerate(_turbo_luts())]
    if out is None:
        return cv2.merge(planes)
    got = cv2.merge(planes, dst=out)
    if got is not out:   # OpenCV had to allocate (out not contiguous): copy it in
        out[...] = got
    return out


def _valid_range(small: np.ndarray, buffers: dict | None) -> \
        tuple[np.ndarray | None, int, float, float]:
    """(valid mask as 0/1 uint8 or None when all pixels are valid, how many are valid, lo,
    hi) of a float32 map, by the rule of :func:`valid_pixels`, in a few OpenCV passes."""
    valid = _buffer(buffers, "valid", small.shape, np.uint8)
    np.isfinite(small, out=valid.view(np.bool_))
    n = cv2.countNonZero(valid)
    if n == 0:
        return valid, 0, 0.0, 0.0
    mask = None if n == small.size else valid
    lo, hi, _, _ = cv2.minMaxLoc(small, mask)
    if lo < 0 <= hi:   # negatives and valid non-negatives: a sentinel if all negatives are lo
        rest = cv2.compare(small, lo, cv2.CMP_NE, dst=_buffer(buffers, "rest", small.shape,
                                                                np.uint8))
        if mask is not None:
            cv2.bitwise_and(rest, mask, dst=rest)   # 255 & 1: valid and not lo, as 0/1
        lo2 = cv2.minMaxLoc(small, rest)[0]
        if lo2 >= 0:
            mask, lo = rest, lo2
            n = cv2.countNonZero(rest)
    return mask, n, float(lo), float(hi)


def colormap(a: np.ndarray, max_w: int, max_h: int, buffers: dict | None = None) -> Rendered:
    """A numeric 2-D array colour-mapped over its valid range, with a colour bar."""
    # scale down first (nearest, on the raw values), so that everything after it touches
    # only the viewport's pixels
    small = _resize(a, _scale(a.shape, max_w, max_h), buffers)
    if small.dtype != np.float32:
        f32 = _buffer(buffers, "f32", small.shape, np.float32)
        f32[...] = small
        small = f32
    h, w = small.shape
    invalid_mask, n_valid, lo, hi = _valid_range(small, buffers)
    span = hi - lo if hi > lo else 1.0
    # (v - lo) * 255 / span, saturated to uint8 in OpenCV (no Python-side temporaries)
    norm = cv2.convertScaleAbs(small, _buffer(buffers, "norm", (h, w), np.uint8),
                               alpha=255.0 / span, beta=-lo * 255.0 / span)
    out = _buffer(buffers, "out", (h + BAR_HEIGHT, w, 3), np.uint8)
    img = out[:h]
    turbo(norm, img, buffers)
    if invalid_mask is not None:   # the checkerboard where the mask is 0 (GIL released)
        inv = cv2.compare(invalid_mask, 0, cv2.CMP_EQ,
                          dst=_buffer(buffers, "invalid", (h, w), np.uint8))
        cv2.copyTo(checkerboard(h, w), inv, img)
    out[h:] = _colour_bar(w, lo, hi, n_valid / small.size if small.size else 0.0)
    return Rendered("colormap", out, describe(a), (lo, hi), a.shape)


@functools.lru_cache(maxsize=16)
def _bar_ramp(w: int) -> np.ndarray:
    ramp = np.linspace(0, 255, w).astype(np.uint8)[None, :]
    out = cv2.applyColorMap(np.repeat(ramp, 8, axis=0), cv2.COLORMAP_TURBO)
    out.flags.writeable = False
    return out


def _colour_bar(w: int, lo: float, hi: float, valid_fraction: float) -> np.ndarray:
    return _bar(w, f"{lo:.4g}", f"{hi:.4g}", f"valid {100 * valid_fraction:.0f}%")


@functools.lru_cache(maxsize=64)
def _bar(w: int, left: str, right: str, mid: str) -> np.ndarray:
    """The colour bar with its texts (cached: a map's range often repeats frame to frame)."""
    bar = np.zeros((BAR_HEIGHT, w, 3), np.uint8)
    bar[:8] = _bar_ramp(w)
    font, s = cv2.FONT_HERSHEY_SIMPLEX, 0.35
    cv2.putText(bar, left, (2, 19), font, s, (255, 255, 255), 1, cv2.LINE_AA)
    (tw, _), _ = cv2.getTextSize(right, font, s, 1)
    cv2.putText(bar, right, (max(0, w - tw - 2), 19), font, s, (255, 255, 255), 1, cv2.LINE_AA)
    (mw, _), _ = cv2.getTextSize(mid, font, s, 1)
    if mw + 60 < w:
        cv2.putText(bar, mid, ((w - mw) // 2, 19), font, s, (200, 200, 200), 1, cv2.LINE_AA)
    bar.flags.writeable = False
    return bar


def mask_overlay(a: np.ndarray, max_w: int, max_h: int,
                 buffers: dict | None = None) -> Rendered:
    """A mask as RGBA: set pixels tinted (:data:`MASK_TINT`), the rest transparent."""
    if a.ndim == 3:
        a2 = a.any(axis=2)
    else:
        a2 = a
    m = a2.view(np.uint8) if a2.dtype == np.bool_ else a2
    if m.dtype != np.uint8:
        m = (m != 0).view(np.uint8)
    share = cv2.countNonZero(m) / m.size if m.size else 0.0
    small = _resize(m, _scale(m.shape, max_w, max_h), buffers)
    out = _buffer(buffers, "out", (*small.shape, 4), np.uint8)
    on = cv2.compare(small, 0, cv2.CMP_NE, dst=_buffer(buffers, "on", small.shape, np.uint8))
    planes = [cv2.bitwise_and(on, t, dst=_buffer(buffers, f"tint{i}", small.shape, np.uint8))
              for i, t in enumerate(MASK_TINT)]
    got = cv2.merge(planes, dst=out)
    return Rendered("mask", got, f"{describe(a)} mask, {100 * share:.0f}% set", None, a.shape)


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
           mode: str | None = None, buffers: dict | None = None) -> Rendered:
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
    buffers : dict, optional
        Scratch arrays to reuse between renders of one viewport (the caller keeps the
        dict and renders with it one value at a time); the returned image may live in it.
    """
    if isinstance(value, np.ndarray) and value.size and value.dtype.kind in "biuf":
        a = value
        if a.ndim == 3 and a.shape[2] == 1:
            a = a[:, :, 0]
        image_like = a.dtype == np.uint8 and (a.ndim == 2 or (a.ndim == 3
                                                               and a.shape[2] in (3, 4)))
        if mode == "mask" and a.ndim in (2, 3):
            return mask_overlay(a if a.dtype.kind in "bu" else valid_pixels(a), max_width,
                                max_height, buffers)
        if mode in (None, "mask") and a.ndim == 2 and is_mask(a):
            return mask_overlay(a, max_width, max_height, buffers)
        if mode in (None, "image") and image_like:
            return Rendered("image", _resize(a, _scale(a.shape, max_width, max_height),
                                             buffers), describe(a), None, a.shape)
        if a.ndim == 2 and a.dtype != np.bool_:
            return colormap(a, max_width, max_height, buffers)
        if a.ndim == 3 and a.shape[2] in (3, 4) and mode != "text":
            small = _resize(a, _scale(a.shape, max_width, max_height), buffers)
            img = np.clip(small, 0, 255).astype(np.uint8) if small.dtype != np.uint8 else small
            return Rendered("image", img, describe(a), None, a.shape)
    text = describe(value)
    return Rendered("text", text_image(text, max_width), text)


#: PNG: fastest zlib level, run-length strategy and the "sub" filter only: about 2x
#: cheaper than zlib's default strategy with adaptive filters (lossless all the same).
_PNG = [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE,
        cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_SUB]


#: JPEG quality of the viewports: plenty for a live view, and smaller frames to send and
#: decode (the encoding time barely depends on it).
JPEG_QUALITY = 70


def encode(img: np.ndarray, fmt: str = "png", quality: int = JPEG_QUALITY) -> bytes:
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
