"""Block gradients of a disparity map (thesis 4.1.3, equations 4.1–4.3).

The thesis filters each non-overlapping block with the 5x5 kernel of equation 4.2,
columns weighted ``-1 -1 0 +1 +1``, scaled to the block (32x32 px); ∇Y uses the
transpose (top rows -1, bottom rows +1). Scaling the kernel naively (nearest
neighbour) gives 13/7/12 columns at 32 px: the kernel stops being antisymmetric and
every flat region gets a false slope. Here the kernel is scaled as two equal side
bands of ``w = round(2·B/5)`` pixels with a ``B - 2w`` zero band between them
(13/6/13 at 32 px), see :func:`kernel_bands`.

Invalid disparities (negative or non-finite) are left out of the sums. To keep the
result unbiased when a band loses pixels, each band contributes its *mean*; the
gradient is returned as the slope in disparity per pixel,

    ∇X = (mean(right band) - mean(left band)) / (w + m),
    ∇Y = (mean(bottom band) - mean(top band)) / (w + m),

which for a block with all pixels valid is the thesis' kernel response divided by
the constant ``B·w·(w + m)``; the angle θ = atan2(∇Y, ∇X) of equation 4.4 is
therefore unchanged. With holes, a band's valid pixels need not be centred in it, so a
little of the other direction's slope leaks in: 20 % random holes in a tilted ground
plane move θ by 0.01–0.05 rad (the threshold π/8 is 0.39), see the tests.

Block grid and edge blocks
--------------------------
The grid holds ``H // B`` rows and ``W // B`` columns of *full* blocks. It is anchored
at the **bottom-left** corner, because the accessible section is searched upward from
the bottom border (thesis 4.1.4): the bottom block row is always a full block. The
leftover pixels (``H mod B`` rows at the top, ``W mod B`` columns at the right, e.g. 4
columns at 1028 px) form no block of their own; they take the value of the adjacent
full block (see :func:`expand_blocks`). A strip narrower than a block would give a
gradient from a handful of pixels only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["block_grid", "block_gradients", "expand_blocks", "kernel_bands", "valid_disparity"]


def kernel_bands(block_size: int) -> tuple[int, int]:
    """Side-band and middle-band widths of the eq. 4.2 kernel scaled to ``block_size``.

    The 5-column kernel ``-1 -1 0 +1 +1`` becomes ``w`` columns of -1, ``m`` of 0 and
    ``w`` of +1 with ``w = round(2·B/5)`` (half up) and ``m = B - 2w``: antisymmetric
    at every size.

    Examples
    --------
    >>> kernel_bands(32), kernel_bands(16), kernel_bands(5)
    ((13, 6), (6, 4), (2, 1))
    """
    b = int(block_size)
    if b < 2:
        raise ValueError(f"block_size must be at least 2, got {block_size}")
    w = (4 * b + 5) // 10  # round(2b/5), halves up, in integers
    return w, b - 2 * w


def block_grid(shape: tuple[int, int], block_size: int) -> tuple[int, int, int]:
    """Block grid of an image: ``(row0, n_rows, n_cols)``.

    Full blocks only, anchored at the bottom-left corner: block row ``i`` covers image
    rows ``row0 + i·B ... row0 + (i+1)·B - 1`` and ``row0 = H mod B``.

    Examples
    --------
    >>> block_grid((768, 1028), 32)
    (0, 24, 32)
    >>> block_grid((100, 70), 32)
    (4, 3, 2)
    """
    h, w = int(shape[0]), int(shape[1])
    b = int(block_size)
    ny, nx = h // b, w // b
    if ny == 0 or nx == 0:
        raise ValueError(f"disparity map {h}x{w} is smaller than one {b}x{b} block")
    return h - ny * b, ny, nx


def valid_disparity(disparity: np.ndarray) -> np.ndarray:
    """Mask of valid disparities: finite and ``>= 0`` (ELAS marks invalid ones -10)."""
    d = np.asarray(disparity)
    return (d >= 0) & (d < np.inf)


def block_gradients(disparity: np.ndarray, block_size: int = 32,
                    min_valid_fraction: float = 0.5
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """∇X and ∇Y per block with the antisymmetric scaled kernel of eq. 4.2/4.3.

    Parameters
    ----------
    disparity : ndarray, shape (H, W)
        Disparity map; values ``< 0`` or non-finite are invalid and excluded.
    block_size : int
        Block edge ``B`` in pixels (thesis: 32).
    min_valid_fraction : float
        A block with fewer valid pixels than this fraction of ``B²``, or with an empty
        side band, gets ``NaN`` gradients (the caller treats it as an obstacle).

    Returns
    -------
    gx, gy : ndarray, shape (H // B, W // B), float64
        Band-mean differences divided by the band-centre distance ``w + m`` (slope in
        disparity per pixel); see the module notes. ``NaN`` for rejected blocks.
    valid_fraction : ndarray, same shape
        Fraction of valid pixels per block.

    Examples
    --------
    >>> y, x = np.mgrid[0:64, 0:64].astype(np.float32)
    >>> gx, gy, vf = block_gradients(10 + 0.25 * y, 32)   # ground-like: d grows downward
    >>> gx.tolist(), gy.tolist()
    ([[0.0, 0.0], [0.0, 0.0]], [[0.25, 0.25], [0.25, 0.25]])
    """
    d = np.asarray(disparity)
    if d.ndim != 2:
        raise ValueError(f"disparity must be 2-D, got shape {d.shape}")
    if not np.issubdtype(d.dtype, np.floating):
        d = d.astype(np.float32)
    b = int(block_size)
    w, m = kernel_bands(b)
    r0, ny, nx = block_grid(d.shape, b)
    sub = d[r0:, : nx * b]
    # Fast mask: NaN and -inf fail ``>= 0`` and ``fmax`` turns them (and negatives) into 0;
    # +inf passes both and is caught below by a non-finite sum.
    valid = sub >= 0
    all_valid = bool(valid.all())
    s_top, s_mid, s_bottom = _band_column_sums(sub if all_valid else np.fmax(sub, 0),
                                               ny, nx, b, w)
    if not (np.isfinite(s_top).all() and np.isfinite(s_mid).all()
            and np.isfinite(s_bottom).all()):
        valid = (sub >= 0) & (sub < np.inf)
        all_valid = False
        s_top, s_mid, s_bottom = _band_column_sums(np.where(valid, sub, 0), ny, nx, b, w)
    col = (s_top + s_mid + s_bottom).reshape(ny, nx, b)   # column profile of each block
    sl = col[:, :, :w].sum(axis=2)
    sr = col[:, :, b - w:].sum(axis=2)
    st = s_top.reshape(ny, nx, b).sum(axis=2)
    sb = s_bottom.reshape(ny, nx, b).sum(axis=2)

    if all_valid:
        n = float(w * b)
        gx = (sr / n - sl / n) / (w + m)
        gy = (sb / n - st / n) / (w + m)
        return gx, gy, np.ones((ny, nx))

    c_top, c_mid, c_bottom = _band_column_sums(valid.view(np.uint8), ny, nx, b, w)
    ccol = (c_top + c_mid + c_bottom).reshape(ny, nx, b)
    n_left = ccol[:, :, :w].sum(axis=2)
    n_right = ccol[:, :, b - w:].sum(axis=2)
    n_top = c_top.reshape(ny, nx, b).sum(axis=2)
    n_bottom = c_bottom.reshape(ny, nx, b).sum(axis=2)
    frac = ccol.sum(axis=2) / float(b * b)
    ok = ((frac >= min_valid_fraction) & (n_left > 0) & (n_right > 0)
          & (n_top > 0) & (n_bottom > 0))
    with np.errstate(invalid="ignore", divide="ignore"):
        gx = (sr / np.maximum(n_right, 1) - sl / np.maximum(n_left, 1)) / (w + m)
        gy = (sb / np.maximum(n_bottom, 1) - st / np.maximum(n_top, 1)) / (w + m)
    gx[~ok] = np.nan
    gy[~ok] = np.nan
    return gx, gy, frac


def _band_column_sums(vals: np.ndarray, ny: int, nx: int, b: int, w: int
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-column sums of the top band, middle band and bottom band rows of each block row.

    Each is an ``(ny, nx·b)`` array; reductions run over the slow axis only, which numpy
    vectorises (adding whole image rows), so one pass over the map gives both profiles.
    """
    v = vals.reshape(ny, b, nx * b)
    # counts: uint16 accumulators suffice for up to 65535 rows per band (and are faster)
    acc = (np.uint16 if b < 65536 else np.int64) if v.dtype == np.uint8 else None
    top = v[:, :w, :].sum(axis=1, dtype=acc)
    mid = v[:, w:b - w, :].sum(axis=1, dtype=acc)
    bottom = v[:, b - w:, :].sum(axis=1, dtype=acc)
    cast = np.int64 if acc is not None else np.float64
    return top.astype(cast), mid.astype(cast), bottom.astype(cast)


def expand_blocks(values: np.ndarray, shape: tuple[int, int], block_size: int) -> np.ndarray:
    """Per-block values at pixel resolution, with the edge strips as documented above.

    The ``H mod B`` top rows copy the first block row, the ``W mod B`` right columns
    copy the last block column.

    Examples
    --------
    >>> expand_blocks(np.array([[1, 2]]), (3, 5), 2)
    array([[1, 1, 2, 2, 2],
           [1, 1, 2, 2, 2],
           [1, 1, 2, 2, 2]])
    """
    v = np.asarray(values)
    h, w = int(shape[0]), int(shape[1])
    b = int(block_size)
    r0, ny, nx = block_grid((h, w), b)
    if v.shape != (ny, nx):
        raise ValueError(f"block values of shape {v.shape} do not fit a {h}x{w} map with "
                         f"{b}px blocks ({ny}x{nx})")
    out = np.empty((h, w), dtype=v.dtype)
    core = out[r0:, : nx * b].reshape(ny, b, nx, b)
    core[...] = v[:, None, :, None]
    if r0:
        out[:r0, : nx * b] = out[r0, : nx * b]
    if w > nx * b:
        out[:, nx * b:] = out[:, nx * b - 1: nx * b]
    return out
