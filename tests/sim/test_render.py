"""Renderer tests: photometric agreement through the GT disparity, geometry, labels, scenes."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage

from bvs.sim import SCENES, Photometric, accessible_section, render_frame
from bvs.sim.camera import camera_rotation, make_rig
from bvs.sim.render import pinhole_rays, render_view
from bvs.sim.scene import Box, Material, Quad, Scene

SCALE = 0.25


def warp_right_to_left(f, disparity=None):
    """Right image sampled at ``x - d`` and the mask of visible (non-occluded) pixels."""
    d = f.disparity if disparity is None else disparity
    h, w = d.shape
    xx, yy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    mx = xx - d
    warped = cv2.remap(f.right.astype(np.float32), mx, yy, cv2.INTER_LINEAR)
    d_right = cv2.remap(f.disparity_right, mx, yy, cv2.INTER_NEAREST)
    visible = (f.disparity > 0) & (mx >= 1) & (mx <= w - 2) & (
        np.abs(d_right - f.disparity) < 0.5)
    return warped, visible


@pytest.mark.parametrize("video", ["sidewalk", "corridor", "street", "flower_box"])
def test_right_view_warped_by_gt_disparity_reproduces_left(video):
    f = render_frame(video, 35, scale=SCALE, photometric=False)
    warped, visible = warp_right_to_left(f)
    assert visible.mean() > 0.85
    err = np.abs(warped - f.left)[visible]
    assert err.mean() < 1.2, err.mean()  # measured 0.6-1.0 grey levels (supersampled)
    assert np.median(err) < 0.45
    # a disparity off by 1.5 px must break the agreement (the test can fail)
    wrong, _ = warp_right_to_left(f, np.where(f.disparity > 0, f.disparity + 1.5, 0))
    assert np.abs(wrong - f.left)[visible].mean() > 2.5 * err.mean()
    # and so must a sub-pixel bias of 0.3 px either way (a pixel-centre mix-up is 0.5)
    for off in (-0.3, 0.3):
        wrong, _ = warp_right_to_left(f, np.where(f.disparity > 0, f.disparity + off, 0))
        assert np.abs(wrong - f.left)[visible].mean() > 1.4 * err.mean(), off


def test_photometric_agreement_with_camera_effects_up_to_gain():
    """With gain mismatch and noise on, the warp agrees after a linear gain fit."""
    f = render_frame("alley", 40, scale=SCALE, photometric=True)
    warped, visible = warp_right_to_left(f)
    a, b = np.polyfit(warped[visible], f.left[visible].astype(np.float64), 1)
    assert 0.85 < a < 1.0  # the right camera is a few percent brighter
    resid = np.abs(a * warped[visible] + b - f.left[visible])
    assert np.median(resid) < 2.5


def test_gt_disparity_triangulates_onto_the_floor():
    """Reprojecting the GT disparity of floor pixels gives world height 0 (flat corridor)."""
    f = render_frame("corridor", 20, scale=SCALE, photometric=False)
    rig = make_rig(SCALE)
    pos, yaw, pitch, roll = f.pose
    pts = cv2.reprojectImageTo3D(f.disparity, rig.Q)  # camera coordinates
    world = pts @ camera_rotation(yaw, pitch, roll).T + pos
    floor = f.walkable
    assert floor.mean() > 0.3
    assert np.abs(world[..., 1][floor]).max() < 1e-3
    assert np.abs(world[..., 1][~floor & (f.disparity > 0)]).max() > 0.5  # walls, doors


@pytest.mark.parametrize("video", ["sidewalk", "ladder", "railing", "car", "pan"])
def test_label_is_connected_to_bottom_border(video):
    f = render_frame(video, 45, scale=SCALE, photometric=False)
    lab = f.label > 0
    assert set(np.unique(f.label)) <= {0, 255}
    assert lab.any()
    assert not (lab & ~f.walkable).any()
    comps, n = ndimage.label(lab)
    bottom = set(np.unique(comps[-1])) - {0}
    assert set(range(1, n + 1)) == bottom
    # per column: one run from the bottom row up
    runs = np.diff(lab[::-1].astype(np.int8), axis=0)
    assert (runs <= 0).all()
    # walkable ground beyond obstacles exists but is not labelled
    assert (f.walkable & ~lab).any()


def test_accessible_section_stops_at_first_obstacle():
    w = np.ones((6, 3), bool)
    w[2, 1] = False
    w[:, 2] = False
    w[5, 2] = True
    got = accessible_section(w)
    assert got[:, 0].all()
    assert got[3:, 1].all() and not got[:3, 1].any()
    assert got[:, 2].tolist() == [False] * 5 + [True]


def _curb_scene(height):
    pave = Material("noise", 0.5, 0.3, 0.3)
    sc = Scene(step_limit=0.15)
    sc.add(Quad((-5, 0, -5), (10, 0, 0), (0, 0, 40), pave, ground=True))
    sc.add(Box((0.0, height / 2, 4.0), (10.0, height, 1.0), pave, walk_top=True,
               climbable=True))
    return sc


@pytest.mark.parametrize("height,walkable", [(0.10, True), (0.30, False)])
def test_curb_counts_as_obstacle_only_above_step_limit(height, walkable):
    rig = make_rig(SCALE)
    prims, mats, corners = _curb_scene(height).pack()
    R = camera_rotation(0.0, np.radians(25), 0.0)
    pos = np.array([0.0, 1.4, 0.0])
    _, depth, walk = render_view(prims, mats, corners, pinhole_rays(rig.K1, rig.size), R, pos,
                                 rig.K1, sun=(0.3, 1, -0.3), ambient=0.5, sky=0.9)
    lab = accessible_section((walk > 0) & (depth > 0))
    col = rig.size[0] // 2
    # rows that see the curb's vertical front face (Z = 3.5) in the middle column
    hit = (pinhole_rays(rig.K1, rig.size)[:, col] @ R.T) * depth[:, col, None] + pos
    z_world = hit[:, 2]
    face = (np.abs(z_world - 3.5) < 1e-3) & (hit[:, 1] < height - 0.01)
    assert face.any()
    assert bool(walk[face, col].all()) == walkable
    beyond = z_world > 5.0
    assert bool(lab[beyond, col].any()) == walkable


@pytest.mark.parametrize("video", list(SCENES))
def test_every_named_scene_renders(video):
    f = render_frame(video, 30, scale=0.1, photometric=True)
    h, w = f.left.shape
    assert (w, h) == (103, 77) and f.right.shape == (h, w)
    assert f.left.dtype == np.uint8 and f.disparity.dtype == np.float32
    assert f.left.std() > 5  # not blank
    assert (f.disparity > 0).mean() > 0.3
    assert f.label.any(), "the walker always sees some accessible ground"
    assert SCENES[video].display and SCENES[video].description


def test_photometric_off_is_noise_free_and_on_is_seeded():
    a = render_frame("hedge", 31, scale=0.1, photometric=False)
    b = render_frame("hedge", 31, scale=0.1, photometric=False, seed=0)
    assert np.array_equal(a.left, b.left)
    n1 = render_frame("hedge", 31, scale=0.1, seed=3)
    n2 = render_frame("hedge", 31, scale=0.1, seed=3)
    n3 = render_frame("hedge", 31, scale=0.1, seed=4)
    assert np.array_equal(n1.left, n2.left) and np.array_equal(n1.right, n2.right)
    assert not np.array_equal(n1.left, n3.left)
    assert Photometric.off().read_noise == 0


def test_camera_pitch_roll_oscillate_and_leveled_is_level():
    pitches, rolls = [], []
    for k in range(0, 60, 2):
        _, _, p, r = render_frame("sidewalk", k, scale=0.05, photometric=False).pose
        pitches.append(np.degrees(p))
        rolls.append(np.degrees(r))
    assert 10 <= np.mean(pitches) <= 35 and np.ptp(pitches) > 3 and np.ptp(rolls) > 3
    lev = [np.degrees(render_frame("sidewalk_leveled", k, scale=0.05).pose[2])
           for k in range(0, 60, 5)]
    assert np.abs(lev).max() < 6


def test_view_culling_does_not_change_the_image():
    """Tile binning of culled primitives gives the same pixels as testing every primitive."""
    from bvs.sim.frame import _rig, _scene

    sc, walk, phases = _scene("sidewalk", 0)
    rig = _rig(SCALE, False)
    prims, mats, corners = sc.pack(3.0)
    pos, yaw, pitch, roll = walk.pose(3.0, phases)
    R = camera_rotation(yaw, pitch, roll)
    rays = pinhole_rays(rig.K1, rig.size)
    kw = dict(sun=sc.sun, ambient=sc.ambient, sky=sc.sky)
    culled = render_view(prims, mats, corners, rays, R, pos, rig.K1, **kw)
    full = render_view(prims, mats, corners, rays, R, pos, rig.K1, cull=False, **kw)
    for a, b in zip(culled, full):
        np.testing.assert_array_equal(a, b)
    # a distorted camera: conservative rectangles through the undistorted ray positions
    raw = _rig(SCALE, True)
    rays = raw.rays.get("L")
    if rays is None:
        from bvs.sim.camera import undistorted_rays
        rays = undistorted_rays(raw.K1, raw.D1, raw.size)
    culled = render_view(prims, mats, corners, rays, R, pos, raw.K1, distorted=True, **kw)
    full = render_view(prims, mats, corners, rays, R, pos, raw.K1, cull=False, **kw)
    for a, b in zip(culled, full):
        np.testing.assert_array_equal(a, b)


def test_low_step_in_passage_is_walkable_and_labelled():
    f = render_frame("passage", 200, scale=SCALE, photometric=False)
    rig = make_rig(SCALE)
    pos, yaw, pitch, roll = f.pose
    world = cv2.reprojectImageTo3D(f.disparity, rig.Q) @ camera_rotation(yaw, pitch, roll).T + pos
    y = world[..., 1]
    lab = f.label > 0
    assert (lab & (np.abs(y - 0.1) < 1e-3)).sum() > 50     # the step's top, beyond it
    assert (lab & (y > 0.01) & (y < 0.09)).sum() > 5       # its 0.1 m front face


def test_sun_shadow_of_a_box_falls_where_geometry_says():
    from bvs.sim.shadow import build_shadow_map

    pave = Material("noise", 0.5, 0.2, 0.3)
    sc = Scene(sun=(1.0, 1.0, 0.0), ambient=0.5)
    sc.add(Quad((-6, 0, -2), (12, 0, 0), (0, 0, 20), pave, ground=True))
    sc.add(Box((0.0, 0.5, 5.0), (1.0, 1.0, 1.0), pave))
    prims, mats, corners = sc.pack()
    shadow = build_shadow_map(*sc.static(), sc.sun, (-6, -1, -2), (6, 3, 18), texel=0.02)
    rig = make_rig(SCALE)
    R = camera_rotation(0.0, np.radians(25), 0.0)
    pos = np.array([0.0, 1.4, 0.0])
    rays = pinhole_rays(rig.K1, rig.size)
    kw = dict(sun=sc.sun, ambient=sc.ambient, sky=0.9)
    lit, depth, _ = render_view(prims, mats, corners, rays, R, pos, rig.K1, **kw)
    shaded, depth2, _ = render_view(prims, mats, corners, rays, R, pos, rig.K1, shadow=shadow,
                                    **kw)
    assert np.array_equal(depth, depth2)
    hit = (rays @ R.T) * depth[..., None] + pos
    ground = (depth > 0) & (np.abs(hit[..., 1]) < 1e-3)
    # sun at 45 degrees from +X: the 1 m box shades X in [-1.5, -0.5] beside it
    inside = ground & (hit[..., 0] > -1.4) & (hit[..., 0] < -0.6) & (
        np.abs(hit[..., 2] - 5.0) < 0.4)
    outside = ground & ((hit[..., 0] > 0.6) | (hit[..., 2] < 4.0))
    assert inside.sum() > 20 and outside.sum() > 100
    lam = 1 / np.sqrt(2)  # n·L on the ground
    np.testing.assert_allclose(shaded[inside] / lit[inside], 0.5 / (0.5 + 0.5 * lam), rtol=1e-4)
    np.testing.assert_array_equal(shaded[outside], lit[outside])
