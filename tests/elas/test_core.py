"""Unit tests of bvs.elas, stage by stage, on small hand-made cases."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from bvs import elas
from bvs.elas import dense, grid, postprocess, support, triangulation
from bvs.elas.descriptor import descriptor, descriptor_and_texture, texture


def _texture(h, w, seed=0, blur=True):
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (h, w)).astype(np.float64)
    if blur:  # smooth a little so that sub-pixel shifts interpolate well
        k = np.array([1, 2, 1]) / 4
        img = np.apply_along_axis(np.convolve, 1, img, k, "same")
        img = np.apply_along_axis(np.convolve, 0, img, k, "same")
    return img


def _shifted_pair(h=120, w=200, shift=7, seed=0):
    right = np.clip(_texture(h, w + 64, seed), 0, 255).astype(np.uint8)
    left = np.empty_like(right)
    left[:, shift:] = right[:, :-shift]
    left[:, :shift] = right[:, :shift]
    return np.ascontiguousarray(left[:, 32:32 + w]), np.ascontiguousarray(right[:, 32:32 + w])


# --- parameters and input validation -------------------------------------------------

def test_params_has_28_fields_and_presets():
    # the 23 of reference/elas.md, the 4 constants it does not give (docs/elas.md), and
    # the thread count
    assert len(elas.PARAM_NAMES) == 28
    assert elas.PARAM_NAMES[23:] == ("match_border", "prior_max_slope", "amean_near",
                                     "amean_far", "threads")
    r, m, t = elas.Params.robotics(), elas.Params.middlebury(), elas.Params.thesis()
    assert (r.support_threshold, r.gamma, r.sradius, r.ipol_gap_width) == (0.85, 3, 2, 3)
    assert r.filter_adaptive_mean and not r.filter_median and r.postprocess_only_left
    assert (m.support_threshold, m.gamma, m.sradius, m.ipol_gap_width) == (0.95, 5, 3, 5000)
    assert m.add_corners and m.filter_median and not m.postprocess_only_left
    assert m.match_texture == 0
    assert (t.support_threshold, t.ipol_gap_width) == (0.95, 30)
    assert t.add_corners and not t.postprocess_only_left and t.gamma == 3
    assert elas.Params.preset("THESIS") == t


def test_params_are_typed_and_reject_bad_values():
    p = elas.Params(disp_max=128, add_corners=True, beta=0.03)
    assert (p.disp_max, p.add_corners, p.beta) == (128, True, 0.03)
    for text in ({"disp_max": "128"}, {"add_corners": "1"}, {"beta": "0.03"}):
        with pytest.raises(ValueError, match="text is converted where it is read"):
            elas.Params(**text)          # the core takes typed values; text is parsed upstream
    with pytest.raises(ValueError, match="disp_max"):
        elas.Params(disp_max="many")
    with pytest.raises(ValueError, match="integer"):
        elas.Params(speckle_size=2.5)
    with pytest.raises(ValueError, match="disp_min"):
        elas.Params(disp_min=10, disp_max=5)
    with pytest.raises(ValueError, match="unknown ELAS parameter"):
        elas.Params().replace(dispmax=3)
    with pytest.raises(ValueError, match="preset"):
        elas.Params.preset("fast")


@pytest.mark.parametrize("left,right,msg", [
    (np.zeros((40, 40), np.float32), np.zeros((40, 40), np.uint8), "uint8"),
    (np.zeros((40, 40, 3), np.uint8), np.zeros((40, 40, 3), np.uint8), "2-D"),
    (np.zeros((40, 40), np.uint8), np.zeros((40, 41), np.uint8), "differ in shape"),
    (np.zeros((8, 8), np.uint8), np.zeros((8, 8), np.uint8), "at least"),
    ([[0]], np.zeros((40, 40), np.uint8), "numpy array"),
])
def test_match_rejects_bad_input(left, right, msg):
    with pytest.raises(ValueError, match=msg):
        elas.match(left, right)


def test_match_rejects_unknown_override():
    img = np.zeros((40, 40), np.uint8)
    with pytest.raises(ValueError, match="unknown"):
        elas.match(img, img, dispmax=10)


# --- whole pipeline on synthetic scenes ----------------------------------------------

def test_fronto_parallel_plane_gives_constant_disparity():
    left, right = _shifted_pair(shift=7)
    d1, d2 = elas.match(left, right, disp_max=32)
    assert d1.dtype == np.float32 and d1.shape == left.shape
    valid = d1 >= 0
    assert valid.mean() > 0.6
    assert np.mean(np.abs(d1[valid] - 7) < 0.5) > 0.97
    v2 = d2 >= 0
    assert v2.mean() > 0.6 and np.mean(np.abs(d2[v2] - 7) < 0.5) > 0.97
    assert set(np.unique(d1[~valid])) <= {-10.0}


def test_slanted_plane_gives_linear_disparity():
    h, w = 160, 220
    tex = _texture(h, w + 80, seed=3)
    d_true = 6.0 + 0.05 * np.arange(h)            # disparity grows linearly down the image
    xs = np.arange(w + 80, dtype=np.float64)
    right = np.clip(tex, 0, 255)
    left = np.empty_like(right)
    for v in range(h):                            # left(u) = right(u - d): sub-pixel shift
        left[v] = np.interp(xs - d_true[v], xs, right[v])
    left = np.ascontiguousarray(left[:, 40:40 + w].round().astype(np.uint8))
    right = np.ascontiguousarray(right[:, 40:40 + w].round().astype(np.uint8))
    d1, _ = elas.match(left, right, disp_max=40)
    rows = [v for v in range(h) if (d1[v] >= 0).mean() > 0.5]
    med = np.array([np.median(d1[v][d1[v] >= 0]) for v in rows])
    slope, icept = np.polyfit(rows, med, 1)
    assert abs(slope - 0.05) < 0.005
    assert np.max(np.abs(np.polyval([slope, icept], rows) - d_true[rows])) < 0.75


def test_same_input_gives_identical_output_across_calls_and_threads():
    left, right = _shifted_pair(shift=5, seed=4)
    a1, a2 = elas.match(left, right, "thesis", disp_max=32)
    b1, b2 = elas.match(left, right, "thesis", disp_max=32)
    n = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        c1, c2 = elas.match(left, right, "thesis", disp_max=32)
    finally:
        numba.set_num_threads(n)
    for x, y in ((a1, b1), (a2, b2), (a1, c1), (a2, c2)):
        np.testing.assert_array_equal(x, y)


def test_subsampling_gives_half_size_maps():
    left, right = _shifted_pair(h=100, w=161, shift=6)
    d1, d2 = elas.match(left, right, disp_max=32, subsampling=True)
    assert d1.shape == d2.shape == (50, 80)
    valid = d1 >= 0
    assert valid.mean() > 0.5 and np.mean(np.abs(d1[valid] - 6) < 0.5) > 0.95


def test_textureless_pair_gives_all_invalid():
    flat = np.full((60, 80), 90, np.uint8)
    d1, d2 = elas.match(flat, flat)
    assert (d1 == -10).all() and (d2 == -10).all()


# --- stage 1: descriptor -------------------------------------------------------------

def test_descriptor_border_is_zero_and_flat_interior_is_128():
    img = np.full((12, 14), 77, np.uint8)
    d, tex = descriptor_and_texture(img)
    assert d.shape == (12, 14, 16)
    assert (d[:3] == 0).all() and (d[-3:] == 0).all() and (d[:, :3] == 0).all()
    assert (d[:, -3:] == 0).all()
    assert (d[3:-3, 3:-3] == 128).all()
    assert (tex[3:-3, 3:-3] == 0).all() and (tex[:3] == 2048).all()
    np.testing.assert_array_equal(tex, texture(d))


def test_descriptor_sobel_sign_and_scale():
    # brightness rising to the right by 10 per pixel: Sobel (left minus right) = -80,
    # mapped to (-80 >> 2) + 128 = 108; the vertical response stays 128
    img = np.tile((np.arange(20) * 10).astype(np.uint8), (20, 1))
    d = descriptor(img)
    assert (d[5:15, 5:15, :12] == 108).all()
    assert (d[5:15, 5:15, 12:] == 128).all()


# --- stages 2-5: support points ------------------------------------------------------

def test_support_candidates_find_the_shift():
    left, right = _shifted_pair(shift=9, seed=1)
    p = elas.Params(disp_max=40)
    dl, tl = descriptor_and_texture(left)
    dr, tr = descriptor_and_texture(right)
    g = support.candidate_grid(dl, dr, tl, tr, p)[1:, 1:]   # row/column 0: never matched
    found = g[g >= 0]
    assert found.size > 0.5 * g.size
    assert np.mean(found == 9) > 0.95


def test_support_candidates_need_uniqueness():
    # a horizontally periodic texture (period 8) matches equally well at d and d +- 8
    tile = np.random.default_rng(2).integers(0, 256, (64, 8))
    img = np.tile(tile, (1, 12)).astype(np.uint8)
    p = elas.Params(disp_max=40)
    d, t = descriptor_and_texture(img)
    g = support.candidate_grid(d, d, t, t, p)
    assert (g[1:, 1:] < 0).all()
    assert (g[0] == 0).all() and (g[:, 0] == 0).all()     # never matched, disparity 0


def test_grid_border_counts_for_consistency_but_is_no_support_point():
    g = np.full((12, 12), -1, np.int32)
    g[0, :] = 0
    g[:, 0] = 0
    g[3, 6] = 4                 # alone, but within 5 of the border's 0 and 5 cells of it
    g[8, 8] = 7                 # alone and 7 from 0
    out = support.remove_inconsistent(g, elas.Params())
    assert out[3, 6] == 4 and out[8, 8] == -1
    pts = support.grid_to_points(out, 5)
    assert pts.tolist() == [[30, 15, 4]]


def test_remove_inconsistent_drops_isolated_points():
    g = np.full((12, 12), -1, np.int32)
    g[2:5, 2:5] = 20            # 9 consistent points
    g[9, 9] = 20                # alone
    g[3, 3] = 60                # an outlier inside the cluster
    out = support.remove_inconsistent(g, elas.Params())
    assert (out[2:5, 2:5][np.arange(9).reshape(3, 3) != 4] == 20).all()
    assert out[3, 3] == -1 and out[9, 9] == -1


def test_remove_redundant_drops_points_between_similar_ones():
    g = np.full((9, 9), -1, np.int32)
    g[2:7, 4] = [30, 30, 31, 30, 30]
    out = support.remove_redundant(g, elas.Params())
    assert out[2, 4] == 30 and out[6, 4] == 30
    assert (out[3:6, 4] == -1).all()


def test_add_corners_copies_nearest_disparity():
    pts = np.array([[10, 10, 5], [90, 10, 7], [10, 50, 9], [90, 50, 11]], np.int32)
    out = support.add_corners(pts, 100, 60)
    assert len(out) == 10
    corner = {(int(u), int(v)): int(d) for u, v, d in out[4:]}
    assert corner[(0, 0)] == 5 and corner[(0, 59)] == 9
    assert corner[(99, 0)] == 7 and corner[(106, 0)] == 7      # right image's corner
    assert corner[(99, 59)] == 11 and corner[(110, 59)] == 11


def test_add_corners_ties_go_to_the_first_in_column_major_order():
    # (20, 9) and (50, 39) are equally near the corner (0, 59); the smaller u wins, though
    # the other comes later in row-major order
    pts = np.array([[20, 9, 3], [50, 39, 8], [90, 5, 11]], np.int32)
    out = support.add_corners(pts, 100, 60)
    assert out[4].tolist() == [0, 59, 3]


# --- stages 6-8 ----------------------------------------------------------------------

def test_planes_fit_exactly():
    pts = np.array([[0, 0, 10], [20, 0, 14], [0, 20, 6], [20, 20, 10]], np.int32)
    tris = triangulation.triangulate(pts)
    abc = triangulation.planes(pts, tris)
    np.testing.assert_allclose(abc, [[0.2, -0.2, 10.0]] * len(tris), atol=1e-9)
    # in right-image coordinates u_r = u - d the same plane reads d = a' u_r + ...
    abc_r = triangulation.planes(pts, triangulation.triangulate(pts, right=True), right=True)
    np.testing.assert_allclose(abc_r[:, 0], 0.2 / (1 - 0.2), atol=1e-9)   # a / (1 - a)


def test_planes_of_a_degenerate_triangle_are_flat_not_an_error():
    pts = np.array([[0, 0, 10], [20, 0, 14], [40, 0, 18], [0, 20, 6]], np.int32)
    abc = triangulation.planes(pts, np.array([[0, 1, 2], [0, 1, 3]]))
    assert abc[0].tolist() == [0.0, 0.0, 14.0]                 # collinear: zero area
    np.testing.assert_allclose(abc[1], [0.2, -0.2, 10.0], atol=1e-9)


def test_grid_vector_collects_and_dilates():
    pts = np.array([[5, 25, 10], [45, 25, 30]], np.int32)
    cand, counts, gw, gh = grid.grid_vector(pts, 60, 40, elas.Params(grid_size=20))
    assert (gw, gh) == (3, 2)
    c = [cand[i, :counts[i]].tolist() for i in range(gw * gh)]
    assert c[4] == [9, 10, 11, 29, 30, 31]   # cell (1, 1): 3x3 dilation of both points
    assert c[5] == [29, 30, 31]
    assert c[3] == [9, 10, 11]               # the first column of cells has candidates
    # the first row of cells gets none (its points count for the row below)
    assert c[0] == c[1] == c[2] == []
    # a partial column of cells at the right is a cell: a 59-px wide image has 3, and the
    # point at u = 45 is kept; a partial row at the bottom is not: 39 px high -> 1 row
    cand, counts, gw, gh = grid.grid_vector(pts, 59, 39, elas.Params(grid_size=20))
    assert (gw, gh) == (3, 1) and counts.tolist() == [0, 0, 0]
    cand, counts, gw, gh = grid.grid_vector(pts, 59, 40, elas.Params(grid_size=20))
    assert (gw, gh) == (3, 2) and cand[5, :counts[5]].tolist() == [29, 30, 31]
    # the points of that partial bottom row still count for the row above
    low = np.array([[25, 45, 50]], np.int32)
    cand, counts, gw, gh = grid.grid_vector(low, 60, 50, elas.Params(grid_size=20))
    assert (gw, gh) == (3, 2) and cand[4, :counts[4]].tolist() == [49, 50, 51]


def test_rasterize_covers_the_hull_without_its_bottom_and_right_edges():
    verts = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]])
    tris = np.array([[0, 1, 2], [1, 3, 2]])
    tm = dense.rasterize(verts, tris, 20, 20)
    assert (tm[:10, :10] >= 0).all()
    assert (tm[10:, :] == -1).all() and (tm[:, 10:] == -1).all()


def _flat_dense(plane, right=False, w=80, h=40, u=40, v=20):
    """dense_match on a flat pair (every SAD is 0) under one plane and no grid candidates."""
    img = np.full((h, w), 100, np.uint8)
    desc, tex = descriptor_and_texture(img)
    tri = np.zeros((h, w), np.int32)
    empty = (np.zeros((1, 1), np.int32), np.zeros(1, np.int32), 1, 1)
    out = dense.dense_match(desc, desc, tex, tri, np.array([plane], np.float64), empty,
                            elas.Params(match_texture=0), right=right)
    return out[v, u]


def test_dense_slope_rule_in_both_images_coordinates():
    # all costs are equal, so the prior picks d_p = 10; without it the first candidate
    # d_p - 2 wins. a = 0.5 is steep for the left image (a / (1 - a) = 1), not for the
    # right one (a / (1 + a) = 1/3); a = -0.5 the other way round.
    assert _flat_dense((0.5, 0.0, -10.0)) == 8
    assert _flat_dense((-0.5, 0.0, 30.0)) == 10
    assert _flat_dense((0.5, 0.0, -10.0), right=True) == 10
    assert _flat_dense((-0.5, 0.0, 30.0), right=True) == 8
    assert _flat_dense((0.0, 0.75, -5.0)) == 10        # the column slope does not count


def test_dense_skips_the_two_border_columns_and_their_targets():
    left, right = _shifted_pair(h=40, w=60, shift=7, seed=3)
    dl, tl = descriptor_and_texture(left)
    dr, tr = descriptor_and_texture(right)
    tri = np.zeros((40, 60), np.int32)
    g = grid.grid_vector(np.array([[30, 20, 7]], np.int32), 60, 40, elas.Params())
    out = dense.dense_match(dl, dr, tl, tri, np.array([[0.0, 0.0, 7.0]]), g, elas.Params())
    assert (out[:, :7] == -10).all()              # u < 2, or every u - d < 2 (d <= 9)
    assert (out[:, -2:] == -10).all()
    assert np.mean(out[5:-5, 10:-5] == 7) > 0.9


def test_prior_table_is_the_paper_prior():
    p = elas.Params()
    tab = dense.prior_table(p, 2)
    ref = (np.log(3) - np.log(3 + np.exp(-np.arange(3) ** 2 / 2))) / 0.02   # -14.4, -9.2, -2.2
    assert tab.dtype == np.int64
    np.testing.assert_array_equal(tab, np.trunc(ref))                      # towards zero
    assert tab.tolist() == [-14, -9, -2]


# --- stages 10-14: post-processing ---------------------------------------------------

def test_left_right_check():
    d1 = np.full((1, 8), 2, np.float32)
    d2 = np.full((1, 8), 2, np.float32)
    d2[0, 3] = 5.0                           # D1 at u=5 looks at D2(3): 5 vs 2 > 2
    d1[0, 7] = 4.5                           # D2(2.5 -> 3) = 5: |5 - 4.5| <= 2 keeps it
    a, b = postprocess.left_right_check(d1, d2, 2)
    assert a[0].tolist() == [-10, -10, 2, 2, 2, -10, 2, 4.5]
    assert b[0, 3] == -10 and b[0, 0] == 2


def test_speckle_smaller_than_size_disappears():
    d = np.full((40, 40), 10, np.float32)
    d[5:15, 5:15] = 30         # 100 px island: removed with speckle_size 200
    d[20:35, 20:35] = 50       # 225 px island: kept
    d[2, 30:33] = [10.5, 11.5, 12.5]  # a smooth ramp stays part of the background
    out = postprocess.remove_speckles(d, 1, 200)
    assert (out[5:15, 5:15] == -10).all()
    assert (out[20:35, 20:35] == 50).all()
    assert (out[2, 30:33] == d[2, 30:33]).all() and (out[0] == 10).all()


def test_concurrent_calls_from_two_threads_are_deterministic():
    import threading

    left, right = _shifted_pair(shift=5, seed=6)
    ref = elas.match(left, right, disp_max=32)
    results = []

    def work():
        for _ in range(3):
            results.append(elas.match(left, right, disp_max=32))

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 6
    for d1, d2 in results:
        np.testing.assert_array_equal(d1, ref[0])
        np.testing.assert_array_equal(d2, ref[1])
