"""Walks that test the guidance (issue 12): situations whose right answer is known.

Each walk is 90 frames (6 s at 15 frames/s) long by design and labelled on every frame,
so that ``bvs eval --guidance`` can follow the advice frame by frame:

* ``obstacle_ahead``: a stack of crates in the middle of a wide pavement, approached to
  a stop about 1.1 m in front of it (the free distance falls, then "blocked");
* ``turning_path``: a walkway between hedges that turns 45 degrees to the right after
  5 m (the heading turns right before the walker does);
* ``narrowing_passage``: two walls that converge to a 0.6 m gap, narrower than the
  0.8 m corridor, approached to a stop (the passage closes ahead);
* ``kerb``: a 0.2 m kerb (higher than the step limit, so an obstacle) across the path
  and a low box beside it, approached to a stop; the camera pitches down 28-32 degrees
  so that the kerb stays in view to the end;
* ``overhang``: a sign board at head height (1.6-1.9 m above the ground) hung over
  the path from a post beside it, approached to a stop. The ground below it stays
  accessible, so a ground detector alone misses it; the guidance sees it only in the
  3-D points above the ground. The camera is near level here (as on glasses): pitched
  down like the chest-held camera of the other walks, it loses the sign from view
  within about 2 m.

The builders follow :mod:`bvs.sim.scenes` (same helpers and materials); the registry
entries are :data:`GUIDANCE_TABLE`.
"""

from __future__ import annotations

import math

from .camera import Walk
from .scene import Box, Scene
from .scenes import (
    BRICK,
    CONCRETE,
    HEDGE,
    METAL,
    PAVING,
    PAVING_BIG,
    PLASTER,
    SIGN,
    WOOD,
    box,
    facade,
    ground,
    pole,
    wall_z,
)

#: frames of each guidance walk (its natural length at 15 frames/s)
WALK_FRAMES = 90


def wall_between(a, b, thickness, height, mat, y0=0.0) -> Box:
    """A wall (box) from ground point ``a = (x, z)`` to ``b``, overlapping by half its
    thickness at both ends so that walls meeting at a corner leave no gap."""
    dx, dz = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dz)
    return Box(((a[0] + b[0]) / 2, y0 + height / 2, (a[1] + b[1]) / 2),
               (thickness, height, length + thickness), mat, yaw=math.atan2(dx, dz))


def _open_pavement(rng, length=40.0) -> Scene:
    sc = Scene()
    sc.add(ground(-6, 6, -6, length, PAVING_BIG))
    sc.add(*facade(-6, -6, length, 9.0, BRICK, rng, 1), *facade(6, -6, length, 9.0, PLASTER,
                                                                  rng, -1))
    sc.add(wall_z(length, -6, 6, 10, PLASTER))
    return sc


def obstacle_ahead(rng):
    sc = _open_pavement(rng)
    z = float(rng.uniform(5.0, 5.3))        # front face of the crates
    x = float(rng.uniform(-0.1, 0.1))
    sc.add(box(x - 0.6, x + 0.6, 0.0, 0.55, z, z + 0.6, WOOD),
           box(x - 0.5, x + 0.5, 0.55, 1.1, z + 0.05, z + 0.55, CONCRETE))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 30.0)], stop=z - 1.1,
                    pitch_deg=float(rng.uniform(18, 24)))


def turning_path(rng):
    sc = Scene()
    sc.add(ground(-10, 14, -6, 30, PAVING))
    half, corner = 1.1, 5.0
    c, s = math.cos(math.radians(45)), math.sin(math.radians(45))
    miter = half * math.tan(math.radians(22.5))
    end = 12.0                                   # length of the second leg
    h = float(rng.uniform(1.2, 1.5))
    # left (outer) side, then right (inner) side: first leg along Z, second leg at 45°
    lc = (-half, corner + miter)
    rc = (half, corner - miter)
    sc.add(wall_between((-half, -4.0), lc, 0.3, h, HEDGE),
           wall_between(lc, (lc[0] + end * s, lc[1] + end * c), 0.3, h, HEDGE),
           wall_between((half, -4.0), rc, 0.3, h, HEDGE),
           wall_between(rc, (rc[0] + end * s, rc[1] + end * c), 0.3, h, HEDGE))
    sc.add(*facade(-10, -6, 30, 9.0, BRICK, rng, 1), wall_z(30, -10, 14, 10, PLASTER))
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, corner), (end * s, corner + end * c)],
                    pitch_deg=float(rng.uniform(18, 24)))


