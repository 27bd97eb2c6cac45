"""bvs.elas.postprocess: gap interpolation, adaptive mean and median as the reference computes
them (rules in docs/elas.md; evidence in ../shared/data/elas/set2/README.md)."""

from __future__ import annotations

import numpy as np
import pytest

from bvs.elas import postprocess

SET1 = ("aloe", "cones", "urban1", "urban2")
SET2 = ("aloe_half", "cones_half") + tuple(
    f"sim_{v}_{f}" for v in ("sidewalk", "street", "corridor", "alley", "ramp", "flower_box")
    for f in (30, 39))


# --- speckle removal ------------------------------------------------------------------

def _flood_fill_speckles(d, sim, size):
    # the plain definition: 4-connected segments of valid neighbours within ``sim``
    h, w = d.shape
    out = d.copy()
    seen = np.zeros(d.shape, bool)
    for v0 in range(h):
        for u0 in range(w):
            if seen[v0, u0] or d[v0, u0] < 0:
                continue
            seen[v0, u0] = True
            todo, members = [(v0, u0)], []
            while todo:
                v, u = todo.pop()
                members.append((v, u))
                for vv, uu in ((v - 1, u), (v + 1, u), (v, u - 1), (v, u + 1)):
                    if 0 <= vv < h and 0 <= uu < w and not seen[vv, uu] and d[vv, uu] >= 0 \
                            and abs(d[vv, uu] - d[v, u]) <= sim:
                        seen[vv, uu] = True
                        todo.append((vv, uu))
            if len(members) < size:
                for v, u in members:
                    out[v, u] = -10
    return out


def test_speckle_runs_join_like_a_flood_fill():
    # U shapes, spirals and noise: runs that meet only rows later still form one segment
    rng = np.random.default_rng(4)
    u_shape = np.full((8, 9), -10, np.float32)
    u_shape[:, 0] = u_shape[:, 8] = u_shape[7, :] = 5       # 23 px, joined at the bottom
    u_shape[0:6, 4] = 9                                       # 6 px island in the middle
    maps = [u_shape]
    for k in range(30):
        d = rng.integers(-1, 4, (rng.integers(1, 25), rng.integers(1, 25))).astype(np.float32)
        if k % 3 == 1:
            d = np.cumsum(rng.integers(-1, 2, d.shape), axis=1).astype(np.float32)
        if k % 3 == 2:
            d[rng.random(d.shape) < 0.05] = np.nan
            d[rng.random(d.shape) < 0.05] = np.inf
        maps.append(d)
    for d in maps:
        for sim, size in ((1, 7), (0, 3), (0.5, 23), (2, 24)):
            ours = postprocess.remove_speckles(d, sim, size)
            with np.errstate(invalid="ignore"):
                ref = _flood_fill_speckles(d, sim, size)
            assert ours.tobytes() == ref.tobytes()
        with np.errstate(invalid="ignore"):
            ref = _flood_fill_speckles(d, 1, 7)
        for bands in (1, 2, 5):  # rows labelled in bands at once, then joined at the seams
            out = postprocess._speckles(d, 1.0, 7, *postprocess.speckle_scratch(d.shape), bands)
            assert out.tobytes() == ref.tobytes()
    out = postprocess.remove_speckles(u_shape, 1, 23)
    assert (out[:, 0] == 5).all() and (out[0:6, 4] == -10).all()
    assert (postprocess.remove_speckles(u_shape, 1, 24) == -10).all()


# --- gap interpolation ----------------------------------------------------------------

def test_gap_interpolation_rules():
    d = np.array([[5, -10, -10, 6, -10, -10, -10, -10, 20, -10, 3]], np.float32)
    out = postprocess.interpolate_gaps(d, 3)
    assert out[0].tolist() == [5, 5.5, 5.5, 6, -10, -10, -10, -10, 20, 3, 3]
    col = postprocess.interpolate_gaps(np.array([[2], [-10], [2]], np.float32), 3)
    assert col[:, 0].tolist() == [2, 2, 2]


