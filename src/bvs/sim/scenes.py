"""The 20 named synthetic walks, mirroring the Flower-Box videos of thesis figure 4.4,
and the guidance walks of :mod:`bvs.sim.guidance_walks` (registered after them).

Each builder takes a seeded ``numpy.random.Generator`` and returns the scene and the
camera walk. Positions of parked cars, bicycles, poles and the like are jittered by the
generator, so another seed gives another street with the same character.

World frame: ``X`` right, ``Y`` up, ``Z`` forward; the walker starts at the origin.
The pavement the walker is on is at ``Y = 0``; streets lie a curb lower.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .camera import Walk
from .scene import Box, Cylinder, Material, Quad, Scene

# --- materials -------------------------------------------------------------------------
PAVING = Material("paving", 0.55, 0.35, 0.25, 0.30, 0.30, 0.012, 1)
PAVING_BIG = Material("paving", 0.58, 0.30, 0.35, 0.60, 0.40, 0.015, 2)
ASPHALT = Material("asphalt", 0.30, 0.40, 0.10, seed=3)
CURB = Material("noise", 0.62, 0.25, 0.25, seed=4)
BRICK = Material("brick", 0.45, 0.35, 0.20, 0.24, 0.075, 0.012, 5)
PLASTER = Material("noise", 0.68, 0.16, 1.0, seed=6)
WHITE_WALL = Material("plain", 0.86, 0.012, 2.0, seed=7)
SNOW = Material("plain", 0.88, 0.015, 1.5, seed=8)
GRASS = Material("noise", 0.33, 0.40, 0.30, seed=9)
HEDGE = Material("noise", 0.28, 0.30, 0.10, seed=10)
COPPICE = Material("noise", 0.30, 0.32, 0.14, seed=11)
SOIL = Material("noise", 0.24, 0.30, 0.12, seed=12)
CONCRETE = Material("noise", 0.55, 0.25, 0.40, seed=13)
WOOD = Material("stripes", 0.42, 0.30, 0.30, 0.12, seed=14)
METAL = Material("noise", 0.32, 0.20, 0.30, seed=15)
RUBBER = Material("noise", 0.16, 0.15, 0.10, seed=16)
GLASS = Material("noise", 0.16, 0.18, 0.60, seed=17)
FLOOR = Material("paving", 0.52, 0.25, 0.20, 0.60, 0.60, 0.006, 18)
CEILING = Material("plain", 0.80, 0.02, 1.0, seed=19)
DOOR = Material("stripes", 0.38, 0.20, 0.40, 0.90, seed=20)
BARK = Material("noise", 0.28, 0.30, 0.15, seed=21)
CROWN = Material("noise", 0.26, 0.32, 0.20, seed=22)
CLOTH = Material("noise", 0.28, 0.40, 0.25, seed=23)
SIGN = Material("noise", 0.75, 0.10, 0.40, seed=24)


def car_paint(rng: np.random.Generator) -> Material:
    return Material("noise", float(rng.choice([0.15, 0.3, 0.5, 0.7, 0.8])), 0.12, 0.6,
                    seed=int(rng.integers(100, 999)))


# --- objects -----------------------------------------------------------------------------
def ground(x0, x1, z0, z1, mat, y=0.0, walkable=True) -> Quad:
    return Quad((x0, y, z0), (x1 - x0, 0.0, 0.0), (0.0, 0.0, z1 - z0), mat, ground=walkable)


def slope_z(x0, x1, z0, z1, y0, y1, mat) -> Quad:
    """A ramp along Z from height ``y0`` at ``z0`` to ``y1`` at ``z1``."""
    return Quad((x0, y0, z0), (x1 - x0, 0.0, 0.0), (0.0, y1 - y0, z1 - z0), mat, ground=True)


def slope_x(x0, x1, z0, z1, y0, y1, mat) -> Quad:
    """A slope across X from height ``y0`` at ``x0`` to ``y1`` at ``x1``."""
    return Quad((x0, y0, z0), (x1 - x0, y1 - y0, 0.0), (0.0, 0.0, z1 - z0), mat, ground=True)


def wall_x(x, z0, z1, h, mat, y0=0.0) -> Quad:
    """Vertical wall in the plane ``X = x``."""
    return Quad((x, y0, z0), (0.0, h, 0.0), (0.0, 0.0, z1 - z0), mat)


def wall_z(z, x0, x1, h, mat, y0=0.0) -> Quad:
    """Vertical wall in the plane ``Z = z``."""
    return Quad((x0, y0, z), (x1 - x0, 0.0, 0.0), (0.0, h, 0.0), mat)


def box(x0, x1, y0, y1, z0, z1, mat, **kw) -> Box:
    return Box(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), (x1 - x0, y1 - y0, z1 - z0),
               mat, **kw)


def curb_platform(x0, x1, z0, z1, height, mat) -> Box:
    """A raised pavement whose top is at ``Y = 0`` and whose curb is ``height`` high."""
    return box(x0, x1, -height, 0.0, z0, z1, mat, walk_top=True, climbable=True)


def car(x, z, rng, yaw=0.0, y=0.0) -> list:
    paint = car_paint(rng)
    c, s = math.cos(yaw), math.sin(yaw)

    def at(dx, dz):
        return x + c * dx + s * dz, z - s * dx + c * dz

    cx, cz = at(0.0, -0.2)
    out = [Box((x, y + 0.55, z), (1.78, 0.80, 4.3), paint, yaw=yaw),
           Box((cx, y + 1.2, cz), (1.55, 0.5, 2.2), GLASS, yaw=yaw)]
    for dx in (-0.8, 0.8):
        for dz in (-1.35, 1.35):
            wx, wz = at(dx, dz)
            out.append(Box((wx, y + 0.31, wz), (0.24, 0.62, 0.64), RUBBER, yaw=yaw))
    return out


def bicycle(x, z, yaw=0.0, y=0.0, velocity=(0.0, 0.0, 0.0)) -> list:
    c, s = math.cos(yaw), math.sin(yaw)

    def at(dz):
        return x + s * dz, z + c * dz

    out = []
    for dz in (-0.52, 0.52):
        wx, wz = at(dz)
        out.append(Box((wx, y + 0.34, wz), (0.05, 0.66, 0.66), RUBBER, yaw=yaw,
                       velocity=velocity))
    out.append(Box((x, y + 0.62, z), (0.05, 0.07, 1.0), METAL, yaw=yaw, velocity=velocity))
    hx, hz = at(0.45)
    out.append(Box((hx, y + 0.98, hz), (0.55, 0.04, 0.04), METAL, yaw=yaw, velocity=velocity))
    sx, sz = at(-0.3)
    out.append(Box((sx, y + 0.85, sz), (0.06, 0.3, 0.06), METAL, yaw=yaw, velocity=velocity))
    return out


def pedestrian(x, z, velocity=(0.0, 0.0, 0.0), y=0.0) -> list:
    return [Box((x, y + 0.43, z), (0.36, 0.86, 0.26), RUBBER, velocity=velocity),
            Box((x, y + 1.2, z), (0.46, 0.68, 0.28), CLOTH, velocity=velocity),
            Box((x, y + 1.65, z), (0.2, 0.24, 0.22), CONCRETE, velocity=velocity)]


def cyclist(x, z, velocity, yaw=0.0, y=0.0) -> list:
    out = bicycle(x, z, yaw, y, velocity)
    out.append(Box((x, y + 1.25, z), (0.42, 0.65, 0.3), CLOTH, yaw=yaw, velocity=velocity))
    out.append(Box((x, y + 1.68, z + 0.05), (0.2, 0.24, 0.22), CONCRETE, yaw=yaw,
                   velocity=velocity))
    return out


def pole(x, z, r=0.04, h=2.6, y=0.0) -> list:
    return [Cylinder((x, y, z), r, h, METAL)]


def lamp(x, z, y=0.0) -> list:
    return [Cylinder((x, y, z), 0.08, 4.5, METAL),
            Box((x, y + 4.55, z), (0.3, 0.15, 0.5), METAL)]


def tree(x, z, y=0.0) -> list:
    return [Cylinder((x, y, z), 0.2, 3.2, BARK), Cylinder((x, y + 2.6, z), 1.6, 2.6, CROWN)]


def flower_box(x, z, w=1.0, length=2.0, h=0.5, plants=0.3, mat=CONCRETE, yaw=0.0) -> list:
    out = [Box((x, h / 2, z), (w, h, length), mat, yaw=yaw)]
    if plants > 0:
        out.append(Box((x, h + plants / 2, z), (w * 0.85, plants, length * 0.9), COPPICE,
                       yaw=yaw))
    return out


def facade(x, z0, z1, h, mat, rng, side) -> list:
    """Building front in the plane ``X = x`` with a few windows and doors."""
    out = [wall_x(x, z0, z1, h, mat)]
    z = z0 + float(rng.uniform(1, 3))
    x0, x1 = (x, x + 0.04) if side > 0 else (x - 0.04, x)  # protrude towards the street
    while z < z1 - 2:
        if rng.random() < 0.2:
            out.append(box(x0, x1, 0.0, 2.1, z, z + 1.0, DOOR))
        for y0 in (2.8, 5.6):
            if y0 + 1.4 < h:
                out.append(box(x0, x1, y0, y0 + 1.4, z, z + 1.1, GLASS))
        z += float(rng.uniform(2.5, 4.0))
    return out


# --- shared layouts ----------------------------------------------------------------------
def street_layout(rng, *, length=120.0, walk_x0=-1.5, walk_x1=2.0, curb=0.12,
                  street_side=1, street_w=7.0, pave=PAVING, facade_mat=BRICK) -> Scene:
    """Pavement ``[walk_x0, walk_x1]`` at Y=0, a street a curb lower beside it, buildings."""
    sc = Scene()
    z0, z1 = -6.0, length
    if street_side > 0:
        sx0, sx1 = walk_x1, walk_x1 + street_w
        sc.add(curb_platform(walk_x0 - 0.5, walk_x1, z0, z1, curb, pave))
        sc.add(ground(sx0, sx1 + 3.0, z0, z1, ASPHALT, y=-curb))
        sc.add(*facade(walk_x0 - 0.5, z0, z1, 9.0, facade_mat, rng, 1))
        sc.add(*facade(sx1 + 3.0, z0, z1, 12.0, PLASTER, rng, -1))
    else:
        sx0, sx1 = walk_x0 - street_w, walk_x0
        sc.add(curb_platform(walk_x0, walk_x1 + 0.5, z0, z1, curb, pave))
        sc.add(ground(sx0 - 3.0, sx1, z0, z1, ASPHALT, y=-curb))
        sc.add(*facade(walk_x1 + 0.5, z0, z1, 9.0, facade_mat, rng, -1))
        sc.add(*facade(sx0 - 3.0, z0, z1, 12.0, PLASTER, rng, 1))
    sc.add(wall_z(z1, -40, 40, 15.0, PLASTER, y0=-1.0))
    return sc


def parked_cars(sc, rng, x, z0, z1, gap=(0.8, 2.5), y=-0.12):
    z = z0 + float(rng.uniform(0, 2))
    while z < z1:
        if rng.random() < 0.85:
            sc.add(*car(x + float(rng.uniform(-0.15, 0.15)), z + 2.15, rng, y=y,
                        yaw=float(rng.uniform(-0.03, 0.03))))
        z += 4.3 + float(rng.uniform(*gap))


def parked_bicycles(sc, rng, x, z0, z1, spacing=(0.6, 3.0), yaw=0.0):
    z = z0
    while z < z1:
        dx, dyaw = float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.2, 0.2))
        sc.add(*bicycle(x + dx, z, yaw=yaw + dyaw))
        z += float(rng.uniform(*spacing))


# --- the twenty videos -------------------------------------------------------------------
def _alley(rng, leveled=False):
    sc = Scene()
    sc.add(ground(-3.0, 3.0, -6, 90, PAVING_BIG))
    sc.add(*facade(-3.0, -6, 90, 8.0, BRICK, rng, 1), *facade(3.0, -6, 90, 8.0, PLASTER, rng, -1))
    sc.add(wall_z(90, -3, 3, 8, BRICK))
    z = 3.0
    while z < 85:
        for side in (-1, 1):
            if rng.random() < 0.7:
                sc.add(*flower_box(side * 2.35, z + float(rng.uniform(-0.5, 0.5)), w=0.9,
                                   length=float(rng.uniform(1.5, 2.5)), h=0.45,
                                   plants=float(rng.uniform(0.2, 0.6))))
        if rng.random() < 0.5:
            parked_bicycles(sc, rng, float(rng.choice([-1.9, 1.9])), z + 2.5, z + 4.0,
                            spacing=(0.6, 0.9))
        z += float(rng.uniform(5, 8))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.2, 40.0), (-0.2, 90.0)],
                    pitch_deg=float(rng.uniform(18, 26)), leveled=leveled)


def alley(rng):
    return _alley(rng)


def alley_leveled(rng):
    return _alley(rng, leveled=True)


def bicycle_video(rng):
    sc = street_layout(rng, walk_x0=-2.0, walk_x1=2.5)
    sc.add(*cyclist(0.3, 4.0, (0.0, 0.0, 3.2)))
    sc.add(box(-0.6, 0.0, 0.0, 0.35, 9.0, 9.5, WOOD))          # small box obstacle
    sc.add(*lamp(1.9, 12.0))
    # slope at the end: the pavement rises 0.6 m over 8 m
    sc.add(slope_z(-2.0, 2.5, 16.0, 24.0, 0.0, 0.6, PAVING))
    sc.add(box(-2.0, 2.5, 0.0, 0.6, 24.0, 60.0, PAVING, walk_top=True))
    parked_cars(sc, rng, 3.5, -4, 60)
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 6.0), (0.9, 9.2), (0.3, 14.0), (0.3, 60.0)],
                    pitch_deg=float(rng.uniform(18, 25)),
                    terrain=[(16.0, 0.0), (24.0, 0.6)])


def car_video(rng):
    sc = Scene()
    sc.add(ground(-8, 8, -6, 80, PAVING_BIG))
    sc.add(*tree(0.2, 5.0))
    sc.add(box(-1.6, -0.9, 0.0, 0.55, 9.0, 40.0, HEDGE))       # low hedge on the left
    sc.add(*car(1.0, 12.0, rng), *car(1.1, 17.5, rng), *car(1.0, 23.5, rng))
    sc.add(*facade(-8, -6, 80, 9.0, BRICK, rng, 1), *facade(8, -6, 80, 9.0, PLASTER, rng, -1))
    sc.add(wall_z(80, -8, 8, 10, PLASTER))
    return sc, Walk(waypoints=[(0.0, 0.0), (-1.4, 3.5), (-1.4, 6.5), (-0.4, 8.5), (-0.35, 80)],
                    pitch_deg=float(rng.uniform(20, 28)))


def corridor(rng):
    sc = Scene(sun=(0.1, 1.0, 0.3), ambient=0.72, sky=0.2, shadows=False)
    w, h, L = 1.1, 2.8, 45.0
    sc.add(ground(-w, w, -4, L, FLOOR))
    sc.add(wall_x(-w, -4, L, h, PLASTER), wall_x(w, -4, L, h, PLASTER))
    sc.add(Quad((-w, h, -4), (2 * w, 0, 0), (0, 0, L + 4), CEILING))
    sc.add(wall_z(L, -w, w, h, WHITE_WALL))
    z = 2.0
    while z < L - 2:
        side = 1 if rng.random() < 0.5 else -1
        x = side * w
        sc.add(box(x - 0.04 if side > 0 else x, x if side > 0 else x + 0.04, 0.0, 2.1,
                   z, z + 1.0, DOOR))
        z += float(rng.uniform(2.5, 5.0))
    # a skirting board: slightly textured
    sc.add(box(-w, -w + 0.02, 0.0, 0.1, -4, L, WOOD), box(w - 0.02, w, 0.0, 0.1, -4, L, WOOD))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, L)], pitch_deg=float(rng.uniform(15, 22)),
                    stop=L - 2.5)


def fence(rng):
    sc = street_layout(rng, walk_x0=-1.2, walk_x1=1.8, street_side=1)
    # low fence on the left: posts and two rails, a lawn behind it
    sc.add(ground(-8, -1.7, -6, 120, GRASS))
    for z in np.arange(-2.0, 100.0, 2.0):
        sc.add(box(-1.35, -1.29, 0.0, 0.8, z, z + 0.06, WOOD))
    sc.add(box(-1.34, -1.30, 0.36, 0.42, -2, 100, WOOD), box(-1.34, -1.30, 0.72, 0.78, -2, 100,
                                                           WOOD))
    parked_cars(sc, rng, 2.9, -3, 100)
    return sc, Walk(waypoints=[(0.2, 0.0), (0.3, 120.0)], pitch_deg=float(rng.uniform(18, 26)))


def flower_box_video(rng):
    sc = Scene()
    sc.add(ground(-10, 10, -6, 80, PAVING))
    z = 3.0
    for _ in range(10):
        sc.add(*flower_box(-1.6 + float(rng.uniform(-0.2, 0.2)), z, w=1.2, length=2.5, h=0.4,
                           plants=float(rng.uniform(0.8, 1.4))))
        sc.add(*flower_box(1.6 + float(rng.uniform(-0.2, 0.2)), z + 1.0, w=1.2, length=2.5,
                           h=0.4, plants=float(rng.uniform(0.6, 1.2))))
        z += float(rng.uniform(4.0, 6.0))
    parked_cars(sc, rng, 4.5, -2, 70, y=0.0)
    sc.add(*facade(-7, -6, 80, 9.0, BRICK, rng, 1), wall_z(80, -10, 10, 10, PLASTER))
    sc.add(*facade(9, -6, 80, 10.0, PLASTER, rng, -1))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 8.0), (0.3, 20.0), (-0.2, 80.0)],
                    pitch_deg=float(rng.uniform(20, 28)))


def hedge(rng):
    sc = street_layout(rng, walk_x0=-1.5, walk_x1=1.8, street_side=1)
    sc.add(box(-2.6, -1.5, 0.0, 1.9, -6, 110, HEDGE))
    for z in (3.0, 6.5):
        sc.add(*pole(1.4, z, r=0.05, h=1.1))
    for z in (60.0, 64.0):
        sc.add(*pole(1.4, z, r=0.05, h=1.1))
    parked_cars(sc, rng, 3.0, 10, 110)
    return sc, Walk(waypoints=[(0.0, 0.0), (0.1, 120.0)], pitch_deg=float(rng.uniform(18, 26)))


def ladder(rng):
    sc = Scene()
    sc.add(ground(-10, 10, -6, 60, PAVING_BIG))
    zl = 8.0
    sc.add(box(-1.4, -1.2, 0.0, 2.6, zl, zl + 0.2, METAL), box(1.2, 1.4, 0.0, 2.6, zl, zl + 0.2,
                                                               METAL))
    for y in (0.35, 0.95, 1.55, 2.15):
        sc.add(box(-1.4, 1.4, y, y + 0.25, zl, zl + 0.18, WOOD))
    sc.add(*facade(-6, -6, 60, 9.0, PLASTER, rng, 1), *facade(6, -6, 60, 9.0, BRICK, rng, -1))
    sc.add(wall_z(60, -10, 10, 10, BRICK))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, zl)], stop=zl - 1.6,
                    pitch_deg=float(rng.uniform(18, 25)))


def narrow(rng):
    sc = street_layout(rng, walk_x0=-0.9, walk_x1=0.9, street_side=1)
    parked_cars(sc, rng, 2.0, -3, 110, gap=(0.6, 1.2))
    parked_bicycles(sc, rng, -1.0, 2.0, 100, spacing=(0.8, 4.0))
    for z in np.arange(8.0, 110.0, 14.0):
        sc.add(*lamp(0.75, float(z)))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 120.0)], pitch_deg=float(rng.uniform(20, 28)))


def pan(rng):
    sc = Scene()
    # the parking area on the left, a snowy lawn and a white wall to the right: low texture
    sc.add(ground(-30, 2.5, -30, 30, ASPHALT), ground(2.5, 30, -30, 30, SNOW))
    for ang in np.radians([-35, -10, 15, 40]):
        r = float(rng.uniform(5, 8))
        sc.add(*flower_box(r * math.sin(ang), r * math.cos(ang), w=1.5, length=1.5, h=0.5,
                           plants=0.4, yaw=float(ang)))
    sc.add(*car(-3.0, 9.0, rng, yaw=0.3), *car(4.5, 10.0, rng, yaw=-0.2))
    # parking-bay markings: bright stripes
    for x in np.arange(-12.0, 12.0, 2.6):
        sc.add(Quad((x, 0.002, 6.0), (0.12, 0, 0), (0, 0, 5.0), Material("noise", 0.85, 0.1, 0.3)
                    , ground=True))
    sc.add(*facade(-25, -30, 30, 10, BRICK, rng, 1), wall_x(14, -30, 30, 6, WHITE_WALL))
    sc.add(wall_z(22, -30, 14, 12, PLASTER), wall_z(-30, -30, 30, 12, BRICK))
    return sc, Walk(pan=True, pitch_deg=float(rng.uniform(15, 20)), pan_amplitude_deg=40.0)


def passage(rng):
    sc = Scene(ambient=0.7, shadows=False)  # roofed
    zs = 20.0  # one 0.1 m step up (below the step limit: walkable)
    sc.add(ground(-2.5, 2.5, -6, zs, PAVING))
    sc.add(box(-2.5, 2.5, 0.0, 0.1, zs, 50, PAVING, walk_top=True, climbable=True))
    sc.add(wall_x(-2.5, -6, 50, 4.0, PLASTER), wall_x(2.5, -6, 50, 4.0, BRICK))
    sc.add(Quad((-2.5, 4.0, -6), (5.0, 0, 0), (0, 0, 56), CEILING))
    for z in (5.0, 14.0, 24.0):
        sc.add(*flower_box(-1.9, z, w=0.8, length=1.6, h=0.5, plants=0.5))
    parked_bicycles(sc, rng, 1.9, 9.0, 12.0, spacing=(0.7, 0.9), yaw=0.0)
    sc.add(box(-0.6, 0.6, 0.0, 2.2, 49.9, 50.0, DOOR), wall_z(50, -2.5, 2.5, 4.0, WHITE_WALL))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 50.0)], stop=47.5,
                    pitch_deg=float(rng.uniform(18, 25)), terrain=[(zs - 0.3, 0.0), (zs, 0.1)])


def railing(rng):
    sc = street_layout(rng, walk_x0=-2.0, walk_x1=2.0, street_side=1)
    zr = float(rng.uniform(9.0, 10.0))
    sc.add(box(-2.0, -1.94, 0.0, 1.0, zr, zr + 0.06, METAL), box(1.94, 2.0, 0.0, 1.0, zr,
                                                                 zr + 0.06, METAL))
    for y in (0.45, 0.95):
        sc.add(box(-2.0, 2.0, y, y + 0.05, zr, zr + 0.05, METAL))
    sc.add(*pole(1.7, 4.0, r=0.05, h=2.4))
    parked_cars(sc, rng, 3.5, -3, 100)
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, zr)], stop=zr - 1.5,
                    pitch_deg=float(rng.uniform(20, 28)))


def ramp(rng):
    sc = Scene()
    drop = 0.8
    sc.add(ground(-4, 4, -6, 6, PAVING))
    sc.add(slope_z(-4, 4, 6, 14, 0.0, -drop, PAVING_BIG))         # 5.7 degrees down
    sc.add(ground(-4, 4, 14, 60, ASPHALT, y=-drop))
    sc.add(box(4.0, 5.0, -drop, 0.0, -6, 60, CONCRETE))           # side walls
    sc.add(box(-5.0, -4.0, -drop, 0.0, -6, 60, CONCRETE))
    for z in (15.0, 17.5, 20.0):
        sc.add(*pole(2.8, z, r=0.06, h=1.0, y=-drop))
    sc.add(*facade(-5, -6, 60, 9, BRICK, rng, 1), *facade(5, -6, 60, 9, PLASTER, rng, -1))
    sc.add(wall_z(60, -10, 10, 10, PLASTER, y0=-drop))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 60.0)], pitch_deg=float(rng.uniform(22, 30)),
                    terrain=[(6.0, 0.0), (14.0, -drop)])


def ridge(rng):
    sc = Scene(shadows=False)  # overcast snow: deliberately low texture
    w, L, rise = 0.6, 14.0, 2.2
    run = rise / math.tan(math.radians(40))
    sc.add(ground(-w, w, -6, L, SNOW))
    sc.add(slope_x(-w - run, -w, -6, L, rise, 0.0, SNOW))
    sc.add(slope_x(w, w + run, -6, L, 0.0, rise, SNOW))
    sc.add(ground(-30, -w - run, -6, L, SNOW, y=rise), ground(w + run, 30, -6, L, SNOW, y=rise))
    sc.add(wall_z(L, -30, 30, 4.0, WHITE_WALL))
    for z in np.arange(-4.0, L, 3.0):   # a few dark shrubs on the embankments
        sc.add(Box((-w - run - 1.0, rise + 0.3, float(z) + float(rng.uniform(0, 2))),
                   (0.8, 0.6, 0.8), HEDGE))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, L)], stop=L - 2.0,
                    pitch_deg=float(rng.uniform(20, 28)))


def _sidewalk(rng, leveled=False, pedestrian_walk=True, bikes_both=False):
    sc = street_layout(rng, walk_x0=-2.0, walk_x1=2.0, street_side=1)
    parked_cars(sc, rng, 3.1, -3, 110)
    parked_bicycles(sc, rng, -1.75, 3.0, 9.0, spacing=(0.7, 1.0))
    parked_bicycles(sc, rng, -1.75, 25.0, 31.0, spacing=(0.7, 1.0))
    if bikes_both:
        parked_bicycles(sc, rng, 1.65, 6.0, 10.0, spacing=(0.7, 1.0))
        parked_bicycles(sc, rng, 1.65, 18.0, 22.0, spacing=(0.7, 1.0))
    for z in np.arange(12.0, 110.0, 16.0):
        sc.add(*lamp(1.7, float(z)))
    if pedestrian_walk:
        sc.add(*pedestrian(0.9, 16.0, velocity=(0.0, 0.0, -1.3)))
    return sc, Walk(waypoints=[(0.0, 0.0), (-0.2, 30.0), (0.1, 120.0)],
                    pitch_deg=float(rng.uniform(18, 28)), leveled=leveled)


def sidewalk(rng):
    return _sidewalk(rng)


def sidewalk_2(rng):
    return _sidewalk(rng, pedestrian_walk=False, bikes_both=True)


def sidewalk_leveled(rng):
    return _sidewalk(rng, leveled=True)


def sign(rng):
    sc = street_layout(rng, walk_x0=-2.0, walk_x1=2.0, street_side=1)
    zs = 7.0
    sc.add(*pole(0.9, zs, r=0.045, h=2.8))
    sc.add(box(0.5, 1.3, 1.9, 2.8, zs - 0.03, zs, SIGN))
    parked_cars(sc, rng, 3.2, -3, 60)
    return sc, Walk(waypoints=[(0.0, 0.0), (-0.3, 6.0), (-0.6, 12.0), (-0.2, 60.0)],
                    pitch_deg=float(rng.uniform(18, 26)))


def street(rng):
    sc = Scene()
    sc.add(ground(-3.2, 3.2, -6, 110, ASPHALT))
    sc.add(curb_platform(-8.0, -3.2, -6, 110, 0.16, PAVING), curb_platform(3.2, 8.0, -6, 110,
                                                                           0.16, PAVING))
    sc.add(*facade(-8.0, -6, 110, 10, BRICK, rng, 1), *facade(8.0, -6, 110, 10, PLASTER, rng, -1))
    sc.add(wall_z(110, -10, 10, 12, PLASTER))
    parked_cars(sc, rng, -2.1, -3, 100, y=0.0)
    parked_cars(sc, rng, 2.1, -3, 100, y=0.0)
    sc.add(*cyclist(0.8, 22.0, (0.0, 0.0, -4.0)))
    return sc, Walk(waypoints=[(-0.2, 0.0), (-0.2, 110.0)], pitch_deg=float(rng.uniform(18, 26)))


@dataclass(frozen=True)
class SceneInfo:
    """A named video: folder name, display name (thesis figure 4.4), description."""

    name: str
    display: str
    description: str
    builder: Callable
    thesis_frames: int = 0  # length of the Flower-Box video (thesis figure 4.4)
    #: a guidance walk (bvs.sim.guidance_walks): labelled on every frame, not in "all"
    guidance: bool = False


_TABLE = [
    ("alley", "Alley", "Pedestrian walkway with flower-boxes on both sides and some parked "
     "bicycles.", alley),
    ("alley_leveled", "Alley Leveled", "Like Alley, but the camera is approximately leveled to "
     "the horizon.", alley_leveled),
    ("bicycle", "Bicycle", "A bicycle driving up front for a few seconds, a small box obstacle, "
     "a lamp post and a slope in the end.", bicycle_video),
    ("car", "Car", "Navigation around a tree, afterwards along a narrow path between a low "
     "hedge and parked cars.", car_video),
    ("corridor", "Corridor", "An indoor scene of a long corridor with doors to adjacent "
     "offices.", corridor),
    ("fence", "Fence", "A sidewalk with a low fencing on the left side and parked cars to the "
     "right.", fence),
    ("flower_box", "Flower-box", "Navigation between low flower-boxes with tall coppice and "
     "some parked cars.", flower_box_video),
    ("hedge", "Hedge", "A sidewalk with a tall hedge along one side, some poles at start and "
     "end.", hedge),
    ("ladder", "Ladder", "A ladder-like sculpture with wide horizontal beams, an edge case.",
     ladder),
    ("narrow", "Narrow", "A narrow sidewalk between parked cars and bicycles as well as lamp "
     "posts.", narrow),
    ("pan", "Pan", "Horizontal pan of a parking area with flower-boxes and parked cars, a snowy "
     "lawn and a white wall (low texture).", pan),
    ("passage", "Passage", "Passageway containing some flower-boxes, a few parked bicycles, a "
     "low step and a door.", passage),
    ("railing", "Railing", "A railing blocking the path and a post along the sidewalk.",
     railing),
    ("ramp", "Ramp", "A large ramp towards the street with three poles on the side of the "
     "road.", ramp),
    ("ridge", "Ridge", "A dead end on a narrow walkway between two steep snowy slopes with a "
     "white wall at the end (low texture).", ridge),
    ("sidewalk", "Sidewalk", "A typical sidewalk scene: parked bicycles and cars, a person "
     "walking towards the camera.", sidewalk),
    ("sidewalk_2", "Sidewalk 2", "Continuation of Sidewalk: similar situation, bicycles parked "
     "on both sides.", sidewalk_2),
    ("sidewalk_leveled", "Sidewalk Leveled", "Similar situation as in Sidewalk, with the camera "
     "leveled at the horizon.", sidewalk_leveled),
    ("sign", "Sign", "A tall sign at the side of the pavement, an edge case.", sign),
    ("street", "Street", "A walk on the street between parked cars and a passing cyclist.",
     street),
]

#: frames of each Flower-Box video (thesis figure 4.4; 7789 in total)
THESIS_FRAMES = {
    "alley": 333, "alley_leveled": 452, "bicycle": 315, "car": 194, "corridor": 516,
    "fence": 257, "flower_box": 417, "hedge": 490, "ladder": 186, "narrow": 482, "pan": 246,
    "passage": 490, "railing": 266, "ramp": 233, "ridge": 193, "sidewalk": 884,
    "sidewalk_2": 578, "sidewalk_leveled": 630, "sign": 137, "street": 490,
}

#: folder name -> :class:`SceneInfo`: the 20 videos in the order of thesis figure 4.4,
#: then the guidance walks (``guidance=True``)
SCENES: dict[str, SceneInfo] = {n: SceneInfo(n, d, s, b, THESIS_FRAMES[n])
                                for n, d, s, b in _TABLE}

from .guidance_walks import GUIDANCE_TABLE  # noqa: E402  (it uses the helpers above)

SCENES.update({n: SceneInfo(n, d, s, b, 0, guidance=True) for n, d, s, b in GUIDANCE_TABLE})
#: the 20 thesis videos (``--videos all``) and the guidance walks (``--videos guidance``)
THESIS_VIDEOS = [n for n, info in SCENES.items() if not info.guidance]
GUIDANCE_WALKS = [n for n, info in SCENES.items() if info.guidance]


def resolve_name(name: str) -> str:
    """Folder name of a video given its folder or display name (``"Sidewalk 2"``).

    Examples
    --------
    >>> resolve_name("Flower-box"), resolve_name("alley_leveled")
    ('flower_box', 'alley_leveled')
    """
    key = name.strip()
    if key in SCENES:
        return key
    norm = key.lower().replace("-", "_").replace(" ", "_")
    if norm in SCENES:
        return norm
    raise KeyError(name)


def build_scene(name: str, rng: np.random.Generator):
    """``(Scene, Walk, phases)`` of the named video; ``phases`` are 8 random phases."""
    sc, walk = SCENES[name].builder(rng)
    walk.height = float(rng.uniform(1.15, 1.6))  # hand-held at chest to eye height
    phases = rng.uniform(0, 2 * math.pi, 8)
    return sc, walk, phases
