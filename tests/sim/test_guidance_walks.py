"""The guidance walks of ``bvs sim`` (issue 12): each renders, is registered, and its
ground truth has the property it was made for (checked on the exact 3-D points)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bvs.cli.main import main
from bvs.sim import GUIDANCE_WALKS, SCENES, THESIS_VIDEOS, generate, make_rig, render_frame
from bvs.sim.camera import camera_rotation
from bvs.sim.writer import frame_counts, parse_videos

SCALE = 0.2
WALKS = ["obstacle_ahead", "turning_path", "narrowing_passage", "kerb", "overhang"]
HALF = 0.4          # half the 0.8 m corridor of bvs.guide.advise


def points(video: str, frame: int):
    """World points (N, 3) of the frame's pixels with a GT disparity, the walker's ground
    position and heading, and whether each point is in the accessible section."""
    f = render_frame(video, frame, scale=SCALE, photometric=False, supersample=1)
    rig = make_rig(SCALE)
    h, w = f.disparity.shape
    vv, uu = np.mgrid[0:h, 0:w]
    ok = f.disparity > 0
    Z = rig.fx * rig.baseline / f.disparity[ok]
    K = rig.K1
    cam = np.stack([(uu[ok] - K[0, 2]) / K[0, 0] * Z, (vv[ok] - K[1, 2]) / K[1, 1] * Z, Z], 1)
    pos, yaw, pitch, roll = f.pose
    world = pos + cam @ camera_rotation(yaw, pitch, roll).T
    return world, pos, yaw, f.label[ok] > 0


def ahead(world, pos, heading=0.0):
    """(along, across) of the points relative to the walker, along ``heading`` (radians)."""
    dx, dz = world[:, 0] - pos[0], world[:, 2] - pos[2]
    c, s = math.cos(heading), math.sin(heading)
    return dx * s + dz * c, dx * c - dz * s


def nearest_in_corridor(video, frame, lo=0.1, hi=2.0):
    world, pos, _, _ = points(video, frame)
    along, across = ahead(world, pos)
    sel = (np.abs(across) < HALF) & (world[:, 1] > lo) & (world[:, 1] < hi) & (along > 0)
    return float(along[sel].min()) if sel.any() else math.inf, world[sel]


def test_registered_listed_and_selected(capsys):
    assert GUIDANCE_WALKS == WALKS
    assert len(THESIS_VIDEOS) == 20 and not set(WALKS) & set(THESIS_VIDEOS)
    assert parse_videos("all") == THESIS_VIDEOS          # 'all' stays the 20 thesis videos
    assert parse_videos("guidance") == WALKS
    assert parse_videos("Obstacle Ahead,sign") == ["obstacle_ahead", "sign"]
    assert frame_counts(["kerb", "sign"], "thesis") == {"kerb": 90, "sign": 137}
    assert main(["sim", "--list"]) == 0
    out = capsys.readouterr().out
    for name in WALKS:
        assert name in out and SCENES[name].display in out


def test_guidance_walk_is_labelled_on_every_frame(tmp_path):
    generate(tmp_path, videos="kerb,sign", frames=32, scale=0.1, progress=False)
    assert len(list((tmp_path / "meta" / "section" / "kerb").iterdir())) == 32
    assert [p.name for p in (tmp_path / "meta" / "section" / "sign").iterdir()] == [
        "frame_00030.png"]


@pytest.mark.parametrize("video", WALKS)
def test_every_guidance_walk_renders(video):
    for k in (0, 89):
        f = render_frame(video, k, scale=0.1)
        assert f.left.std() > 5 and (f.disparity > 0).mean() > 0.3
        assert f.label.any(), "the walker always sees some accessible ground"


def test_obstacle_ahead_gets_closer_to_a_stop():
    dist = [nearest_in_corridor("obstacle_ahead", k)[0] for k in (0, 30, 60, 89)]
    assert all(a > b for a, b in zip(dist, dist[1:-1], strict=False)), dist
    assert dist[0] > 4.0 and 0.9 < dist[-1] < 1.5, dist


def test_turning_path_turns_right():
    world, pos, _, lab = points("turning_path", 30)
    along, across = ahead(world, pos)
    straight = (np.abs(across) < HALF) & (world[:, 1] > 0.1) & (along > 0)
    assert along[straight].min() < 6.0          # the hedge of the bend closes straight ahead
    g = world[lab]
    # accessible ground to the right of the first leg's hedge: the path goes on there
    assert ((g[:, 0] > 1.5) & (g[:, 2] > 6.0)).sum() > 20
    assert math.degrees(points("turning_path", 89)[2]) > 30  # and the walker turns


def test_narrowing_passage_closes_ahead():
    def width_at(k, dist):
        world, pos, _, _ = points("narrowing_passage", k)
        along, across = ahead(world, pos)
        sel = (np.abs(along - dist) < 0.15) & (world[:, 1] > 0.3)
        return float(across[sel & (across > 0)].min() - across[sel & (across < 0)].max())

    widths = [width_at(k, 2.0) for k in (0, 30, 50)]
    assert widths[0] > widths[1] > widths[2], widths
    assert widths[-1] < 2 * HALF                   # narrower than the corridor
    assert nearest_in_corridor("narrowing_passage", 89)[0] < 1.5


def test_kerb_is_low_and_reached():
    dist, obstacle = nearest_in_corridor("kerb", 89, hi=2.5)
    assert dist < 1.5
    near = obstacle[np.abs(obstacle[:, 2] - obstacle[:, 2].min()) < 0.3]
    assert near[:, 1].max() < 0.25           # the kerb face: 0.2 m, above the 0.1 m floor


def test_overhang_is_above_the_ground_and_the_ground_below_it_is_accessible():
    dist, obstacle = nearest_in_corridor("overhang", 89)
    assert dist < 1.5
    near = obstacle[obstacle[:, 2] - obstacle[:, 2].min() < 2.0]
    assert near[:, 1].min() > 1.5            # nothing below head height there
    world, pos, _, lab = points("overhang", 89)
    along, across = ahead(world[lab], pos)
    # the accessible section runs on under and beyond the sign: a ground detector alone
    # sees a free path
    assert along[np.abs(across) < HALF].max() > dist + 3.0
