"""Analytic scenes with their expected masks, shared by the detector tests.

Each scene is a disparity map of :mod:`bvs.testing.scenes` (a camera 1.4 m above a
ground plane, baseline 0.12 m) and two masks: ``ground`` (ground pixels a per-pixel
detector must accept) and ``obstacle`` (obstacle pixels it must refuse), both leaving out
a margin of ``MARGIN`` rows above each obstacle's foot, where an obstacle face is within
any detector's tolerance of the ground, and the image border of ``BORDER`` pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bvs.guide import Camera
from bvs.testing.scenes import add_box, add_pole, ground_plane

H, W, FOCAL = 192, 256, 220.0
MARGIN, BORDER = 25, 6
CAMERA = Camera(FOCAL, 0.12, (W - 1) / 2, (H - 1) / 2)


@dataclass(frozen=True)
class Scene:
    name: str
    disparity: np.ndarray
    ground: np.ndarray       # must be accessible (per pixel)
    obstacle: np.ndarray     # must not be accessible
    reachable: np.ndarray    # the thesis' accessible section: ground below every obstacle


def _scene(name, d, boxes=()):
    obstacle = np.zeros(d.shape, bool)
    for x0, x1, top, foot in boxes:
        obstacle[top:foot, x0:x1] = True
    ground = (d > 0) & ~obstacle
    reach = np.logical_and.accumulate(ground[::-1], axis=0)[::-1]
    keep = np.zeros(d.shape, bool)
    keep[BORDER:-BORDER, BORDER:-BORDER] = True
    near = np.zeros(d.shape, bool)
    for x0, x1, top, foot in boxes:
        near[max(0, top - MARGIN):foot + MARGIN, max(0, x0 - MARGIN):x1 + MARGIN] = True
    obst = obstacle.copy()
    for x0, x1, top, foot in boxes:
        obst[max(top, foot - MARGIN):foot, x0:x1] = False
        obst[top:top + BORDER, x0:x1] = False
        obst[top:foot, x0:x0 + BORDER] = False
        obst[top:foot, x1 - BORDER:x1] = False
    return Scene(name, d, ground & keep & ~near, obst & keep, reach)


def scenes(roll: float = 0.1) -> list[Scene]:
    """flat ground, pitch and roll, a box, a wall, a pole."""
    flat = ground_plane((H, W), FOCAL, pitch=0.4)
    box = (80, 170, 60, 150)
    wall = (0, W, 0, 110)
    pole = (120, 136, 0, 160)
    return [
        _scene("flat", flat),
        _scene("pitch_roll", ground_plane((H, W), FOCAL, pitch=0.3, roll=roll)),
        _scene("box", add_box(flat, *box), [box]),
        _scene("wall", add_box(flat, *wall), [wall]),
        _scene("pole", add_pole(flat, pole[0], pole[1] - pole[0], pole[3]), [pole]),
    ]


def check_mask(scene: Scene, mask: np.ndarray, ground_ok: float = 0.95,
               obstacle_ok: float = 0.02) -> None:
    """At least ``ground_ok`` of the ground and at most ``obstacle_ok`` of the obstacle
    is accessible in ``mask``."""
    got_ground = mask[scene.ground].mean()
    assert got_ground >= ground_ok, f"{scene.name}: {got_ground:.3f} of the ground accessible"
    if scene.obstacle.any():
        got_obst = mask[scene.obstacle].mean()
        assert got_obst <= obstacle_ok, f"{scene.name}: {got_obst:.3f} of the obstacle accessible"
