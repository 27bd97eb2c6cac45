"""Sub-pixel exactness of the ground-truth disparity, and the supersampling anti-aliasing."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage

from bvs.sim import render_frame
from bvs.sim.camera import camera_rotation, make_rig
from bvs.sim.render import pinhole_rays, ray_derivatives, render_view, sample_offsets
from bvs.sim.scene import Cylinder, Material, Quad, Scene

SCALE = 0.25  # 257x192, f = 200 px


def _stereo(scene, pitch_deg=0.0, supersample=1, pos=(0.0, 1.4, 0.0)):
    """Left/right brightness and left GT disparity of a static scene, ideal camera."""
    rig = make_rig(SCALE)
    prims, mats, corners = scene.pack()
    R = camera_rotation(0.0, np.radians(pitch_deg), 0.0)
    pos = np.asarray(pos, float)
    rays = pinhole_rays(rig.K1, rig.size)
    kw = dict(sun=scene.sun, ambient=scene.ambient, sky=0.9, supersample=supersample)
    left, depth, _ = render_view(prims, mats, corners, rays, R, pos, rig.K1, **kw)
    right, _, _ = render_view(prims, mats, corners, pinhole_rays(rig.K2, rig.size), R,
                              pos + R @ rig.right_center(), rig.K2, **kw)
    gt = np.where(depth > 0, rig.fx * rig.baseline / np.maximum(depth, 1e-6), 0.0)
    return left.astype(np.float64), right.astype(np.float64), gt


def _residual_shift(left, right, gt, rows, cols, search=0.6, step=0.01):
    """The extra shift ``s`` minimising ``sum (L(x) - R(x - gt(x) - s))^2`` (cubic warp)."""
    h, w = left.shape
    xx, yy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    shifts = np.arange(-search, search + step / 2, step)
    err = []
    for s in shifts:
        warped = cv2.remap(right.astype(np.float32), (xx - gt - s).astype(np.float32), yy,
                           cv2.INTER_CUBIC)
        err.append(np.mean((warped - left)[rows, cols] ** 2))
    return float(shifts[int(np.argmin(err))]), np.asarray(err)


TEXTURE = Material("noise", 0.5, 0.35, 0.15, seed=3)


@pytest.mark.parametrize("supersample", [1, 2])
@pytest.mark.parametrize("disparity", [4.37, 7.5])
def test_fronto_parallel_plane_aligns_at_the_gt_disparity(disparity, supersample):
    """The right view shifted by the GT disparity lands on the left view to 0.04 px (cubic warp).

    A pixel-centre mix-up (ray through ``x + 0.5`` in one view, or ``cx = W/2`` against
    ``(W-1)/2``) would show up here as a 0.5 px residual.
    """
    rig = make_rig(SCALE)
    z = rig.fx * rig.baseline / disparity
    sc = Scene(sun=(0.3, 1.0, -0.3), ambient=0.6)
    sc.add(Quad((-20.0, -15.0, z), (40.0, 0.0, 0.0), (0.0, 30.0, 0.0), TEXTURE))
    left, right, gt = _stereo(sc, supersample=supersample)
    np.testing.assert_allclose(gt, disparity, rtol=1e-5)
    s, err = _residual_shift(left, right, gt, slice(10, -10), slice(20, -20))
    assert abs(s) <= 0.04, s
    assert err.max() > 50 * err.min()  # the search is sharp: a 0.1 px bias could not hide
    # the same search against a GT off by 0.1 px finds the 0.1 px
    s_off, _ = _residual_shift(left, right, gt - 0.1, slice(10, -10), slice(20, -20))
    assert abs(s_off - s - 0.1) <= 0.015, (s, s_off)


def test_ground_plane_rows_align_at_the_gt_disparity():
    """Pitched camera over a textured ground plane: every row's best shift is its GT."""
    sc = Scene(sun=(0.3, 1.0, -0.3), ambient=0.6)
    sc.add(Quad((-30.0, 0.0, -5.0), (60.0, 0.0, 0.0), (0.0, 0.0, 80.0), TEXTURE, ground=True))
    left, right, gt = _stereo(sc, pitch_deg=25.0, supersample=2)
    h, w = left.shape
    shifts = []
    for i in range(110, h - 4, 8):
        assert np.ptp(gt[i]) < 1e-3  # no roll: disparity depends on the row only
        s, _ = _residual_shift(left[i:i + 1], right[i:i + 1], gt[i:i + 1], 0, slice(30, -10))
        shifts.append(s)
    shifts = np.array(shifts)
    assert len(shifts) >= 8
    assert abs(np.median(shifts)) <= 0.01 and np.abs(shifts).max() <= 0.05, shifts


def test_sample_pattern_is_centred_and_rotated():
    for n in (1, 2, 3, 4):
        s, c = sample_offsets(n)
        assert s.shape == (n * n, 2)
        np.testing.assert_allclose(s.mean(axis=0), 0.0, atol=1e-12)  # no image shift
        assert np.abs(s).max() < 0.5  # inside the pixel
        assert len(np.unique(np.round(s[:, 0], 9))) == n * n  # a column offset each
        assert len(np.unique(np.round(s[:, 1], 9))) == n * n  # and a row offset each
        assert (c >= 0) == (n % 2 == 1)
        if c >= 0:
            assert not s[c].any()
    with pytest.raises(ValueError):
        sample_offsets(0)


