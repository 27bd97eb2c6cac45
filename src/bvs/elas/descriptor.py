"""Stage 1: the 16-byte ELAS descriptor (Geiger et al. 2010, sec. 3; reference/elas.md)."""

from __future__ import annotations

import numba as nb
import numpy as np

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
        for u in range(1, w - 1):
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


@nb.njit(nogil=True, cache=True, parallel=True)
def _assemble(du, dv, desc, tex):
    h, w = du.shape
    for v in nb.prange(h):
        inner = BORDER <= v < h - BORDER
        for u in range(w):
            if not inner or u < BORDER or u >= w - BORDER:
                for k in range(16):
                    desc[v, u, k] = 0
                tex[v, u] = 2048  # a zero descriptor has texture 16 * 128
                continue
            b0 = du[v - 2, u]
            b1 = du[v - 1, u - 2]
            b2 = du[v - 1, u]
            b3 = du[v - 1, u + 2]
            b4 = du[v, u - 1]
            b5 = du[v, u]
            b7 = du[v, u + 1]
            b8 = du[v + 1, u - 2]
            b9 = du[v + 1, u]
            b10 = du[v + 1, u + 2]
            b11 = du[v + 2, u]
            b12 = dv[v - 1, u]
            b13 = dv[v, u - 1]
            b14 = dv[v, u + 1]
            b15 = dv[v + 1, u]
            desc[v, u, 0] = b0
            desc[v, u, 1] = b1
            desc[v, u, 2] = b2
            desc[v, u, 3] = b3
            desc[v, u, 4] = b4
            desc[v, u, 5] = b5
            desc[v, u, 6] = b5
            desc[v, u, 7] = b7
            desc[v, u, 8] = b8
            desc[v, u, 9] = b9
            desc[v, u, 10] = b10
            desc[v, u, 11] = b11
            desc[v, u, 12] = b12
            desc[v, u, 13] = b13
            desc[v, u, 14] = b14
            desc[v, u, 15] = b15
            tex[v, u] = (abs(np.int32(b0) - 128) + abs(np.int32(b1) - 128)
                         + abs(np.int32(b2) - 128) + abs(np.int32(b3) - 128)
                         + abs(np.int32(b4) - 128) + 2 * abs(np.int32(b5) - 128)
                         + abs(np.int32(b7) - 128) + abs(np.int32(b8) - 128)
                         + abs(np.int32(b9) - 128) + abs(np.int32(b10) - 128)
                         + abs(np.int32(b11) - 128) + abs(np.int32(b12) - 128)
                         + abs(np.int32(b13) - 128) + abs(np.int32(b14) - 128)
                         + abs(np.int32(b15) - 128))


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
