"""bvs.guide.advise on analytic ray-cast scenes under a pitched and rolled pinhole camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bvs.errors import BVSError
from bvs.guide import advice as core
from bvs.guide import advise, fit_ground_plane
from bvs.testing import guide_scenes as gs

POSES = [(15.0, 0.0), (25.0, 6.0), (32.0, -8.0)]       # (pitch, roll) in degrees


def run(scene, **kw):
    r = gs.render_scene(scene)
    return r, advise(r.disparity, r.accessible, r.camera, **kw)


@pytest.mark.parametrize("pitch,roll", POSES)
def test_plane_fit_recovers_height_pitch_and_roll(pitch, roll):
    r = gs.render_scene(gs.flat(pitch_deg=pitch, roll_deg=roll, height=1.3))
    p = fit_ground_plane(r.disparity, r.accessible, r.camera)
    assert p.height_m == pytest.approx(1.3, abs=1e-3)
    assert p.pitch_deg == pytest.approx(pitch, abs=0.1)
    assert abs(p.roll_deg) == pytest.approx(abs(roll), abs=0.1)


@pytest.mark.parametrize("pitch,roll", POSES)
def test_flat_ground_is_free_to_max_range_straight_ahead(pitch, roll):
    _, a = run(gs.flat(pitch_deg=pitch, roll_deg=roll))
    assert a.free_distance_m == 10.0
    assert a.heading_deg == 0.0
    assert not a.blocked and a.obstacles == () and a.plane_source == "fit"
    _, a = run(gs.flat(pitch_deg=pitch, roll_deg=roll), max_range=6.0)
    assert a.free_distance_m == 6.0


@pytest.mark.parametrize("pitch,roll", POSES)
def test_wall_at_1_5_m_blocks(pitch, roll):
    # walking up to it: at 15 degrees of pitch the wall hides all the ground, and the
    # plane of the frame before is used
    _, before = run(gs.flat(pitch_deg=pitch, roll_deg=roll))
    _, a = run(gs.wall(1.5, pitch_deg=pitch, roll_deg=roll), previous=before)
    assert a.blocked and a.plane_source == ("previous" if pitch < 20 else "fit")
    assert a.free_distance_m == pytest.approx(1.5, rel=0.1)
    bearing, distance, width = a.obstacles[0]
    assert abs(bearing) < 10 and distance == pytest.approx(1.5, rel=0.1) and width > 1.0


@pytest.mark.parametrize("distance", [2.5, 4.0, 7.0])
def test_wall_distance_within_10_percent(distance):
    _, a = run(gs.wall(distance, pitch_deg=20.0, roll_deg=4.0))
    assert not a.blocked
    assert a.free_distance_m == pytest.approx(distance, rel=0.1)
    assert a.obstacles[0][1] == pytest.approx(distance, rel=0.1)


@pytest.mark.parametrize("pitch,roll", POSES)
def test_obstacle_on_the_left_half_heads_right(pitch, roll):
    _, a = run(gs.left_obstacle(2.5, pitch_deg=pitch, roll_deg=roll))
    assert 0 < a.heading_deg <= 45
    assert a.free_distance_m == pytest.approx(2.5, rel=0.1)      # straight ahead hits it
    assert a.reach_at(a.heading_deg) > 2 * a.free_distance_m
    assert a.obstacles[0][0] < 0                                 # the obstacle is left
    # the mirror scene heads left
    mirror = gs.GuideScene(boxes=(gs.Box(-0.1, 2.0, 2.5, 3.1, 1.2),), pitch_deg=pitch,
                           roll_deg=-roll)
    _, b = run(mirror)
    assert b.heading_deg == pytest.approx(-a.heading_deg, abs=2.5)
    assert b.obstacles[0][0] > 0


def test_nearest_obstacle_first_with_bearing_distance_width():
    scene = gs.GuideScene(boxes=(gs.Box(1.0, 1.6, 4.0, 4.4, 1.0),      # right, 4 m
                                 gs.Box(-1.3, -0.9, 2.0, 2.3, 1.0)),   # left, 2 m
                          pitch_deg=20.0)
    _, a = run(scene)
    assert len(a.obstacles) == 2
    (b1, d1, w1), (b2, d2, w2) = a.obstacles
    assert d1 < d2
    assert b1 == pytest.approx(math.degrees(math.atan2(-1.1, 2.0)), abs=4)
    assert d1 == pytest.approx(math.hypot(0.9, 2.0), rel=0.1)
    assert w1 == pytest.approx(0.4, abs=0.2)
    assert b2 == pytest.approx(math.degrees(math.atan2(1.3, 4.0)), abs=4)
    assert d2 == pytest.approx(math.hypot(1.0, 4.0), rel=0.1)
    assert w2 == pytest.approx(0.6, abs=0.25)
    assert a.free_distance_m == 10.0                      # both are beside the corridor


@pytest.mark.parametrize("pitch,roll", POSES)
def test_turning_path_heads_into_the_turn(pitch, roll):
    _, right = run(gs.turning_path(1.0, pitch_deg=pitch, roll_deg=roll))
    _, left = run(gs.turning_path(-1.0, pitch_deg=pitch, roll_deg=-roll))
    assert 5 < right.heading_deg <= 45
    assert -45 <= left.heading_deg < -5
    assert right.heading_deg == pytest.approx(-left.heading_deg, abs=2.5)
    assert right.free_distance_m < 4.5                   # straight ahead leaves the path
    assert right.reach_at(right.heading_deg) > right.free_distance_m + 1.0


def test_all_invalid_disparities_block_without_a_plane():
    r = gs.render_scene(gs.flat())
    for d in (np.full_like(r.disparity, -10.0), np.full_like(r.disparity, np.nan)):
        a = advise(d, r.accessible, r.camera)
        assert a.plane is None and a.plane_source == "none"
        assert a.blocked and a.free_distance_m == 0.0 and a.obstacles == ()


def test_scattered_invalid_disparities_change_nothing():
    r = gs.render_scene(gs.left_obstacle(2.5, pitch_deg=22.0))
    clean = advise(r.disparity, r.accessible, r.camera)
    rng = np.random.default_rng(3)
    d = r.disparity.copy()
    d[rng.random(d.shape) < 0.3] = -10.0
    d[rng.random(d.shape) < 0.05] = np.nan
    a = advise(d, r.accessible, r.camera)
    assert a.heading_deg == clean.heading_deg
    assert a.free_distance_m == pytest.approx(clean.free_distance_m, rel=0.05)


def test_too_little_ground_blocks_and_falls_back_to_the_last_plane():
    r = gs.render_scene(gs.wall(2.5, pitch_deg=20.0))
    good = advise(r.disparity, r.accessible, r.camera)
    assert good.plane_source == "fit" and not good.blocked
    little = np.zeros_like(r.accessible)
    little[-3:, 250:262] = True                         # a few pixels: no fit
    a = advise(r.disparity, little, r.camera)
    assert a.plane_source == "none" and a.blocked and a.free_distance_m == 0.0
    b = advise(r.disparity, little, r.camera, previous=good)
    assert b.plane_source == "previous" and b.plane == good.plane
    assert b.blocked                                    # no accessible ground ahead
    assert b.obstacles[0][1] == pytest.approx(2.5, rel=0.1)   # the wall is still seen


def test_mask_of_another_size_is_an_error():
    r = gs.render_scene(gs.flat(shape=(96, 128), focal=100.0))
    with pytest.raises(BVSError, match="accessible mask is 64x96"):
        advise(r.disparity, np.ones((96, 64), bool), r.camera)
    assert advise(r.disparity, r.accessible.astype(np.uint8) * 255, r.camera).heading_deg == 0


def test_obstacle_appears_at_once_and_clears_with_the_rise_time_constant():
    flat = gs.render_scene(gs.flat(pitch_deg=20.0))
    wall = gs.render_scene(gs.wall(1.2, pitch_deg=20.0))
    a = advise(flat.disparity, flat.accessible, flat.camera)
    b = advise(wall.disparity, wall.accessible, wall.camera, previous=a)
    assert b.blocked and b.free_distance_m == pytest.approx(b.raw_free_distance_m, abs=1e-3)
    c = advise(flat.disparity, flat.accessible, flat.camera, previous=b)
    alpha = 1 - math.exp(-1 / (core.FRAME_RATE * core.TAU_RISE_S))
    expected = b.free_distance_m + alpha * (10.0 - b.free_distance_m)
    assert c.free_distance_m == pytest.approx(expected, abs=1e-3)
    seq = [c]
    for _ in range(45):                                  # 6 time constants
        seq.append(advise(flat.disparity, flat.accessible, flat.camera, previous=seq[-1]))
    frees = [s.free_distance_m for s in seq]
    assert all(x < y for x, y in zip(frees, frees[1:]) if y < 9.99)
    assert frees[-1] > 9.9 and not seq[-1].blocked


def test_blocked_has_hysteresis():
    near = gs.render_scene(gs.wall(1.4, pitch_deg=20.0))
    far = gs.render_scene(gs.wall(1.7, pitch_deg=20.0))
    free = gs.render_scene(gs.wall(2.6, pitch_deg=20.0))
    a = advise(near.disparity, near.accessible, near.camera)
    assert a.blocked
    assert not advise(far.disparity, far.accessible, far.camera).blocked   # without memory
    b = advise(far.disparity, far.accessible, far.camera, previous=a)
    assert b.blocked                                          # 1.7 < 1.5 + 0.5
    c = b
    for _ in range(20):                                        # 2.6 m clears it
        c = advise(free.disparity, free.accessible, free.camera, previous=c)
    assert not c.blocked


def test_heading_does_not_chatter_between_equal_sides():
    # a pole straight ahead: left and right are equally good
    r = gs.render_scene(gs.GuideScene(boxes=(gs.Box(-0.2, 0.2, 2.0, 2.4, 2.0),),
                                      pitch_deg=20.0))
    a = advise(r.disparity, r.accessible, r.camera)
    assert a.heading_deg != 0
    mirror = np.ascontiguousarray(r.disparity[:, ::-1])
    mask = np.ascontiguousarray(r.accessible[:, ::-1])
    seq = [a]
    for i in range(6):
        d, m = (mirror, mask) if i % 2 == 0 else (r.disparity, r.accessible)
        seq.append(advise(d, m, r.camera, previous=seq[-1]))
    assert len({np.sign(s.heading_deg) for s in seq}) == 1


def test_heading_follows_the_time_constant():
    left = gs.render_scene(gs.left_obstacle(2.5, pitch_deg=20.0))
    flat = gs.render_scene(gs.flat(pitch_deg=20.0))
    a = advise(left.disparity, left.accessible, left.camera)
    b = advise(flat.disparity, flat.accessible, flat.camera, previous=a)
    alpha = 1 - math.exp(-1 / (core.FRAME_RATE * core.TAU_HEADING_S))
    assert b.target_heading_deg == 0.0                       # straight ahead wins the tie
    assert b.heading_deg == pytest.approx(a.heading_deg * (1 - alpha), abs=1e-3)


def test_full_size_frame_and_bad_arguments():
    r = gs.render_scene(gs.left_obstacle(3.0, shape=(768, 1028), focal=800.0,
                                         pitch_deg=20.0))
    a = advise(r.disparity, r.accessible, r.camera)
    assert a.heading_deg > 0 and a.free_distance_m == pytest.approx(3.0, rel=0.1)
    with pytest.raises(BVSError, match="corridor_width"):
        advise(r.disparity, r.accessible, r.camera, corridor_width=0)
    with pytest.raises(BVSError, match="2-D"):
        advise(r.disparity[None], r.accessible, r.camera)


def test_overhang_and_kerb_are_obstacles_a_flat_patch_is_not():
    def ahead(box, flat_is_ground=False):
        r = gs.render_scene(gs.GuideScene(boxes=(box,), pitch_deg=20.0))
        # the mask of a detector that sees the ground under the sign (every ground pixel),
        # and a 4 cm mat as ground too
        mask = r.disparity > 0 if flat_is_ground else r.ground
        return advise(r.disparity, mask, r.camera)

    sign = ahead(gs.Box(-1.0, 1.0, 3.0, 3.1, top=2.3, bottom=1.6))     # at head height
    assert sign.free_distance_m == pytest.approx(3.0, rel=0.1)
    kerb = ahead(gs.Box(-3.0, 3.0, 4.0, 4.3, top=0.15))
    assert kerb.free_distance_m == pytest.approx(4.0, rel=0.1)
    mat = ahead(gs.Box(-1.0, 1.0, 4.0, 5.0, top=0.04), True)            # 4 cm: walk over it
    assert mat.free_distance_m == 10.0
    high = ahead(gs.Box(-1.0, 1.0, 3.0, 3.1, top=3.5, bottom=2.5))      # above the head
    assert high.free_distance_m == 10.0
