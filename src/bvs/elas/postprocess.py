"""Stages 10-14: left/right check, speckles, gaps, adaptive mean and median.

All functions work on float32 maps where invalid pixels are negative (-10) and
return new arrays.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import _layer  # noqa: F401 - numba's threading layer before any kernel runs
from ._workspace import buffer

INVALID = np.float32(-10.0)
#: rows (horizontal passes) and columns (vertical passes) next to the border that the
#: adaptive mean and the median leave out of their temporary map (reference behaviour,
#: ``shared/data/elas/set2/README.md``): those entries stay 0 and enter the other pass.
FILTER_BORDER = 3


@nb.njit(nogil=True, cache=True, parallel=True)
def _lr(d1, d2, threshold, inv_scale, sign):
    h, w = d1.shape
    out = d1.copy()
    for v in nb.prange(h):
        for u in range(w):
            d = d1[v, u]
            if d < 0:
                continue
            # d * 0.5 is d / 2 exactly, without a division per pixel
            u2 = int(np.floor(u + sign * (d * inv_scale) + 0.5))
            if u2 < 0 or u2 >= w:
                out[v, u] = INVALID
                continue
            e = d2[v, u2]
            if e < 0 or abs(e - d) > threshold:
                out[v, u] = INVALID
    return out


def left_right_check(d1: np.ndarray, d2: np.ndarray, threshold: float,
                     subsampling: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Stage 10: invalidate pixels whose match in the other map disagrees.

    ``D1(u, v)`` survives when ``|D2(u - D1(u, v), v) - D1(u, v)| <= threshold``, and
    ``D2`` likewise with ``u + D2``. (With subsampling the column offset is ``d/2``.)

    Examples
    --------
    >>> a = np.full((1, 6), 2, np.float32); b = a.copy(); b[0, 1] = 9
    >>> left_right_check(a, b, 2)[0].tolist()
    [[-10.0, -10.0, 2.0, -10.0, 2.0, 2.0]]
    """
    inv = 0.5 if subsampling else 1.0
    return (_lr(d1, d2, float(threshold), inv, -1.0), _lr(d2, d1, float(threshold), inv, 1.0))


@nb.njit(nogil=True, cache=True)
def _root(parent, r):
    # path halving
    while parent[r] != r:
        parent[r] = parent[parent[r]]
        r = parent[r]
    return r


@nb.njit(nogil=True, cache=True)
def _speckle_band(d, out, v0, v1, sim, parent, start, length, first, last):
    """Runs of rows ``v0 .. v1-1`` (ids from ``v0 * w``: at most one per pixel), joined
    to the runs above them; the band's rows are copied to ``out`` and the run labels of
    its first and last row kept for the seams. Returns the number of runs."""
    w = d.shape[1]
    labels = np.empty((2, w), np.int32)  # run of each pixel in this row and the one above
    cur = labels[0]
    prev = labels[1]
    base = v0 * w
    nr = base
    for v in range(v0, v1):
        row = d[v]
        orow = out[v]
        for u in range(w):
            orow[u] = row[u]
        u = 0
        while u < w:
            x = row[u]
            if x < 0:
                cur[u] = -1
                u += 1
                continue
            # a pixel that is not negative is a segment member; NaN joins nothing
            r = nr
            nr += 1
            parent[r] = r
            start[r] = v * w + u
            u0 = u
            cur[u] = r
            u += 1
            while u < w:
                y = row[u]
                if not (y >= 0 and x >= 0 and abs(y - x) <= sim):
                    break
                cur[u] = r
                x = y
                u += 1
            length[r] = u - u0
        if v > v0:
            _join_rows(d[v], d[v - 1], cur, prev, sim, parent)
        if v == v0:
            for u in range(w):
                first[u] = cur[u]
        if v == v1 - 1:
            for u in range(w):
                last[u] = cur[u]
        cur, prev = prev, cur
    return nr - base


@nb.njit(nogil=True, cache=True)
def _join_rows(row, up, cur, prev, sim, parent):
    la = -1
    lb = -1
    for u in range(row.shape[0]):
        a = cur[u]
        b = prev[u]
        if a < 0 or b < 0 or (a == la and b == lb):
            continue
        p = row[u]
        q = up[u]
        if p >= 0 and q >= 0 and abs(p - q) <= sim:
            la = a
            lb = b
            ra = _root(parent, a)
            rb = _root(parent, b)
            if ra != rb:  # the older run is the root
                if ra < rb:
                    parent[rb] = ra
                else:
                    parent[ra] = rb