@pytest.mark.parametrize("n", [399, 401, 1000, 4999])
def test_gap_interpolation_fills_interior_runs_of_any_length(n):
    # reference behaviour: MIDDLEBURY's ipol_gap_width 5000 fills every interior run
    # (the former 400 px cap, fitted on the first oracle set, contradicts set 2)
    d = np.full((1, n + 2), -10.0, np.float32)
    d[0, 0], d[0, -1] = 5.0, 20.0                 # ends differ by >= 3: the smaller one
    assert (postprocess.interpolate_gaps(d, 5000)[0] == [5.0] * (n + 1) + [20.0]).all()
    assert (postprocess.interpolate_gaps(d, n - 1)[0, 1:-1] == -10.0).all()
    assert (postprocess.interpolate_gaps(d, n)[0, 1:-1] == 5.0).all()


def test_border_extrapolation_reaches_gap_width_pixels_outward():
    # reference behaviour (thesis preset, ipol_gap_width 30): with add_corners the gap_width
    # pixels next to the first / last valid pixel take its value, the rest stays invalid
    d = np.full((1, 12), -10.0, np.float32)
    d[0, 5] = 4.0
    d[0, 7] = 8.0
    out = postprocess.interpolate_gaps(d, 3, extrapolate=True)[0]
    assert out.tolist() == [-10, -10, 4, 4, 4, 4, 4, 8, 8, 8, 8, -10]
    assert (postprocess.interpolate_gaps(d, 5000, True)[0] == [4] * 7 + [8] * 5).all()
    no_corners = postprocess.interpolate_gaps(d, 3)[0]                 # interior run only
    assert no_corners.tolist() == [-10] * 5 + [4, 4, 8] + [-10] * 4


def test_border_extrapolation_along_columns_too():
    d = np.full((10, 1), -10.0, np.float32)
    d[4, 0] = 6.0
    out = postprocess.interpolate_gaps(d, 2, extrapolate=True)[:, 0]
    assert out.tolist() == [-10, -10, 6, 6, 6, 6, 6, -10, -10, -10]


# --- adaptive mean ----------------------------------------------------------------------

def _rows(row, n=20):
    return np.repeat(np.array([row], np.float32), n, axis=0)


def test_adaptive_mean_weights():
    out = postprocess.adaptive_mean(_rows([44] * 12 + [43] * 8))[10]
    # taps -4..3: one 43 among 8 equal weights at u = 9 (|delta| = 1 weighs like 0)
    assert out[8] == 44 and out[9] == pytest.approx(43.875)
    # |delta| = 3 weighs half: (5*2*41 + 3*38) / 13
    assert postprocess.adaptive_mean(_rows([38] * 7 + [41] * 9))[10, 8] == pytest.approx(524 / 13)
    step9 = _rows([10] * 8 + [19] * 8)
    assert (postprocess.adaptive_mean(step9)[10, 4:13] == step9[10, 4:13]).all()
    assert (postprocess.adaptive_mean(np.full((9, 9), -10, np.float32)) == -10).all()


def test_adaptive_mean_near_and_far_are_the_weight_limits():
    step3 = _rows([38] * 7 + [41] * 9)
    # far 3: the 38s weigh 0; near 4: they weigh 2 like the 41s
    assert postprocess.adaptive_mean(step3, far=3.0)[10, 8] == 41
    assert postprocess.adaptive_mean(step3, near=4.0)[10, 8] == pytest.approx(
        (5 * 41 + 3 * 38) / 8)


def test_adaptive_mean_temporary_map_is_zero_outside_the_horizontal_pass():
    # reference behaviour (set 2, thesis preset): the vertical pass reads the never written
    # column 3 and rows 0-2 / H-3..H-1 of the temporary map, which hold 0 at valid pixels
    d = np.full((20, 20), 5.0, np.float32)
    out = postprocess.adaptive_mean(d)
    assert (out[4:17, 3] == 0).all()                     # column 3: 0 in every row 4..H-4
    assert (out[:4] == 5).all() and (out[-3:] == 5).all()  # rows outside: unfiltered
    assert (out[:, :3] == 5).all() and (out[:, -3:] == 5).all()
    # row 4 sees the three zero rows 0-2 with weight 1 each (|0 - 5| < 8): 50 / 13
    assert out[4, 10] == pytest.approx(50 / 13) and out[10, 10] == 5
    far = np.full((20, 20), 20.0, np.float32)            # |0 - 20| >= 8: zeros weigh 0
    assert postprocess.adaptive_mean(far)[4, 10] == 20
    holes = d.copy()
    holes[:, 3] = -10                                    # invalid pixels stay -10
    assert (postprocess.adaptive_mean(holes)[:, 3] == -10).all()


