"""Stage 9: dense matching with the triangulation prior (Geiger et al. 2010, sec. 3.2-3.3).

Every pixel inside a triangle takes the disparity that minimises

    E(d) = SAD(f_l(u, v), f_r(u - d, v)) + P(|d - d_p|),
    P(delta) = trunc((-log(gamma + exp(-delta^2 / (2 sigma^2))) + log(gamma)) / beta),

over the plane candidates ``|d - d_p| <= max(ceil(sigma*sradius), 2)`` around the
truncated plane disparity ``d_p = int(a*u + b*v + c)`` (float32; prior added) and the grid-vector
candidates of the pixel's cell outside that window (no prior). This is the paper's
energy (eq. 6) divided by beta with its constant removed; the prior is an integer table
(truncated towards zero), so costs compare exactly. A plane this steep
along the rows, in this image's coordinates or the other image's, gets no prior: its
plane candidates cost the descriptor SAD alone (``Params.prior_max_slope``). Pixels and
match targets closer than ``Params.match_border`` px to the left/right image border are
not matched (both measured on the oracle: reference behaviour).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import _layer  # noqa: F401 - numba's threading layer before any kernel runs
from ._simd import sad16


@nb.njit(nogil=True, cache=True, inline="always")
def _cross(u, pa, qa, pb, qb, lo, hi):
    """(lo, hi) widened by where column u meets the edge (pa, qa)-(pb, qb), if it does."""
    if pa == pb:
        if u == pa:
            lo = min(lo, min(qa, qb))
            hi = max(hi, max(qa, qb))
    elif min(pa, pb) <= u <= max(pa, pb):
        q = qa + (qb - qa) * (u - pa) / (pb - pa)
        lo = min(lo, q)
        hi = max(hi, q)
    return lo, hi


@nb.njit(nogil=True, cache=True)
def _rasterize(verts, triangles, sh, height, width, out):
    """Index of the triangle covering each pixel (sub*ov, sub*ou) (-1: none; later win).

    Column u of a triangle covers the rows floor(lo) <= v < floor(hi) between its edges,
    for ceil(u_min) <= u < ceil(u_max) (the pixel rule measured on the oracle's hulls).
    Only the columns and rows that are multiples of ``2**sh`` are computed.
    """
    oh, ow = out.shape
    sub = 1 << sh  # (shifts, not divisions, in the loops)
    out[:] = -1
    # each column's first and last output row, then the rows written one at a time
    # (contiguous masked stores: a column-wise loop becomes slow scatters)
    cfirst = np.empty(ow, np.int64)
    clast = np.empty(ow, np.int64)
    for t in range(triangles.shape[0]):
        u0 = verts[triangles[t, 0], 0]
        v0 = verts[triangles[t, 0], 1]
        u1 = verts[triangles[t, 1], 0]
        v1 = verts[triangles[t, 1], 1]
        u2 = verts[triangles[t, 2], 0]
        v2 = verts[triangles[t, 2], 1]
        ua = max(0, int(math.ceil(min(u0, min(u1, u2)))))
        ub = min(width - 1, int(math.ceil(max(u0, max(u1, u2)))) - 1)
        oua = (ua + sub - 1) >> sh
        oub = min(ow - 1, ub >> sh)
        if oua > oub:
            continue
        rfirst = oh
        rlast = -1
        for ou in range(oua, oub + 1):
            u = ou << sh
            lo = 1e30
            hi = -1e30
            lo, hi = _cross(u, u0, v0, u1, v1, lo, hi)
            lo, hi = _cross(u, u1, v1, u2, v2, lo, hi)
            lo, hi = _cross(u, u2, v2, u0, v0, lo, hi)
            va = max(0, int(math.floor(lo + 1e-9)))
            vb = min(height - 1, int(math.floor(hi + 1e-9)) - 1)
            f = (va + sub - 1) >> sh
            g = min(oh - 1, vb >> sh)
            cfirst[ou] = f
            clast[ou] = g
            if f <= g:
                rfirst = min(rfirst, f)
                rlast = max(rlast, g)
        n = oub - oua + 1
        for ov in range(rfirst, rlast + 1):
            _fill_row(out[ov, oua:oub + 1], cfirst[oua:oub + 1], clast[oua:oub + 1], n, ov, t)


@nb.njit(nogil=True, cache=True, inline="always")
def _fill_row(row, first, last, n, ov, t):
    for c in range(n):
        if first[c] <= ov and ov <= last[c]:
            row[c] = t


def rasterize(verts, triangles, width: int, height: int, out=None, sub: int = 1) -> np.ndarray:
    """Index of the triangle that covers each pixel (-1: none; later triangles win).

    Column u of a triangle covers the rows floor(lo) <= v < floor(hi) between its edges,
    for ceil(u_min) <= u < ceil(u_max) (the pixel rule measured on the oracle's hulls).
    With ``sub`` = 2 (subsampling) only the pixels that dense matching reads are computed:
    the map is ``(height // 2, width // 2)`` and its pixel (i, j) is the pixel (2i, 2j).
    ``out``, if given, is a C-contiguous int32 buffer of at least that many elements.
    """
    oh, ow = height // sub, width // sub
    if out is None or out.size < oh * ow:
        out = np.empty((oh, ow), np.int32)
    elif not out.flags.c_contiguous:
        raise ValueError("rasterize: out must be a C-contiguous buffer")
    else:
        out = out.reshape(-1)[:oh * ow].reshape(oh, ow)
    if sub not in (1, 2):
        raise ValueError(f"rasterize: sub must be 1 or 2, got {sub}")
    _rasterize(np.ascontiguousarray(verts, np.float64), np.ascontiguousarray(triangles),
               sub - 1, height, width, out)
    return out


@nb.njit(nogil=True, cache=True, inline="always")
def _grid_run(src, dst, ia, step, cand, cell, k, ncand, last, best, bd):
    """Cost the cell's grid candidates ``cand[cell, k:]`` (ascending) up to disparity
    ``last``; return the next index and the best cost and disparity so far."""
    while k < ncand:
        d = cand[cell, k]
        if d > last:
            break
        c = sad16(src, ia, dst, ia + d * step)
        if c < best:
            best = c
            bd = d
        k += 1
    return k, best, bd


@nb.njit(nogil=True, cache=True, parallel=True)
def _dense(src, dst, tex, tri, tsub, planes, cand, counts, gw, gh, grid_size, sign, dmin,
           dmax, radius, prior, match_texture, sub, border, max_slope, out):
    h, w, _ = src.shape
    oh, ow = out.shape
    # ptab[0, d - d_p + radius]: the prior of a plane candidate; ptab[1]: none (steep plane)
    ptab = np.zeros((2, 2 * radius + 1), np.int64)
    for o in range(2 * radius + 1):
        ptab[0, o] = prior[abs(o - radius)]
    steep = np.empty(planes.shape[0], np.int64)
    for t in range(planes.shape[0]):
        # the same plane in the other image's columns u' = u + sign*d has slope a / (1 + sign*a)
        a = planes[t, 0]
        den = 1.0 + sign * a
        steep[t] = abs(a) >= max_slope or den == 0.0 or abs(a / den) >= max_slope
    step = sign * 16  # bytes from the target of disparity d to that of d + 1
    # matched pixels: border <= u < w - border, i.e. ou in [oa, ob)
    oa = min(ow, (border + sub - 1) // sub)
    ob = max(oa, min(ow, (w - border + sub - 1) // sub))
    for ov in nb.prange(oh):
        v = ov * sub
        row = v * w
        gv = v // grid_size
        for ou in range(ow):
            out[ov, ou] = -10.0
        # the pixel's cell column gu (gu * grid_size <= u < gend), kept without a division
        gu = (oa * sub) // grid_size
        gend = (gu + 1) * grid_size
        for ou in range(oa, ob):
            u = ou * sub
            while u >= gend:
                gu += 1
                gend += grid_size
            t = tri[ov * tsub, ou * tsub]
            if t < 0 or (match_texture > 0 and tex[v, u] < match_texture):
                continue
            ia = (row + u) * 16
            best = np.int64(1) << 40
            bd = -1
            # single precision, as the oracle shows (planes through integer disparities
            # often hit integers exactly, where the rounding decides the truncation)
            dp = int(planes[t, 0] * np.float32(u) + planes[t, 1] * np.float32(v) + planes[t, 2])
            lo = max(dmin, dp - radius)
            hi = min(dmax, dp + radius)
            # with d >= 0 and border <= u < w - border, the match target u + sign*d stays
            # inside [border, w - border) exactly for d <= dtop
            dtop = u - border if sign < 0 else w - border - 1 - u
            if gu < gw and gv < gh:
                # the grid candidates (ascending) below the plane window, then those above
                # it: the ones inside it are tested once, with the prior, below
                cell = gv * gw + gu
                ncand = counts[cell]
                k, best, bd = _grid_run(src, dst, ia, step, cand, cell, 0, ncand,
                                        min(lo - 1, dtop), best, bd)
                while k < ncand and cand[cell, k] <= hi:
                    k += 1
                k, best, bd = _grid_run(src, dst, ia, step, cand, cell, k, ncand, dtop,
                                        best, bd)
            pt = steep[t]
            for d in range(lo, min(hi, dtop) + 1):
                c = sad16(src, ia, dst, ia + d * step) + ptab[pt, d - dp + radius]
                if c < best:
                    best = c
                    bd = d
            if bd >= 0:
                out[ov, ou] = bd


def prior_table(params, radius: int) -> np.ndarray:
    """The prior of integer offsets 0..radius from the plane, in SAD units.

    ``P(delta) = trunc((-log(gamma + exp(-delta^2 / (2 sigma^2))) + log(gamma)) / beta)``:
    truncated towards zero to an integer, as the oracle shows (rounding, or keeping a
    fraction, lowers the agreement on every pair).
    """
    delta = np.arange(radius + 1, dtype=np.float64)
    p = (np.log(params.gamma) - np.log(params.gamma + np.exp(-delta**2 / (2 * params.sigma**2))))
    return np.trunc(p / params.beta).astype(np.int64)


def dense_match(desc_src, desc_dst, tex_src, tri_map, plane_abc, grid_vector, params,
                right: bool = False, out=None) -> np.ndarray:
    """Dense disparity map of one image (left, or right with ``right=True``).

    ``tri_map`` gives each pixel's triangle (full size, or with ``subsampling`` the
    half-size map of ``rasterize(..., sub=2)``), ``plane_abc`` each triangle's plane in
    this image's coordinates. With ``subsampling`` only every second pixel and row is
    matched. Pixels outside every triangle, or with texture below ``match_texture``, are -10.
    """
    radius = max(math.ceil(params.sigma * params.sradius), 2)
    sub = 2 if params.subsampling else 1
    h, w = tex_src.shape
    if out is None:
        out = np.empty((h // sub, w // sub), np.float32)
    if tri_map.shape == (h, w):
        tsub = sub
    elif tri_map.shape == out.shape:
        tsub = 1
    else:
        raise ValueError(f"dense_match: triangle map of shape {tri_map.shape}, expected "
                         f"{(h, w)} or {out.shape}")
    cand, counts, gw, gh = grid_vector
    _dense(desc_src, desc_dst, tex_src, tri_map, tsub,
           np.ascontiguousarray(plane_abc, np.float32), cand, counts, gw, gh, params.grid_size,
           1 if right else -1, params.disp_min, params.disp_max, radius,
           prior_table(params, radius), params.match_texture, sub, params.match_border,
           params.prior_max_slope, out)
    return out
