"""Stage 1: the 16-byte ELAS descriptor (Geiger et al. 2010, sec. 3; reference/elas.md)."""

from __future__ import annotations

import numba as nb
import numpy as np

#: Sample offsets (du, dv) of the 12 horizontal-gradient bytes, then the 4 vertical ones.
DU_OFFSETS = ((0, -2), (-2, -1), (0, -1), (2, -1), (-1, 0), (0, 0), (0, 0), (1, 0),
              (-2, 1), (0, 1), (2, 1), (0, 2))
DV_OFFSETS = ((0, -1), (-1, 0), (1, 0), (0, 1))
#: Descriptors exist only this far (px) from the border; elsewhere they are 0.
BORDER = 3


@nb.njit(nogil=True, cache=True)
def _sobel8(img):
    """3x3 Sobel responses mapped to 8 bits: clamp((r >> 2) + 128, 0, 255).

    The kernels are [[1, 0, -1], [2, 0, -2], [1, 0, -1]] (du) and its transpose (dv),
    applied as a correlation: r = left minus right column (top minus bottom row).
    """
    h, w = img.shape
    du = np.full((h, w), 128, np.uint8)
    dv = np.full((h, w), 128, np.uint8)
    for v in range(1, h - 1):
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
    return du, dv


@nb.njit(nogil=True, cache=True, parallel=True)
def _assemble(du, dv):
    h, w = du.shape
    desc = np.zeros((h, w, 16), np.uint8)
    for v in nb.prange(BORDER, h - BORDER):
        for u in range(BORDER, w - BORDER):
            o = desc[v, u]
            o[0] = du[v - 2, u]
            o[1] = du[v - 1, u - 2]
            o[2] = du[v - 1, u]
            o[3] = du[v - 1, u + 2]
            o[4] = du[v, u - 1]
            o[5] = du[v, u]
            o[6] = du[v, u]
            o[7] = du[v, u + 1]
            o[8] = du[v + 1, u - 2]
            o[9] = du[v + 1, u]
            o[10] = du[v + 1, u + 2]
            o[11] = du[v + 2, u]
            o[12] = dv[v - 1, u]
            o[13] = dv[v, u - 1]
            o[14] = dv[v, u + 1]
            o[15] = dv[v + 1, u]
    return desc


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
    img = np.ascontiguousarray(img, dtype=np.uint8)
    du, dv = _sobel8(img)
    return _assemble(du, dv)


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