# --- median -----------------------------------------------------------------------------

def test_median_removes_spikes_and_keeps_invalid():
    d = np.full((20, 20), 7, np.float32)
    d[10, 10] = 40
    d[10, 12] = -10
    out = postprocess.median(d)
    assert out[10, 10] == 7 and out[10, 12] == -10


def test_median_temporary_map_starts_at_zero():
    # reference behaviour (set 2 README): rows 3, 4, 5 see 3, 2, 1 zero rows of the
    # temporary map, so row 3 is the minimum of the row medians of rows 3..6
    d = np.full((20, 20), 7, np.float32)
    d[5] = 2                           # row 5's row medians are 2
    d[-6] = 2
    out = postprocess.median(d)
    assert (out[3, 3:17] == 2).all() and (out[4, 3:17] == 7).all()
    assert (out[-4, 3:17] == 2).all() and (out[-5, 3:17] == 7).all()
    assert (out[:3] == d[:3]).all() and (out[-3:] == d[-3:]).all()    # rows outside kept
    # the 3 columns next to the left/right border are kept, column 3 is filtered
    d = np.full((20, 20), 7, np.float32)
    d[:, 2] = d[:, 3] = 40
    out = postprocess.median(d)
    assert (out[:, 2] == 40).all() and (out[3:17, 3] == 7).all()


def _median_by_sorting(d, r=3):
    # the rule written out: per pass, the median (index m // 2 of the sorted valid taps)
    h, w = d.shape
    tmp = np.zeros_like(d)
    for v in range(r, h - r):
        for u in range(w):
            win = d[v, u - r:u + r + 1]
            ok = d[v, u] >= 0 and r <= u < w - r
            tmp[v, u] = np.sort(win[win >= 0])[(win >= 0).sum() // 2] if ok else d[v, u]
    out = d.copy()
    for v in range(r, h - r):
        for u in range(r, w - r):
            win = tmp[v - r:v + r + 1, u]
            if d[v, u] >= 0:
                out[v, u] = np.sort(win[win >= 0])[(win >= 0).sum() // 2]
    return out


def test_median_sorting_network_picks_the_sorted_valid_median():
    # the 7-tap filter runs a branch-free sorting network with invalid taps as +inf
    rng = np.random.default_rng(5)
    for k in range(20):
        d = (rng.integers(0, 16, (rng.integers(7, 24), rng.integers(7, 24))) / 2).astype(
            np.float32)
        d[rng.random(d.shape) < (0.1 if k % 2 else 0.5)] = -10
        assert postprocess.median(d).tobytes() == _median_by_sorting(d).tobytes()
        assert postprocess.median(d, 5).tobytes() == _median_by_sorting(d, 2).tobytes()


# --- against the oracle's intermediate maps (no matching involved) ----------------------

def _diag(shared, pair, what):
    # set 2 holds the diagnostic maps of both sets' pairs
    path = shared("data", "elas", "set2") / "diagnostic" / f"{pair}_middlebury_pol0_{what}.npz"
    with np.load(path) as z:
        return z["D1"], z["D2"]


def _final(shared, pair):
    base = shared("data", "elas")
    root = base if pair in SET1 else base / "set2"
    with np.load(root / "reference" / f"{pair}_middlebury_pol0.npz") as z:
        return z["D1"], z["D2"]


@pytest.mark.parametrize("pair", SET1 + SET2)
def test_gap_interpolation_and_median_reproduce_the_reference_stages(shared, pair):
    """MIDDLEBURY: our gap interpolation of the reference's map before it gives the
    reference's map after it, and our median of that gives its final map, bit for bit."""
    before = _diag(shared, pair, "nogap_nomedian")
    after = _diag(shared, pair, "nomedian")
    final = _final(shared, pair)
    for i in range(2):
        np.testing.assert_array_equal(postprocess.interpolate_gaps(before[i], 5000, True),
                                      after[i])
        np.testing.assert_array_equal(postprocess.median(after[i]), final[i])
