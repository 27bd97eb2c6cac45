"""bvs.ground on analytic disparity maps (thesis 4.1.3–4.1.4)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bvs import ground
from bvs.ground import (
    accessible_blocks,
    accessible_section,
    block_angles,
    block_gradients,
    critical_threshold,
    detect,
    kernel_bands,
)
from bvs.testing.scenes import INVALID, add_box, add_pole, ground_plane

PI8 = np.pi / 8


# -- the kernel -------------------------------------------------------------------------

def test_kernel_bands_32_is_13_6_13():
    assert kernel_bands(32) == (13, 6)


@pytest.mark.parametrize("b", range(2, 129))
def test_kernel_bands_are_antisymmetric(b):
    w, m = kernel_bands(b)
    assert 2 * w + m == b and m >= 0 and w >= 1
    assert abs(w - 2 * b / 5) <= 0.5            # the eq. 4.2 proportions, scaled


@pytest.mark.parametrize("b", [5, 16, 17, 32, 33])
@pytest.mark.parametrize("value", [0.0, 7.25, 37.3, 123.456])
def test_fronto_parallel_plane_has_zero_gradient_exactly(b, value):
    d = np.full((5 * b + 3, 7 * b + 1), value, np.float32)
    gx, gy, frac = block_gradients(d, b)
    assert np.all(gx == 0) and np.all(gy == 0)
    assert np.all(frac == 1)


def test_fronto_parallel_plane_with_holes_has_zero_gradient_exactly():
    rng = np.random.default_rng(1)
    d = np.full((256, 320), 20.0, np.float32)
    d[rng.random(d.shape) < 0.3] = INVALID
    gx, gy, frac = block_gradients(d, 32, min_valid_fraction=0.5)
    assert np.all(gx == 0) and np.all(gy == 0)
    assert 0.6 < frac.mean() < 0.8


def test_naive_stretched_kernel_would_fail_the_flat_test():
    # Documents why: a nearest-neighbour stretch of -1 -1 0 1 1 to 32 columns is 13/7/12.
    naive = np.repeat([-1, -1, 0, 1, 1], 32)[::5][:32]
    counts = (int((naive < 0).sum()), int((naive == 0).sum()), int((naive > 0).sum()))
    assert counts == (13, 7, 12)
    assert float(naive.sum()) * 20.0 != 0.0          # a flat region gives a slope
    w, m = kernel_bands(32)
    assert (w, m, w) == (13, 6, 13)


@pytest.mark.parametrize("a,b", [(0.0, 0.3), (0.2, 0.2), (-0.1, 0.4), (0.3, 0.0), (0.1, -0.3)])
def test_linear_plane_gives_its_gradient_and_angle(a, b):
    y, x = np.mgrid[0:128, 0:160].astype(np.float64)
    d = (100 + a * x + b * y).astype(np.float64)
    gx, gy, _ = block_gradients(d, 32)
    np.testing.assert_allclose(gx, a, atol=1e-9)
    np.testing.assert_allclose(gy, b, atol=1e-9)
    theta = block_angles(gx, gy)
    expected = np.arctan2(b, a) % np.pi
    np.testing.assert_allclose(theta, expected, atol=1e-9)
    assert np.all((theta >= 0) & (theta <= np.pi))


# -- ground plane under a pinhole camera -------------------------------------------------

@pytest.mark.parametrize("pitch", [0.0, 0.15, 0.35])
@pytest.mark.parametrize("roll", [0.0, 0.1, -0.2, 0.3])
def test_ground_plane_block_angles_are_half_pi_minus_roll(pitch, roll):
    d = ground_plane(pitch=pitch, roll=roll)
    r = detect(d, 32)
    full = r.valid_fraction == 1
    assert full.sum() >= 20
    np.testing.assert_allclose(r.theta[full], np.pi / 2 - roll, atol=1e-4)
    np.testing.assert_allclose(r.deviation[full], abs(roll), atol=1e-4)


@pytest.mark.parametrize("pitch", [0.2, 0.5])
def test_level_ground_is_accessible_up_to_the_horizon(pitch):
    d = ground_plane(pitch=pitch, roll=0.05)
    r = detect(d, 32)
    # every block fully on the ground is accessible, blocks of sky are not
    full = r.valid_fraction == 1
    assert np.all(r.accessible[full])
    assert not np.any(r.accessible[r.valid_fraction < 0.5])
    assert np.all(r.accessible[-1])


def test_strong_roll_beyond_threshold_is_not_accessible():
    d = ground_plane(pitch=0.4, roll=0.5)            # 0.5 rad > π/8
    r = detect(d, 32)
    assert not r.accessible.any()
    assert detect(d, 32, max_deviation=0.55).accessible[-1].all()


# -- obstacles ----------------------------------------------------------------------------

def test_upward_search_stops_at_a_box_and_ground_behind_it_is_not_accessible():
    d0 = ground_plane(pitch=0.45)
    d = add_box(d0, 192, 320, 150, 290)              # block columns 6..9 fully covered
    r = detect(d, 32)
    rows_box = slice(150 // 32 + 1, 290 // 32)        # block rows fully inside the face
    assert not r.accessible[rows_box, 6:10].any()
    # ground behind (above) the box is flat but cut off from the bottom border
    above = slice(0, 150 // 32)
    assert np.all(r.deviation[above, 6:10][r.valid_fraction[above, 6:10] == 1] < 1e-3)
    assert not r.accessible[above, 6:10].any()
    # in front of the box and beside it the ground stays accessible
    assert r.accessible[290 // 32 + 1:, 6:10].all()
    assert r.accessible[:, :5][r.valid_fraction[:, :5] == 1].all()
    assert r.accessible[:, 11:][r.valid_fraction[:, 11:] == 1].all()


def test_box_mask_is_the_blocks_below_it():
    d = add_box(ground_plane(pitch=0.45), 192, 320, 150, 290)
    mask = accessible_section(d)
    assert mask.shape == d.shape and mask.dtype == bool
    assert not mask[160:280, 200:310].any()
    assert mask[330:, 200:310].all()


@pytest.mark.parametrize("x0,width", [(96, 40), (250, 48), (288, 64)])
def test_wide_pole_blocks_its_columns(x0, width):
    d = add_pole(ground_plane(pitch=0.45), x0, width, 300)
    r = detect(d, 32)
    covered = [c for c in range(r.accessible.shape[1])
               if x0 <= c * 32 and (c + 1) * 32 <= x0 + width]
    assert covered
    for c in covered:
        col = r.accessible[:, c]
        assert not col[: 300 // 32].any()            # nothing above the pole's foot block
        assert col[300 // 32 + 1:].all()             # ground in front of it is free
    # a pole wider than a block makes at least one column stop: the section is not all rows
    assert r.accessible.sum() < detect(ground_plane(pitch=0.45), 32).accessible.sum()


def test_pole_straddling_two_blocks_disturbs_both():
    d = add_pole(ground_plane(pitch=0.45), 256 - 12, 24, 300)   # 12 px in each of columns 7, 8
    r = detect(d, 32)
    for c in (7, 8):
        assert not r.accessible[: 300 // 32, c].all()


# -- critical threshold -------------------------------------------------------------------

def _random_scene(seed):
    rng = np.random.default_rng(seed)
    d = ground_plane(pitch=0.4, roll=rng.uniform(-0.3, 0.3))
    for _ in range(3):
        x0 = int(rng.integers(0, 400))
        d = add_box(d, x0, x0 + int(rng.integers(20, 100)), int(rng.integers(150, 250)), 300)
    d = d + rng.normal(0, 0.3, d.shape).astype(np.float32)
    d[rng.random(d.shape) < 0.05] = INVALID
    return d


@pytest.mark.parametrize("seed", range(4))
def test_critical_threshold_is_monotone_and_reproduces_the_section(seed):
    d = _random_scene(seed)
    r = detect(d, 32)
    crit = r.critical
    assert np.all(crit[:-1] >= crit[1:])            # never decreases going up (running max)
    assert np.all(crit >= r.deviation)
    score = critical_threshold(d)
    assert score.shape == d.shape
    previous = None
    for t in np.linspace(0, np.pi / 2, 17):
        mask = accessible_section(d, t)
        assert np.array_equal(mask, score <= t)
        if previous is not None:
            assert np.all(mask >= previous)          # the section grows with t
        previous = mask


def test_accessible_blocks_walk_example():
    dev = np.array([[0.0, 0.0, 0.0],
                    [0.5, 0.0, 0.0],
                    [0.0, 0.3, 0.0],
                    [0.0, 0.0, np.inf]])
    assert accessible_blocks(dev, 0.4).tolist() == [[False, True, False],
                                                     [False, True, False],
                                                     [True, True, False],
                                                     [True, True, False]]
    assert accessible_blocks(dev, 0.2).tolist() == [[False, False, False],
                                                     [False, False, False],
                                                     [True, False, False],
                                                     [True, True, False]]


# -- invalid disparity --------------------------------------------------------------------

@pytest.mark.parametrize("bad", [INVALID, -1.0, np.nan, np.inf, -np.inf])
def test_invalid_values_are_excluded(bad):
    d = ground_plane(pitch=0.4, roll=0.1).astype(np.float64)
    rng = np.random.default_rng(3)
    holes = rng.random(d.shape) < 0.2
    holed = d.copy()
    holed[holes] = bad
    a, b = detect(d, 32), detect(holed, 32)
    full = a.valid_fraction == 1
    # Holes move a band's centroid, so some of the vertical slope leaks into ∇X: with 20 %
    # random holes θ moves by a few hundredths of a radian (π/8 = 0.39), never more.
    err = np.abs(b.theta[full] - a.theta[full])
    assert err.max() < 0.08 and err.mean() < 0.03
    assert np.all(np.isfinite(b.gx[full]))


def test_block_below_min_valid_fraction_is_an_obstacle_and_hides_what_is_above():
    d = ground_plane(pitch=0.45)
    d[320:352, 64:96] = INVALID                      # block row 10, column 2: all invalid
    d[288:320, 160:192][::2, :] = INVALID            # block row 9, column 5: 50 % valid
    r = detect(d, 32, min_valid_fraction=0.6)
    assert np.isinf(r.deviation[10, 2]) and np.isinf(r.critical[:11, 2]).all()
    assert not r.accessible[:11, 2].any() and r.accessible[11, 2]
    assert not r.accessible[:10, 5].any() and r.accessible[10:, 5].all()
    r2 = detect(d, 32, min_valid_fraction=0.4)       # now 50 % is enough
    assert r2.accessible[9, 5]


def test_all_invalid_map_has_no_section():
    d = np.full((128, 128), INVALID, np.float32)
    r = detect(d, 32)
    assert not r.mask.any() and np.isinf(r.score).all()


def test_integer_disparity_is_accepted():
    d = (ground_plane(pitch=0.4) * 16).astype(np.int16)   # like OpenCV's fixed point
    assert detect(d, 32).accessible[-1].all()


# -- edge blocks ----------------------------------------------------------------------------

def test_edge_strips_copy_the_adjacent_block_and_are_ignored():
    d = ground_plane((100, 70), focal=60, pitch=0.6)
    r = detect(d, 32)
    assert (r.row0, r.accessible.shape) == (4, (3, 2))
    score = r.score
    assert np.array_equal(score[:4], np.repeat(score[4:5], 4, axis=0))
    assert np.array_equal(score[:, 64:], np.repeat(score[:, 63:64], 6, axis=1))
    changed = d.copy()
    changed[:4] = 99.0                                 # leftover top rows
    changed[:, 64:] = INVALID                          # leftover right columns
    r2 = detect(changed, 32)
    assert np.array_equal(r2.critical, r.critical)


def test_thesis_resolution_grid():
    r = detect(ground_plane((768, 1028), focal=800, pitch=0.4), 32)
    assert (r.row0, r.accessible.shape, r.mask.shape) == (0, (24, 32), (768, 1028))
    assert np.array_equal(r.mask[:, 1024:], np.repeat(r.mask[:, 1023:1024], 4, axis=1))


def test_map_smaller_than_a_block_is_an_error():
    with pytest.raises(ValueError, match="smaller than one"):
        detect(np.zeros((20, 100)), 32)


# -- visualisation ----------------------------------------------------------------------------

def test_render_shapes_and_tint():
    d = add_box(ground_plane(pitch=0.45), 192, 320, 150, 290)
    r = detect(d, 32)
    img = np.full(d.shape, 100, np.uint8)
    out = ground.render(r, d, img)
    assert out.shape == d.shape + (3,) and out.dtype == np.uint8
    assert out[370, 10, 1] > out[370, 10, 0]           # accessible: green tint
    assert tuple(out[200, 250]) == (100, 100, 100)    # the box: untouched image
    assert ground.render(r, d).shape == d.shape + (3,)


# -- properties ---------------------------------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(arrays(np.float32, (70, 90), elements=st.one_of(
           st.floats(0, 100, width=32), st.just(np.float32(-10)), st.just(np.float32(np.nan)))),
       st.sampled_from([8, 16, 32]), st.floats(0, 1))
def test_section_is_the_critical_threshold_sublevel_set(d, b, frac):
    r = detect(d, b, min_valid_fraction=frac)
    score = r.score
    assert np.all(r.critical[:-1] >= r.critical[1:])
    assert np.all((r.theta[np.isfinite(r.theta)] >= 0) & (r.theta[np.isfinite(r.theta)] <= np.pi))
    for t in (0.0, 0.2, PI8, 1.0, np.pi / 2):
        assert np.array_equal(accessible_section(d, t, b, frac), score <= t)