@nb.njit(nogil=True, cache=True)
def _speckle_finish(d, out, bounds, counts, firsts, lasts, sim, size, parent, start, length,
                    total):
    """Join the bands' runs across the seams, sum the segment sizes at the roots and
    clear the runs of the small segments."""
    w = d.shape[1]
    nbands = counts.shape[0]
    for b in range(1, nbands):
        v = bounds[b]
        _join_rows(d[v], d[v - 1], firsts[b], lasts[b - 1], sim, parent)
    for b in range(nbands):
        for r in range(bounds[b] * w, bounds[b] * w + counts[b]):
            total[r] = 0
    for b in range(nbands):
        for r in range(bounds[b] * w, bounds[b] * w + counts[b]):
            rr = _root(parent, r)
            parent[r] = rr
            total[rr] += length[r]
    flat = out.ravel()
    for b in range(nbands):
        for r in range(bounds[b] * w, bounds[b] * w + counts[b]):
            if total[parent[r]] < size:
                s0 = start[r]
                for k in range(s0, s0 + length[r]):
                    flat[k] = INVALID


@nb.njit(nogil=True, cache=True, parallel=True)
def _speckles(d, sim, size, parent, start, length, total, nbands):
    """Connected segments by runs: each row's runs of similar valid neighbours are
    joined to the runs above them with union-find, in ``nbands`` bands of rows at once
    and then across the seams (:func:`_speckle_finish`)."""
    h, w = d.shape
    out = np.empty_like(d)
    nbands = max(1, min(nbands, h))
    bounds = np.empty(nbands + 1, np.int64)
    for b in range(nbands + 1):
        bounds[b] = h * b // nbands
    counts = np.zeros(nbands, np.int64)
    firsts = np.empty((nbands, w), np.int32)
    lasts = np.empty((nbands, w), np.int32)
    for b in nb.prange(nbands):
        counts[b] = _speckle_band(d, out, bounds[b], bounds[b + 1], sim, parent, start,
                                  length, firsts[b], lasts[b])
    _speckle_finish(d, out, bounds, counts, firsts, lasts, sim, size, parent, start, length,
                    total)
    return out


def speckle_scratch(shape: tuple[int, int], key: int = 0) -> tuple[np.ndarray, ...]:
    """This thread's scratch arrays for :func:`remove_speckles` of a map of ``shape``
    (``key`` tells apart maps processed at the same time, e.g. in a helper thread)."""
    n = shape[0] * shape[1]
    return (buffer(f"speckle_parent_{key}", (n,), np.int32),
            buffer(f"speckle_start_{key}", (n,), np.int32),
            buffer(f"speckle_length_{key}", (n,), np.int32),
            buffer(f"speckle_total_{key}", (n,), np.int32))


