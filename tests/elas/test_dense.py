"""bvs.elas.dense against plain-Python statements of its rules, on random cases.

The kernels evaluate the candidates in a restructured order (grid candidates below and
above the plane window in two runs, a two-sided prior table, the cell column kept
without divisions, a half-size triangle map with subsampling); these references state
the rules once, pixel by pixel, as reference/elas.md and docs/elas.md give them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bvs import elas
from bvs.elas import dense, grid
from bvs.elas.descriptor import descriptor_and_texture


def _ref_rasterize(verts, tris, w, h):
    """Column u of a triangle: rows floor(lo) <= v < floor(hi), ceil(u_min) <= u < ceil(u_max)."""
    out = np.full((h, w), -1, np.int32)
    for t, tri in enumerate(tris):
        p = [(float(verts[i, 0]), float(verts[i, 1])) for i in tri]
        us = [q[0] for q in p]
        for u in range(max(0, math.ceil(min(us))), min(w - 1, math.ceil(max(us)) - 1) + 1):
            lo, hi = 1e30, -1e30
            for (pa, qa), (pb, qb) in zip(p, p[1:] + p[:1]):
                if pa == pb:
                    if u == pa:
                        lo, hi = min(lo, qa, qb), max(hi, qa, qb)
                elif min(pa, pb) <= u <= max(pa, pb):
                    q = qa + (qb - qa) * (u - pa) / (pb - pa)
                    lo, hi = min(lo, q), max(hi, q)
            va, vb = max(0, math.floor(lo + 1e-9)), min(h - 1, math.floor(hi + 1e-9) - 1)
            if vb >= va:
                out[va:vb + 1, u] = t
    return out


def _random_triangles(rng, w, h, n):
    # integer and fractional vertices, some outside the image, some vertical edges
    verts = rng.uniform(-5, max(w, h) + 5, (3 * n, 2))
    verts[: 3 * n // 2] = np.round(verts[: 3 * n // 2])
    verts[1::7, 0] = verts[0::7, 0][: len(verts[1::7])]
    return verts, rng.permutation(3 * n).reshape(n, 3)


@pytest.mark.parametrize("seed", range(6))
def test_rasterize_matches_the_column_rule(seed):
    rng = np.random.default_rng(seed)
    w, h = int(rng.integers(17, 60)), int(rng.integers(17, 50))
    verts, tris = _random_triangles(rng, w, h, 40)
    ref = _ref_rasterize(verts, tris, w, h)
    np.testing.assert_array_equal(dense.rasterize(verts, tris, w, h), ref)
    # subsampling: the half-size map holds the pixels (2i, 2j), also in a reused buffer
    buf = np.full((h, w), 99, np.int32)
    half = dense.rasterize(verts, tris, w, h, buf, sub=2)
    assert half.shape == (h // 2, w // 2)
    np.testing.assert_array_equal(half, ref[: h // 2 * 2: 2, : w // 2 * 2: 2])
    assert np.shares_memory(half, buf)


def _ref_dense(desc_src, desc_dst, tex, tri, planes, gvec, p, right):
    """Pixel by pixel: grid candidates ascending (those in the plane window skipped), then
    the plane window ascending with the prior; a later candidate only if strictly cheaper."""
    cand, counts, gw, gh = gvec
    radius = max(math.ceil(p.sigma * p.sradius), 2)
    prior = dense.prior_table(p, radius)
    sign = 1 if right else -1
    sub = 2 if p.subsampling else 1
    h, w = tex.shape
    out = np.full((h // sub, w // sub), -10.0, np.float32)
    src = desc_src.astype(np.int64)
    dst = desc_dst.astype(np.int64)
    for ov in range(h // sub):
        v = ov * sub
        for ou in range(w // sub):
            u = ou * sub
            t = tri[v, u]
            if t < 0 or u < p.match_border or u >= w - p.match_border:
                continue
            if p.match_texture > 0 and tex[v, u] < p.match_texture:
                continue
            a, b, c = (np.float32(x) for x in planes[t])
            dp = int(a * np.float32(u) + b * np.float32(v) + c)
            lo, hi = max(p.disp_min, dp - radius), min(p.disp_max, dp + radius)
            den = 1.0 + sign * float(a)
            steep = (abs(a) >= p.prior_max_slope or den == 0.0
                     or abs(float(a) / den) >= p.prior_max_slope)

            def inside(d, u=u):
                return p.match_border <= u + sign * d < w - p.match_border

            def sad(d, u=u, v=v):
                return int(np.abs(src[v, u] - dst[v, u + sign * d]).sum())

            best, bd = 1 << 40, -1
            gu, gv = u // p.grid_size, v // p.grid_size
            ks = counts[gv * gw + gu] if gu < gw and gv < gh else 0
            for d in cand[gv * gw + gu, :ks] if ks else []:
                if inside(d) and not lo <= d <= hi and sad(d) < best:
                    best, bd = sad(d), int(d)
            for d in range(lo, hi + 1):
                if inside(d):
                    cost = sad(d) + (0 if steep else int(prior[abs(d - dp)]))
                    if cost < best:
                        best, bd = cost, d
            if bd >= 0:
                out[ov, ou] = bd
    return out


@pytest.mark.parametrize("seed", range(8))
def test_dense_match_matches_the_pixel_rule(seed):
    rng = np.random.default_rng(100 + seed)
    h, w = int(rng.integers(24, 40)), int(rng.integers(40, 70))
    left = rng.integers(0, 256, (h, w), dtype=np.uint8)
    right = rng.integers(0, 256, (h, w), dtype=np.uint8)
    if seed % 2:  # low-texture patches: ties between candidates
        left[5:15, 10:30] = 90
        right[5:15, 10:30] = 90
    dl, tl = descriptor_and_texture(left)
    dr, tr = descriptor_and_texture(right)
    p = elas.Params(disp_max=int(rng.integers(12, 30)), grid_size=int(rng.integers(4, 12)),
                    match_border=int(rng.integers(0, 4)), subsampling=bool(seed % 4 >= 2),
                    match_texture=int(rng.choice([0, 1, 40])),
                    sradius=float(rng.choice([2.0, 3.0])), beta=float(rng.choice([0.02, 0.05])))
    ntri = 12
    # planes: flat, sloped, steep in either image's columns, some outside [0, disp_max]
    planes = np.c_[rng.choice([0.0, 0.1, -0.3, 0.5, -0.5, 0.8, -1.0], ntri),
                   rng.uniform(-0.4, 0.4, ntri), rng.uniform(-5, p.disp_max + 5, ntri)]
    tri = rng.integers(-1, ntri, (h // 3 + 1, w // 5 + 1)).astype(np.int32)
    tri = np.ascontiguousarray(np.repeat(np.repeat(tri, 3, 0), 5, 1)[:h, :w])
    pts = np.c_[rng.integers(0, w, 30), rng.integers(0, h, 30), rng.integers(0, p.disp_max, 30)]
    for right_side in (False, True):
        src, dst, tex = (dr, dl, tr) if right_side else (dl, dr, tl)
        gvec = grid.grid_vector(pts.astype(np.int32), w, h, p, right_side)
        ref = _ref_dense(src, dst, tex, tri, planes, gvec, p, right_side)
        got = dense.dense_match(src, dst, tex, tri, planes, gvec, p, right=right_side)
        np.testing.assert_array_equal(got, ref)
        if p.subsampling:  # the half-size map of rasterize(sub=2) gives the same result
            half = np.ascontiguousarray(tri[: h // 2 * 2: 2, : w // 2 * 2: 2])
            np.testing.assert_array_equal(
                dense.dense_match(src, dst, tex, half, planes, gvec, p, right=right_side), ref)


def test_dense_match_rejects_a_triangle_map_of_another_size():
    img = np.zeros((20, 30), np.uint8)
    desc, tex = descriptor_and_texture(img)
    g = grid.grid_vector(np.array([[10, 10, 3]], np.int32), 30, 20, elas.Params())
    with pytest.raises(ValueError, match="triangle map"):
        dense.dense_match(desc, desc, tex, np.zeros((19, 30), np.int32),
                          np.zeros((1, 3)), g, elas.Params())
