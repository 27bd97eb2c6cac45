"""Analytic scenes for the guidance tests: exact disparities by ray casting.

World frame: X right, Y up, Z forward; the ground is ``Y = 0`` and the left camera sits at
``(0, height, 0)``, oriented by :func:`bvs.sim.camera.camera_rotation` (pitch > 0 looks
down, roll about the optical axis). Obstacles are axis-aligned boxes standing on the
ground; ``path`` (optional) is a list of ground rectangles, the only ground that is
accessible (the rest is, say, grass). The accessible mask is the thesis' hand label:
accessible ground reachable straight up from the bottom row of its column.

Examples
--------
>>> s = render_scene(GuideScene(shape=(96, 128), focal=100.0))
>>> s.disparity.shape, bool(s.accessible[-1].all()), s.camera.focal_px
((96, 128), True, 100.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..guide.camera import Camera
from ..sim.camera import camera_rotation
from .scenes import INVALID

__all__ = ["Box", "GuideScene", "RenderedScene", "render_scene", "flat", "wall", "left_obstacle",
           "turning_path"]


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: ``x0..x1`` (right), ``z0..z1`` (forward), ``bottom..top`` (up)."""

    x0: float
    x1: float
    z0: float
    z1: float
    top: float = 1.5
    bottom: float = 0.0


@dataclass(frozen=True)
class GuideScene:
    shape: tuple[int, int] = (384, 512)
    focal: float = 400.0
    baseline: float = 0.12
    height: float = 1.4
    pitch_deg: float = 20.0
    roll_deg: float = 0.0
    boxes: tuple[Box, ...] = ()
    path: tuple[tuple[float, float, float, float], ...] | None = None   # (x0, x1, z0, z1)
    path_polygons: tuple[np.ndarray, ...] = field(default=(), repr=False)


@dataclass
class RenderedScene:
    disparity: np.ndarray      # float32, INVALID where the ray meets nothing (sky)
    accessible: np.ndarray     # bool
    ground: np.ndarray         # bool: the pixel sees the ground
    camera: Camera
    scene: GuideScene


def _inside_polygon(x, z, poly) -> np.ndarray:
    # even-odd rule on the ground plane
    inside = np.zeros(x.shape, bool)
    n = len(poly)
    for i in range(n):
        x1, z1 = poly[i]
        x2, z2 = poly[(i + 1) % n]
        cond = (z1 > z) != (z2 > z)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x1 + (z - z1) * (x2 - x1) / (z2 - z1)
        inside ^= cond & (x < xc)
    return inside


def render_scene(scene: GuideScene) -> RenderedScene:
    """Ray-cast the scene: disparity ``d = f·B/Z`` of the nearest surface, masks."""
    h, w = scene.shape
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    ray = np.stack([(u - cx) / scene.focal, (v - cy) / scene.focal, np.ones_like(u)], -1)
    R = camera_rotation(0.0, math.radians(scene.pitch_deg), math.radians(scene.roll_deg))
    dirs = ray @ R.T                       # world direction per unit camera depth
    origin = np.array([0.0, scene.height, 0.0])
    t = np.full((h, w), np.inf)           # = camera depth Z (ray has z_cam = 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tg = np.where(dirs[..., 1] < 0, -scene.height / dirs[..., 1], np.inf)
    t = np.minimum(t, tg)
    is_ground = np.isfinite(tg)
    for b in scene.boxes:
        lo = np.array([b.x0, b.bottom, b.z0])
        hi = np.array([b.x1, b.top, b.z1])
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lo - origin) / dirs
            t2 = (hi - origin) / dirs
        tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (tmax >= tmin) & (tmin > 0)
        closer = hit & (tmin < t)
        t = np.where(closer, tmin, t)
        is_ground &= ~closer
    d = np.where(np.isfinite(t), scene.focal * scene.baseline / t, INVALID).astype(np.float32)
    on_path = is_ground.copy()
    if scene.path is not None or scene.path_polygons:
        gx = origin[0] + tg * dirs[..., 0]
        gz = origin[2] + tg * dirs[..., 2]
        inside = np.zeros((h, w), bool)
        for x0, x1, z0, z1 in scene.path or ():
            inside |= (gx >= x0) & (gx <= x1) & (gz >= z0) & (gz <= z1)
        for poly in scene.path_polygons:
            inside |= _inside_polygon(gx, gz, np.asarray(poly, float))
        on_path &= inside
    # reachable straight up from the bottom row
    blocked = np.cumsum(~on_path[::-1], axis=0)[::-1] > 0
    accessible = on_path & ~blocked
    return RenderedScene(d, accessible, is_ground,
                         Camera(scene.focal, scene.baseline, cx, cy), scene)


def flat(**kw) -> GuideScene:
    """Open flat ground."""
    return GuideScene(**kw)


def wall(distance: float = 1.5, **kw) -> GuideScene:
    """A wall across the way, ``distance`` metres ahead, 2.5 m high, 8 m wide."""
    return GuideScene(boxes=(Box(-4.0, 4.0, distance, distance + 0.2, 2.5),), **kw)


def left_obstacle(distance: float = 2.5, **kw) -> GuideScene:
    """A box filling the left half of the way, from ``x = -2`` to ``x = 0.1`` m."""
    return GuideScene(boxes=(Box(-2.0, 0.1, distance, distance + 0.6, 1.2),), **kw)


def turning_path(direction: float = 1.0, **kw) -> GuideScene:
    """A 1.4 m wide path, straight for 2.5 m, then turning 35 degrees to the right
    (``direction = 1``) or left (``-1``); the ground beside it is not accessible."""
    a = math.radians(35.0) * direction
    half = 0.7
    z_turn = 2.5
    # straight part and the turned part as polygons on the ground (x, z)
    straight = np.array([[-half, -1.0], [half, -1.0], [half, z_turn], [-half, z_turn]])
    L = 15.0
    dx, dz = math.sin(a), math.cos(a)
    nx, nz = dz, -dx
    p0 = np.array([0.0, z_turn - 0.8])
    turned = np.array([p0 + half * np.array([nx, nz]), p0 + half * np.array([nx, nz])
                       + L * np.array([dx, dz]), p0 - half * np.array([nx, nz])
                       + L * np.array([dx, dz]), p0 - half * np.array([nx, nz])])
    return GuideScene(path_polygons=(straight, turned), **kw)