def narrowing_passage(rng):
    sc = _open_pavement(rng)
    z0, z1, w0, gap = 0.5, 5.5, 1.6, 0.6          # walls converge from z0 to z1
    for side in (-1, 1):
        a, b = (side * w0, z0), (side * gap / 2, z1)
        sc.add(wall_between(a, b, 0.2, 2.2, BRICK),
               wall_between(b, (side * gap / 2, z1 + 4.0), 0.2, 2.2, BRICK))
        sc.add(wall_between((side * w0, -4.0), a, 0.2, 2.2, BRICK))
    # the walls close at x = ±0.4 (the half corridor) at this distance
    closes = z0 + (z1 - z0) * (w0 - 0.4) / (w0 - gap / 2)
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 30.0)], stop=closes - 1.2,
                    pitch_deg=float(rng.uniform(18, 24)))


def kerb(rng):
    sc = Scene()
    zk = float(rng.uniform(5.0, 5.3))
    sc.add(ground(-6, 6, -6, zk, PAVING))
    # a 0.2 m kerb (above the 0.15 m step limit): its top is walkable, but not reachable
    sc.add(box(-6, 6, 0.0, 0.2, zk, 40, CONCRETE, walk_top=True, climbable=True))
    sc.add(box(-1.5, -0.9, 0.0, 0.25, zk - 1.6, zk - 1.2, WOOD))   # a low box beside the path
    sc.add(*facade(-6, -6, 40, 9.0, BRICK, rng, 1), *facade(6, -6, 40, 9.0, PLASTER, rng, -1))
    sc.add(wall_z(40, -6, 6, 10, PLASTER))
    # pitched down 28-32°: the kerb stays in view down to 1.2 m (the image bottom)
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 30.0)], stop=zk - 1.25,
                    pitch_deg=float(rng.uniform(28, 32)))


def overhang(rng):
    sc = _open_pavement(rng)
    zs = float(rng.uniform(5.3, 5.6))
    sc.add(*pole(1.1, zs, r=0.05, h=2.3))
    sc.add(box(-0.7, 1.1, 1.6, 1.9, zs - 0.03, zs + 0.03, SIGN))   # at head height
    sc.add(box(-0.7, 1.1, 1.9, 1.95, zs - 0.02, zs + 0.02, METAL))
    # a head-level camera (as on glasses): pitched down, the sign leaves the view
    return sc, Walk(waypoints=[(0.0, 0.0), (0.0, 30.0)], stop=zs - 1.2, leveled=True)


#: (folder name, display name, description, builder) of the guidance walks
GUIDANCE_TABLE = [
    ("obstacle_ahead", "Obstacle Ahead", "[guidance] Crates straight ahead on a wide "
     "pavement, approached to a stop 1.1 m in front of them.", obstacle_ahead),
    ("turning_path", "Turning Path", "[guidance] A walkway between hedges that turns 45 "
     "degrees to the right after 5 m.", turning_path),
    ("narrowing_passage", "Narrowing Passage", "[guidance] Two walls converging to a 0.6 m "
     "gap (narrower than the 0.8 m corridor), approached to a stop.", narrowing_passage),
    ("kerb", "Kerb", "[guidance] A 0.2 m kerb across the path and a low box, approached to "
     "a stop.", kerb),
    ("overhang", "Overhang", "[guidance] A sign at head height over the path (a ground "
     "detector alone misses it), approached to a stop.", overhang),
]