def remove_speckles(d: np.ndarray, sim_threshold: float, size: int,
                    scratch: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """Stage 11: invalidate 4-connected segments smaller than ``size`` pixels.

    Neighbours belong to one segment when both are valid and their disparities differ by
    at most ``sim_threshold``. The segments are found from runs: horizontal runs of
    such neighbours, joined to the runs above with union-find (the same segments as a
    flood fill, at a fraction of its memory traffic). ``scratch`` (from
    :func:`speckle_scratch`) is kept between calls: fresh pages cost more than the
    labelling itself.

    Examples
    --------
    >>> d = np.full((5, 5), 3, np.float32); d[2, 2] = 9
    >>> remove_speckles(d, 1, 2)[2].tolist()
    [3.0, 3.0, -10.0, 3.0, 3.0]
    """
    d = np.ascontiguousarray(d, np.float32)
    parent, start, length, total = scratch if scratch is not None else speckle_scratch(d.shape)
    return _speckles(d, float(sim_threshold), int(size), parent, start, length, total,
                     nb.get_num_threads())


@nb.njit(nogil=True, cache=True, inline="always")
def _fill_line(line, n, width, extrapolate):
    # interior runs of at most ``width`` px, however long ``width`` is
    last = -1
    for i in range(n):
        if line[i] >= 0:
            if last >= 0 and 0 < i - last - 1 <= width:
                a = line[last]
                b = line[i]
                f = (a + b) / 2 if abs(a - b) < 3 else min(a, b)
                for j in range(last + 1, i):
                    line[j] = f
            last = i
    if extrapolate and last >= 0:
        # border runs: at most ``width`` px outward from the first / last valid pixel
        first = 0
        while line[first] < 0:
            first += 1
        for j in range(max(0, first - width), first):
            line[j] = line[first]
        for j in range(last + 1, min(n, last + 1 + width)):
            line[j] = line[last]


@nb.njit(nogil=True, cache=True)
def _fill_columns(out, u0, n, width, extrapolate):
    """_fill_line on columns ``u0 .. u0+n-1``: the rows are swept in order, keeping each
    column's last valid row, so that the map is read row by row (no transposition)."""
    h = out.shape[0]
    last = np.full(n, -1, np.int64)
    for v in range(h):
        row = out[v]
        for k in range(n):
            x = row[u0 + k]
            if x >= 0:
                lv = last[k]
                if lv >= 0 and 0 < v - lv - 1 <= width:
                    a = out[lv, u0 + k]
                    f = (a + x) / 2 if abs(a - x) < 3 else min(a, x)
                    for j in range(lv + 1, v):
                        out[j, u0 + k] = f
                last[k] = v
    if extrapolate:
        for k in range(n):
            lv = last[k]
            if lv < 0:
                continue
            fv = 0  # as _fill_line's: the first that is not negative
            while out[fv, u0 + k] < 0:
                fv += 1
            x = out[fv, u0 + k]
            for j in range(max(0, fv - width), fv):
                out[j, u0 + k] = x
            x = out[lv, u0 + k]
            for j in range(lv + 1, min(h, lv + 1 + width)):
                out[j, u0 + k] = x


@nb.njit(nogil=True, cache=True, parallel=True)
def _gaps(d, width, extrapolate):
    h, w = d.shape
    out = np.empty_like(d)
    for v in nb.prange(h):
        row = out[v]
        src = d[v]
        for u in range(w):
            row[u] = src[u]
        _fill_line(row, w, width, extrapolate)
    for b in nb.prange((w + 63) // 64):
        _fill_columns(out, b * 64, min(w, b * 64 + 64) - b * 64, width, extrapolate)
    return out


def interpolate_gaps(d: np.ndarray, gap_width: int, extrapolate: bool = False) -> np.ndarray:
    """Stage 12: fill invalid runs of at most ``gap_width`` pixels, rows then columns.

    A run between valid values a and b becomes (a+b)/2 when |a - b| < 3, else min(a, b),
    whatever its length (MIDDLEBURY's 5000 fills every interior run; reference behaviour,
    ``shared/data/elas/set2/README.md``). With ``extrapolate`` (``add_corners``) the
    ``gap_width`` pixels next to the first and last valid pixel of a line take its value
    (border runs longer than ``gap_width`` keep their outer part invalid, as the thesis
    preset's references show: ``gap_width`` 30 leaves the columns ``0 .. first - 31``).

    Examples
    --------
    >>> d = np.array([[2, -10, -10, 4, -10, 9]], np.float32)
    >>> interpolate_gaps(d, 2).tolist()
    [[2.0, 3.0, 3.0, 4.0, 4.0, 9.0]]
    >>> interpolate_gaps(np.array([[-10, -10, -10, 5]], np.float32), 2, True).tolist()
    [[-10.0, 5.0, 5.0, 5.0]]
    """
    width = int(gap_width)
    return _gaps(np.ascontiguousarray(d, np.float32), width, bool(extrapolate))


#: tap offsets of the 8-tap adaptive mean (reference behaviour, measured on the oracle);
#: compile-time constants, so that the tap loop unrolls and the pixel loop vectorises
AMEAN_TAPS = (-4, 3)
_LO, _HI = AMEAN_TAPS


@nb.njit(nogil=True, cache=True, inline="always")
def _amean_taps(src, i, step, c, near, far):
    # branch-free; the taps are summed in order and an invalid one adds exactly 0. The
    # weights (0, 1, 2) and their compares are exact in single precision (16 lanes); the
    # sum stays double, as the reference's
    sw = np.float32(0.0)
    s = 0.0
    for k in range(_LO, _HI + 1):
        x = src[i + k * step]
        delta = abs(x - c)
        wgt = np.float32((delta < near) + (delta < far)) if x >= 0 else np.float32(0.0)
        sw += wgt
        s += wgt * np.float64(x)
    return sw, s


@nb.njit(nogil=True, cache=True, parallel=True)
def _amean(d, near, far, border):
    h, w = d.shape
    near = np.float32(near)
    far = np.float32(far)
    flat = d.ravel()
    tmp = np.empty_like(d)
    tflat = tmp.ravel()
    for v in nb.prange(h):
        for u in range(w):
            tmp[v, u] = 0.0 if d[v, u] >= 0 else d[v, u]
        if border <= v < h - border:
            for u in range(-_LO, w - _HI):
                i = v * w + u
                c = flat[i]
                sw, s = _amean_taps(flat, i, 1, c, near, far)
                if c >= 0:
                    tflat[i] = s / sw if sw > 0 else c
    out = d.copy()
    oflat = out.ravel()
    for v in nb.prange(-_LO, h - _HI):
        for u in range(border, w - border):
            i = v * w + u
            c = tflat[i]
            sw, s = _amean_taps(tflat, i, w, c, near, far)
            if c >= 0:
                oflat[i] = s / sw if sw > 0 else c
    return out


def adaptive_mean(d: np.ndarray, near: float = 2.0, far: float = 8.0) -> np.ndarray:
    """Stage 13: separable 8-tap adaptive mean, as the reference computes it.

    A horizontal pass writes ``sum(w_k d_k) / sum(w_k)`` over the taps ``k = -4..3`` of
    each valid pixel's row into a temporary map, with the weight of a valid neighbour
    ``w = [|d_k - d_0| < near] + [|d_k - d_0| < far]`` (2, 1 or 0; the defaults are
    ``Params.amean_near`` / ``amean_far``). It covers rows ``3 .. H-4`` and columns
    ``4 .. W-4``; the temporary map's other valid pixels are 0, its invalid ones -10. A
    vertical pass over that map (rows ``4 .. H-4``, columns ``3 .. W-4``) gives the
    output; the pixels outside keep their input value. So column 3 of a valid map becomes
    0, and the zero rows enter the windows of the rows next to them (reference behaviour,
    ``shared/data/elas/set2/README.md``; only maps with valid border pixels, i.e. with
    ``add_corners``, notice). The weights were measured on the oracle (applying this filter
    to the reference's raw right map reproduces its post-processed one exactly);
    reference/elas.md's ``max(0, 4 - |delta|)`` does not. Invalid pixels neither change
    nor contribute.

    Examples
    --------
    >>> d = np.full((20, 20), 5, np.float32); d[10, 10] = 6
    >>> bool(5 < adaptive_mean(d)[10, 10] < 6), float(adaptive_mean(d)[10, 3])
    (True, 0.0)
    """
    return _amean(np.ascontiguousarray(d, np.float32), float(near), float(far), FILTER_BORDER)


@nb.njit(nogil=True, cache=True, inline="always")
def _median_at(src, i, step, r, buf):
    m = 0
    for j in range(-r, r + 1):
        x = src[i + j * step]
        if x >= 0:
            k = m  # insertion sort
            while k > 0 and buf[k - 1] > x:
                buf[k] = buf[k - 1]
                k -= 1
            buf[k] = x
            m += 1
    return buf[m // 2]


@nb.njit(nogil=True, cache=True, parallel=True)
def _median(d, r):
    h, w = d.shape
    flat = d.ravel()
    tmp = np.zeros_like(d)
    for v in nb.prange(r, h - r):
        buf = np.empty(2 * r + 1, np.float32)
        for u in range(w):
            c = d[v, u]
            if c < 0 or u < r or u >= w - r:
                tmp[v, u] = c
            else:
                tmp[v, u] = _median_at(flat, v * w + u, 1, r, buf)
    out = d.copy()
    tflat = tmp.ravel()
    for v in nb.prange(r, h - r):
        buf = np.empty(2 * r + 1, np.float32)
        for u in range(r, w - r):
            if d[v, u] >= 0:
                out[v, u] = _median_at(tflat, v * w + u, w, r, buf)
    return out


_INF = np.float32(np.inf)


@nb.njit(nogil=True, cache=True, inline="always")
def _median7(src, i, step):
    """Median of the valid ones of 7 taps: invalid ones become +inf, a 16-comparator
    sorting network (branch-free, so the pixel loop vectorises) puts the m valid values
    first, and the one at m // 2 is the value the insertion sort of :func:`_median_at`
    picks (m >= 1 where it is used)."""
    x0 = src[i - 3 * step]
    x1 = src[i - 2 * step]
    x2 = src[i - step]
    x3 = src[i]
    x4 = src[i + step]
    x5 = src[i + 2 * step]
    x6 = src[i + 3 * step]
    m = (np.int32(x0 >= 0) + np.int32(x1 >= 0) + np.int32(x2 >= 0) + np.int32(x3 >= 0)
         + np.int32(x4 >= 0) + np.int32(x5 >= 0) + np.int32(x6 >= 0))
    x0 = x0 if x0 >= 0 else _INF
    x1 = x1 if x1 >= 0 else _INF
    x2 = x2 if x2 >= 0 else _INF
    x3 = x3 if x3 >= 0 else _INF
    x4 = x4 if x4 >= 0 else _INF
    x5 = x5 if x5 >= 0 else _INF
    x6 = x6 if x6 >= 0 else _INF
    x0, x6 = min(x0, x6), max(x0, x6)
    x2, x3 = min(x2, x3), max(x2, x3)
    x4, x5 = min(x4, x5), max(x4, x5)
    x0, x2 = min(x0, x2), max(x0, x2)
    x1, x4 = min(x1, x4), max(x1, x4)
    x3, x6 = min(x3, x6), max(x3, x6)
    x0, x1 = min(x0, x1), max(x0, x1)
    x2, x5 = min(x2, x5), max(x2, x5)
    x3, x4 = min(x3, x4), max(x3, x4)
    x1, x2 = min(x1, x2), max(x1, x2)
    x4, x6 = min(x4, x6), max(x4, x6)
    x2, x3 = min(x2, x3), max(x2, x3)
    x4, x5 = min(x4, x5), max(x4, x5)
    x1, x2 = min(x1, x2), max(x1, x2)
    x3, x4 = min(x3, x4), max(x3, x4)
    x5, x6 = min(x5, x6), max(x5, x6)
    k = m // 2
    out = x0
    out = x1 if k == 1 else out
    out = x2 if k == 2 else out
    out = x3 if k == 3 else out
    return out


@nb.njit(nogil=True, cache=True, parallel=True)
def _median_7(d):
    # _median for 7 taps (the reference's), with the sorting network
    r = 3
    h, w = d.shape
    flat = d.ravel()
    tmp = np.zeros_like(d)
    tflat = tmp.ravel()
    for v in nb.prange(r, h - r):
        i0 = v * w
        for u in range(min(r, w)):
            tflat[i0 + u] = flat[i0 + u]
        for u in range(r, w - r):
            c = flat[i0 + u]
            m = _median7(flat, i0 + u, 1)
            tflat[i0 + u] = c if c < 0 else m
        for u in range(max(r, w - r), w):
            tflat[i0 + u] = flat[i0 + u]
    out = d.copy()
    oflat = out.ravel()
    for v in nb.prange(r, h - r):
        i0 = v * w
        for u in range(r, w - r):
            c = flat[i0 + u]
            m = _median7(tflat, i0 + u, w)
            oflat[i0 + u] = m if c >= 0 else c
    return out


def median(d: np.ndarray, taps: int = 7) -> np.ndarray:
    """Stage 14: separable median (rows, then columns) over the valid pixels of a window.

    As the reference computes it: the row pass writes the median of each valid pixel's
    ``taps`` row neighbours into a temporary map that starts at 0, for the rows and
    columns ``r .. H-1-r`` / ``r .. W-1-r`` (``r = taps // 2``); the column pass takes,
    for the valid pixels of that range, the median of the temporary map's column window.
    So rows 3, 4 and 5 see 3, 2 and 1 zero rows (row 3 becomes the minimum of the row
    medians of rows 3..6), and likewise at the bottom; the pixels outside keep their
    value. This reproduces every MIDDLEBURY reference map of both oracle sets bit-exactly
    from the reference's own unfiltered map (``shared/data/elas/set2/README.md``).

    Examples
    --------
    >>> d = np.full((16, 16), 4, np.float32); d[8, 8] = 9; d[6, 5:12] = 2
    >>> m = median(d)
    >>> float(m[8, 8]), float(m[3, 8]), float(m[0, 8])
    (4.0, 2.0, 4.0)
    """
    r = taps // 2
    d = np.ascontiguousarray(d, np.float32)
    return _median_7(d) if r == 3 else _median(d, r)