def test_ray_derivatives_are_exact_for_a_pinhole():
    rig = make_rig(SCALE)
    rays = pinhole_rays(rig.K1, rig.size)
    du, dv = ray_derivatives(rays)
    np.testing.assert_allclose(du, np.broadcast_to([1 / rig.fx, 0, 0], du.shape), atol=1e-12)
    np.testing.assert_allclose(dv, np.broadcast_to([0, 1 / rig.fx, 0], dv.shape), atol=1e-12)


def _pole_scene(radius):
    """Dark thin poles in front of a uniform white wall, flat lighting (brightness = albedo)."""
    sc = Scene(sun=(0.0, 1.0, 0.0), ambient=1.0)
    sc.add(Quad((-20.0, -15.0, 12.0), (40.0, 0.0, 0.0), (0.0, 30.0, 0.0),
                Material("plain", 0.8, 0.0, 1.0)))
    xs = np.arange(-2.0, 2.01, 0.37)
    for x in xs:
        sc.add(Cylinder((float(x), -5.0, 6.0), radius, 12.0, Material("plain", 0.1, 0.0, 1.0)))
    return sc, xs


def _pole_widths(img):
    """Per pole: the covered width in pixels of one image row, from its darkening."""
    ink = (0.8 - img) / 0.7
    lab, n = ndimage.label(ink > 1e-6)
    return np.array([ink[lab == k].sum() for k in range(1, n + 1)])


@pytest.mark.parametrize("radius", [0.006, 0.011])
def test_supersampling_gives_thin_poles_their_true_width_in_both_views(radius):
    """Sub-pixel poles (0.4 and 0.7 px wide): one ray per pixel draws them 0 or 1 px wide,
    differently in the two views; 3x3 rays draw their coverage, alike in both views."""
    sc, xs = _pole_scene(radius)
    true_width = 2 * radius * make_rig(SCALE).fx / 6.0
    row = 96
    out = {}
    for n in (1, 3):
        left, right, gt = _stereo(sc, supersample=n, pos=(0.0, 0.0, 0.0))
        wl, wr = _pole_widths(left[row:row + 1]), _pole_widths(right[row:row + 1])
        out[n] = (wl, wr)
        assert np.all(gt[row] > 0)
    wl, wr = out[3]
    assert len(wl) == len(wr) == len(xs)  # every pole is seen
    assert np.abs(wl - true_width).max() < 0.12 and np.abs(wr - true_width).max() < 0.12
    wl1, wr1 = out[1]
    assert set(np.round(np.concatenate([wl1, wr1]), 6)) <= {1.0}  # whole pixels or nothing
    assert len(wl1) < len(xs) or len(wr1) < len(xs) or np.abs(wl1 - true_width).max() > 0.25


def test_supersampling_leaves_ground_truth_alone_and_is_deterministic():
    a = render_frame("flower_box", 40, scale=SCALE, supersample=1)
    b = render_frame("flower_box", 40, scale=SCALE, supersample=2)
    c = render_frame("flower_box", 40, scale=SCALE, supersample=2)
    np.testing.assert_array_equal(a.disparity, b.disparity)
    np.testing.assert_array_equal(a.disparity_right, b.disparity_right)
    np.testing.assert_array_equal(a.label, b.label)
    np.testing.assert_array_equal(a.walkable, b.walkable)
    assert not np.array_equal(a.left, b.left)
    np.testing.assert_array_equal(b.left, c.left)
    np.testing.assert_array_equal(b.right, c.right)
    # the anti-aliased image is the smoother one, but not a blur: mean level unchanged
    assert abs(float(a.left.mean()) - float(b.left.mean())) < 1.0
    with pytest.raises(ValueError):
        render_frame("flower_box", 40, scale=SCALE, supersample=0)


def test_supersampled_raw_render_still_rectifies_onto_the_rectified_render():
    """Distorted cameras supersample through the local ray derivatives."""
    from bvs.sim.frame import _rig

    f = render_frame("sidewalk", 33, scale=SCALE, raw=True, rectified=True, photometric=False,
                     supersample=2)
    rig = _rig(SCALE, True)
    maps = cv2.initUndistortRectifyMap(rig.K1, rig.D1, rig.R1, rig.P1, rig.size, cv2.CV_32FC1)
    rect = cv2.remap(f.left, *maps, cv2.INTER_LINEAR).astype(np.float64)
    w, h = rig.size
    valid = (maps[0] > 1) & (maps[0] < w - 2) & (maps[1] > 1) & (maps[1] < h - 2)
    valid[:6], valid[-6:], valid[:, :6], valid[:, -6:] = False, False, False, False
    assert np.abs(rect - f.rect_left)[valid].mean() < 2.5
