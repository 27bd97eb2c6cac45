"""Stage 1: the 16-byte ELAS descriptor (Geiger et al. 2010, sec. 3; reference/elas.md)."""

from __future__ import annotations

import cv2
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


def _tap_kernel(offsets) -> np.ndarray:
    k = np.zeros((5, 5), np.float32)
    for dx, dy in offsets:
        k[dy + 2, dx + 2] += 1.0
    return k


#: the descriptor's sample positions as 5x5 correlation kernels (the centre weighs 2)
_KERNEL_DU = _tap_kernel(DU_OFFSETS)
_KERNEL_DV = _tap_kernel(DV_OFFSETS)


def _texture(du: np.ndarray, dv: np.ndarray, tex: np.ndarray) -> None:
    """Texture of every pixel from the Sobel maps: sum of |byte - 128| over the 16
    descriptor bytes (the centre twice); 2048 (= 16 * 128) where the descriptor is 0.

    OpenCV's SIMD ``absdiff`` and ``filter2D`` (integer weights, exact) do the sums."""
    h, w = du.shape
    a = cv2.absdiff(du, 128, dst=buffer("tex_a", (h, w), np.uint8))
    b = cv2.absdiff(dv, 128, dst=buffer("tex_b", (h, w), np.uint8))
    fa = cv2.filter2D(a, cv2.CV_16S, _KERNEL_DU, dst=buffer("tex_fa", (h, w), np.int16),
                      borderType=cv2.BORDER_CONSTANT)
    fb = cv2.filter2D(b, cv2.CV_16S, _KERNEL_DV, dst=buffer("tex_fb", (h, w), np.int16),
                      borderType=cv2.BORDER_CONSTANT)
    out = cv2.add(fa, fb, dst=tex, dtype=cv2.CV_32S)
    if out is not tex and not np.shares_memory(out, tex):
        tex[...] = out
    bd = BORDER
    tex[:bd] = 2048
    tex[h - bd:] = 2048
    tex[:, :bd] = 2048
    tex[:, w - bd:] = 2048


def _assemble(du: np.ndarray, dv: np.ndarray, desc: np.ndarray) -> None:
    """Interleave the 16 shifted Sobel samples into ``desc`` (OpenCV's SIMD ``merge``
    writes the inner region in place), with zeros within ``BORDER`` px of the border."""
    h, w = du.shape
    b = BORDER
    desc[:b] = 0
    desc[h - b:] = 0
    desc[:, :b] = 0
    desc[:, w - b:] = 0
    if h <= 2 * b or w <= 2 * b:
        return
    planes = [src[b + dy:h - b + dy, b + dx:w - b + dx]
              for src, offsets in ((du, DU_OFFSETS), (dv, DV_OFFSETS)) for dx, dy in offsets]
    inner = desc[b:h - b, b:w - b]
    out = cv2.merge(planes, dst=inner)
    if out is None or not np.shares_memory(out, desc):  # OpenCV allocated a new array
        inner[...] = out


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
    _assemble(du, dv, desc)
    _texture(du, dv, tex)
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
