"""Stage 1: the 16-byte ELAS descriptor (Geiger et al. 2010, sec. 3; reference/elas.md)."""

from __future__ import annotations

import numba as nb
import numpy as np

from . import _layer  # noqa: F401 - numba's threading layer before any kernel runs
from ._desc_simd import desc_block16, desc_block32, sobel_block32
from ._workspace import buffer

#: Sample offsets (du, dv) of the 12 horizontal-gradient bytes, then the 4 vertical ones.
DU_OFFSETS = ((0, -2), (-2, -1), (0, -1), (2, -1), (-1, 0), (0, 0), (0, 0), (1, 0),
              (-2, 1), (0, 1), (2, 1), (0, 2))
DV_OFFSETS = ((0, -1), (-1, 0), (1, 0), (0, 1))
#: Descriptors exist only this far (px) from the border; elsewhere they are 0.
BORDER = 3


@nb.njit(nogil=True, cache=True, parallel=True)
def _sobel8(img, du, dv):
    """3x3 Sobel responses mapped to 8 bits: clamp((r >> 2) + 128, 0, 255).

    The kernels are [[1, 0, -1], [2, 0, -2], [1, 0, -1]] (du) and its transpose (dv),
    applied as a correlation: r = left minus right column (top minus bottom row).
    """
    h, w = img.shape
    for v in nb.prange(h):
        if v == 0 or v == h - 1:
            for u in range(w):
                du[v, u] = 128
                dv[v, u] = 128
            continue
        du[v, 0] = 128
        dv[v, 0] = 128
        du[v, w - 1] = 128
        dv[v, w - 1] = 128
        u0 = 1
        if w - 2 >= 32:  # 32 columns at a time, the last block overlapping
            while u0 + 32 <= w - 1:
                sobel_block32(img, v * w + u0, w, du, dv)
                u0 += 32
            if u0 < w - 1:
                sobel_block32(img, v * w + w - 33, w, du, dv)
                u0 = w - 1
        for u in range(u0, w - 1):
            a = np.int32(img[v - 1, u - 1])
            b = np.int32(img[v - 1, u])
            c = np.int32(img[v - 1, u + 1])
            d = np.int32(img[v, u - 1])
            f = np.int32(img[v, u + 1])
            g = np.int32(img[v + 1, u - 1])
            hh = np.int32(img[v + 1, u])
            i = np.int32(img[v + 1, u + 1])
            rx = (a + 2 * d + g) - (c + 2 * f + i)
            ry = (a + 2 * b + c) - (g + 2 * hh + i)
            rx = (rx >> 2) + 128
            ry = (ry >> 2) + 128
            du[v, u] = min(255, max(0, rx))
            dv[v, u] = min(255, max(0, ry))


_DX = np.array([dx for dx, _ in DU_OFFSETS + DV_OFFSETS], np.int64)
_DY = np.array([dy for _, dy in DU_OFFSETS + DV_OFFSETS], np.int64)
_NDU = len(DU_OFFSETS)


@nb.njit(nogil=True, cache=True, parallel=True)
def _assemble(du, dv, desc, tex):
    """Descriptors and texture from the Sobel maps, row by row.

    Inside the border the bytes are gathered 32 or 16 pixels at a time
    (:mod:`._desc_simd`: 16 shifted row loads, one byte transpose); the texture is the
    sum of ``|byte - 128|`` over the 16 bytes (the centre twice). Within ``BORDER`` px of
    the border the descriptor is 0 and the texture 2048 (= 16 * 128).
    """
    h, w = du.shape
    b = BORDER
    end = w - b  # first column past the computed ones
    for v in nb.prange(h):
        if v < b or v >= h - b or end <= b:
            for u in range(w):
                tex[v, u] = 2048
                for k in range(16):
                    desc[v, u, k] = 0
            continue
        for u in range(b):
            tex[v, u] = 2048
            tex[v, w - 1 - u] = 2048
            for k in range(16):
                desc[v, u, k] = 0
                desc[v, w - 1 - u, k] = 0
        row = v * w
        u = b
        while u + 32 <= end:
            desc_block32(du, dv, row + u, w, desc, tex)
            u += 32
        while u + 16 <= end:
            desc_block16(du, dv, row + u, w, desc, tex)
            u += 16
        if u < end and end - b >= 16:  # the last 16 columns again, overlapping
            desc_block16(du, dv, row + end - 16, w, desc, tex)
            u = end
        for uu in range(u, end):  # images narrower than 22 px
            s = 0
            for k in range(16):
                if k < _NDU:
                    x = du[v + _DY[k], uu + _DX[k]]
                else:
                    x = dv[v + _DY[k], uu + _DX[k]]
                desc[v, uu, k] = x
                s += abs(np.int32(x) - 128)
            tex[v, uu] = s


def descriptor_and_texture(img: np.ndarray, out=None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`descriptor` and :func:`texture` of a grey image in one pass.

    ``out`` may give the (H, W, 16) uint8 and (H, W) int32 arrays to fill.
    """
    img = np.ascontiguousarray(img, dtype=np.uint8)
    h, w = img.shape
    if out is None:
        desc, tex = np.empty((h, w, 16), np.uint8), np.empty((h, w), np.int32)
    else:
        desc, tex = out
        # the kernels write by flat offsets
        if (desc.shape != (h, w, 16) or desc.dtype != np.uint8 or tex.shape != (h, w)
                or tex.dtype != np.int32 or not desc.flags.c_contiguous
                or not tex.flags.c_contiguous):
            raise ValueError("descriptor_and_texture: out must be C-contiguous "
                             f"(H, W, 16) uint8 and (H, W) int32 arrays for {img.shape}")
    du, dv = buffer("sobel_du", (h, w), np.uint8), buffer("sobel_dv", (h, w), np.uint8)
    _sobel8(img, du, dv)
    _assemble(du, dv, desc, tex)
    return desc, tex


def descriptor(img: np.ndarray) -> np.ndarray:
    """ELAS descriptor of a grey image.

    Each pixel gets 16 bytes: 12 samples of the 8-bit horizontal Sobel response
    ``clamp((r >> 2) + 128, 0, 255)`` around it (the centre twice) and 4 samples of the
    vertical one (Geiger et al. 2010, sec. 3, "we concatenate the horizontal and vertical
    Sobel filter responses"). Pixels closer than 3 px to the border get all-zero
    descriptors, so results are deterministic.

    Parameters
    ----------
    img : (H, W) uint8 array

    Returns
    -------
    (H, W, 16) uint8 array

    Examples
    --------
    >>> d = descriptor(np.zeros((8, 8), np.uint8))
    >>> int(d[4, 4, 0]), int(d[0, 0, 0])
    (128, 0)
    """
    return descriptor_and_texture(img)[0]


@nb.njit(nogil=True, cache=True, parallel=True)
def texture(desc):
    """Texture of every pixel: sum over its 16 descriptor bytes of |byte - 128|."""
    h, w, _ = desc.shape
    out = np.zeros((h, w), np.int32)
    for v in nb.prange(h):
        for u in range(w):
            s = 0
            for k in range(16):
                s += abs(np.int32(desc[v, u, k]) - 128)
            out[v, u] = s
    return out
