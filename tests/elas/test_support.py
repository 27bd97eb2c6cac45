"""bvs.elas.support: the support search's disparity range (targets with computed descriptors)."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from bvs.elas import _simd, support
from bvs.elas.descriptor import BORDER

W = 40


def _rows(seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (1, W, 64), dtype=np.uint8)


@pytest.mark.parametrize("sign", [-1, 1])
def test_targets_are_the_pixels_with_computed_descriptors(sign):
    dst = _rows()
    # the last target with a computed descriptor: BORDER (left search) / W-1-BORDER (back)
    edge = BORDER if sign < 0 else W - 1 - BORDER
    for n_targets, expect in ((10, True), (9, False)):     # at least 10 disparities
        u = edge - sign * (n_targets - 1)
        d = 4
        src = np.zeros_like(dst)
        src[0, u] = dst[0, u + sign * d]                    # exact match at d: unique
        got = support._unique_match(src, dst, 0, W, u, sign, 0, 255, 0.95)
        assert (got == d) is expect, (n_targets, got)


def test_no_target_beyond_the_descriptor_border():
    dst = _rows(1)
    u, sign = 20, 1
    # an exact match just past the last computed column must not be found
    d = W - BORDER - u                                      # target W - BORDER: outside
    src = np.zeros_like(dst)
    src[0, u] = dst[0, u + d]
    assert support._unique_match(src, dst, 0, W, u, sign, 0, 255, 0.95) != d


# --- the fast search against plain references ---------------------------------------


@nb.njit
def _sad64x4(a, ia, b, ib, stride):
    return _simd.sad64x4(a, ia, b, ib, stride)


@nb.njit
def _sad64(a, ia, b, ib):
    return _simd.sad64(a, ia, b, ib)


@pytest.mark.parametrize("stride", [64, -64])
def test_sad64x4_packs_four_sads(stride):
    rng = np.random.default_rng(2)
    a = rng.integers(0, 256, 64 * 3, dtype=np.uint8)
    b = rng.integers(0, 256, 64 * 12, dtype=np.uint8)
    ib = 64 * 5 + 16
    packed = int(_sad64x4(a, 64, b, ib, stride))
    for q in range(4):
        j = ib + q * stride
        ref = int(np.abs(a[64:128].astype(int) - b[j:j + 64].astype(int)).sum())
        assert (packed >> (16 * q)) & 0xFFFF == ref
        assert _sad64(a, 64, b, j) == ref


def _ref_match(src, dst, u, sign, dmin, dmax, threshold):
    """reference/elas.md's search: one ascending scan, first minimum wins."""
    w = src.shape[1]
    costs = []
    for d in range(dmin, dmax + 1):
        t = u + sign * d
        if BORDER <= t <= w - 1 - BORDER:
            costs.append((int(np.abs(src[0, u].astype(int) - dst[0, t].astype(int)).sum()), d))
    if len(costs) < 10:
        return -1
    min1, best = min(costs)            # smallest cost, then smallest d
    rest = sorted(c for c, d in costs)
    min2 = rest[1]
    return best if min1 < threshold * min2 else -1


def _tie_rows(seed, w=90):
    """Rows of few distinct bytes, so that equal costs are common."""
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 3, (1, w, 64), dtype=np.uint8) * 2 for _ in range(2)]


@pytest.mark.parametrize("seed", range(4))
def test_search_matches_the_plain_scan_with_ties(seed):
    src, dst = _tie_rows(seed)
    w = src.shape[1]
    for u in range(0, w, 3):
        for sign in (-1, 1):
            for dmin, dmax, thr in ((0, 255, 0.95), (2, 40, 1.0), (5, 17, 1.01)):
                ref = _ref_match(src, dst, u, sign, dmin, dmax, thr)
                assert support._unique_match(src, dst, 0, w, u, sign, dmin, dmax, thr) == ref
                # a window scanned first (here around a guess) changes nothing
                for lo, hi in ((u % 7, u % 7 + 3), (dmax - 2, dmax + 5), (-4, 0)):
                    got = support._search(src, dst, 0, w, u, sign, dmin, dmax, thr, lo, hi,
                                          False)
                    assert got == ref, (u, sign, lo, hi)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("lr", [-1, 0, 1, 2, 20])
def test_back_match_agrees_with_the_plain_check(seed, lr):
    l64, r64 = _tie_rows(seed + 10)
    w = l64.shape[1]
    for u in range(BORDER + 9, w - BORDER):
        for d in range(0, u - BORDER + 1, 2):
            dr = _ref_match(r64, l64, u - d, 1, 0, 255, 0.97)
            expect = dr >= 0 and abs(d - dr) <= lr
            assert support._back_match(l64, r64, 0, w, u, d, 0, 255, 0.97, lr) == expect


def _ref_inconsistent(grid, window, threshold, min_support):
    g = grid.copy()
    nv, nu = g.shape
    for iu in range(nu):
        for iv in range(nv):
            d = g[iv, iu]
            if d < 0:
                continue
            nb = g[max(0, iv - window):iv + window + 1, max(0, iu - window):iu + window + 1]
            if ((nb >= 0) & (np.abs(nb - d) <= threshold)).sum() < min_support:
                g[iv, iu] = -1
    return g


@pytest.mark.parametrize("min_support", [0, 1, 5, 12])
def test_remove_inconsistent_matches_the_plain_rule(min_support):
    rng = np.random.default_rng(min_support)
    grid = rng.integers(-3, 12, (23, 31)).astype(np.int32)
    grid[grid < 0] = -1
    got = support._remove_inconsistent(grid, 2, 2, min_support)
    np.testing.assert_array_equal(got, _ref_inconsistent(grid, 2, 2, min_support))


def _ref_redundant(grid, window):
    g = grid.copy()
    nv, nu = g.shape
    for vertical in (True, False):
        for a in range(nu if vertical else nv):
            for b in range(nv if vertical else nu):
                iv, iu = (b, a) if vertical else (a, b)
                d = g[iv, iu]
                if d < 0:
                    continue
                line = g[:, iu] if vertical else g[iv, :]
                i = iv if vertical else iu
                sides = [line[max(0, i - window):i], line[i + 1:i + 1 + window]]
                if all(((s >= 0) & (np.abs(s - d) <= 1)).any() for s in sides):
                    g[iv, iu] = -1
    return g


@pytest.mark.parametrize("window", [1, 2, 5])
def test_remove_redundant_matches_the_plain_rule(window):
    rng = np.random.default_rng(window)
    grid = rng.integers(-2, 6, (19, 27)).astype(np.int32)
    grid[grid < 0] = -1
    got = support._remove_redundant(grid, window, 1)
    np.testing.assert_array_equal(got, _ref_redundant(grid, window))


def test_support_search_takes_strided_descriptors():
    from bvs import elas
    from bvs.elas import descriptor as D

    rng = np.random.default_rng(5)
    right = rng.integers(0, 256, (40, 90), dtype=np.uint8)
    left = np.roll(right, 6, axis=1)
    (dl, tl), (dr, tr) = D.descriptor_and_texture(left), D.descriptor_and_texture(right)
    p = elas.Params.robotics()
    grid = support.candidate_grid(dl, dr, tl, tr, p)
    wide = [np.zeros((40, 90, 32), np.uint8) for _ in range(2)]
    for w_, d in zip(wide, (dl, dr), strict=True):
        w_[:, :, ::2] = d
    strided = support.candidate_grid(wide[0][:, :, ::2], wide[1][:, :, ::2], tl, tr, p)
    np.testing.assert_array_equal(strided, grid)
    assert (grid[1:, 1:] == 6).sum() > 10
