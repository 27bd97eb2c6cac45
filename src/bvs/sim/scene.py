"""Scene description: materials and the three analytic primitives, packed for the ray caster.

World frame: ``X`` right, ``Y`` up, ``Z`` forward (the walking direction at the start),
metres. The ground is ``Y = 0`` unless a ramp or slope quad says otherwise.

Primitives
----------
:class:`Quad`
    a bounded rectangle ``p0 + a*u + b*v`` (``a, b`` in [0, 1], ``u`` ⟂ ``v``): ground
    tiles, ramps, slopes, walls, ceilings. ``ground=True`` marks a walkable surface
    candidate; it is walkable when its slope is below the scene's ``max_slope``.
:class:`Box`
    an axis-aligned box turned by ``yaw`` about the vertical: curbs, steps, platforms,
    cars, flower-boxes, hedges, walls, doors, bars (railings, ladder beams). It may move
    with a constant velocity (pedestrian and cyclist slabs). ``walk_top`` marks its top
    face walkable (a sidewalk platform, a step); ``climbable`` its sides (a curb or step
    no higher than the scene's ``step_limit``).
:class:`Cylinder`
    a vertical cylinder with a top cap: poles, lamp posts, tree trunks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .textures import KINDS, MAT_COLS

QUAD, BOX, CYL = 0, 1, 2
PRIM_COLS = 18
WALK_TOP, WALK_SIDES = 1, 2


@dataclass(frozen=True)
class Material:
    """A procedural texture (see :mod:`bvs.sim.textures` for the kinds and parameters)."""

    kind: str = "noise"
    albedo: float = 0.5
    contrast: float = 0.2
    scale: float = 0.5
    p1: float = 0.0
    p2: float = 0.0
    p3: float = 0.0
    seed: int = 0

    def row(self) -> np.ndarray:
        return np.array([KINDS[self.kind], self.albedo, self.contrast, self.scale,
                         self.p1, self.p2, self.p3, self.seed], dtype=np.float64)


@dataclass
class Quad:
    """Rectangle ``p0 + a*u + b*v``; ``u`` and ``v`` must be perpendicular."""

    p0: tuple[float, float, float]
    u: tuple[float, float, float]
    v: tuple[float, float, float]
    material: Material
    ground: bool = False

    def normal(self) -> np.ndarray:
        n = np.cross(np.asarray(self.u, float), np.asarray(self.v, float))
        n /= np.linalg.norm(n)
        return n if n[1] >= 0 else -n

    def corners(self, t: float = 0.0) -> np.ndarray:
        p0, u, v = (np.asarray(x, float) for x in (self.p0, self.u, self.v))
        return np.array([p0, p0 + u, p0 + v, p0 + u + v])


@dataclass
class Box:
    """Box of full extents ``size = (sx, sy, sz)`` centred at ``center``, turned by ``yaw``.

    ``center`` moves as ``center + velocity * t`` (``t`` in seconds).
    """

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    material: Material
    yaw: float = 0.0
    walk_top: bool = False
    climbable: bool = False
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def center_at(self, t: float) -> np.ndarray:
        return np.asarray(self.center, float) + t * np.asarray(self.velocity, float)

    def corners(self, t: float = 0.0) -> np.ndarray:
        c = self.center_at(t)
        h = 0.5 * np.asarray(self.size, float)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        out = []
        for dx in (-h[0], h[0]):
            for dy in (-h[1], h[1]):
                for dz in (-h[2], h[2]):
                    out.append(c + np.array([cy * dx + sy * dz, dy, -sy * dx + cy * dz]))
        return np.array(out)


@dataclass
class Cylinder:
    """Vertical cylinder standing on ``base = (x, y0, z)``."""

    base: tuple[float, float, float]
    radius: float
    height: float
    material: Material

    def corners(self, t: float = 0.0) -> np.ndarray:
        x, y, z = self.base
        r, h = self.radius, self.height
        return np.array([[x + dx, y + dy, z + dz] for dx in (-r, r) for dy in (0, h)
                         for dz in (-r, r)], dtype=float)


Primitive = Quad | Box | Cylinder


@dataclass
class Scene:
    """Everything the renderer needs for one video, except the camera path."""

    prims: list = field(default_factory=list)
    sun: tuple[float, float, float] = (0.4, 0.8, -0.45)
    ambient: float = 0.55
    sky: float = 0.92
    step_limit: float = 0.15
    max_slope_deg: float = 20.0
    shadows: bool = True

    def add(self, *prims: Primitive) -> Scene:
        self.prims.extend(prims)
        return self

    def pack(self, t: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arrays for the ray caster at time ``t``: ``(prims, materials, corners)``.

        ``prims`` is ``(N, PRIM_COLS)`` float64, ``materials`` ``(M, MAT_COLS)`` and
        ``corners`` ``(N, 8, 3)`` (bounding points for view culling).
        """
        key = (len(self.prims), self.step_limit, self.max_slope_deg)
        cache = self.__dict__.get("_packed")
        if cache is None or cache[0] != key:
            movers = [i for i, p in enumerate(self.prims)
                      if isinstance(p, Box) and any(p.velocity)]
            cache = (key, self._pack(0.0), movers)
            self.__dict__["_packed"] = cache
        _, (rows, mat, corners), movers = cache
        if not movers:
            return rows, mat, corners
        rows, corners = rows.copy(), corners.copy()
        for i in movers:
            p = self.prims[i]
            rows[i, 3:6] = p.center_at(t)
            corners[i] = p.corners(t)
        return rows, mat, corners

    def static(self) -> tuple[np.ndarray, np.ndarray]:
        """``(prims, corners)`` of the primitives that do not move (shadow casters)."""
        rows, _, corners = self.pack(0.0)
        keep = [i for i, p in enumerate(self.prims) if not (isinstance(p, Box) and any(p.velocity))]
        return np.ascontiguousarray(rows[keep]), corners[keep]

    def _pack(self, t: float):
        mats: dict[Material, int] = {}
        rows = np.zeros((len(self.prims), PRIM_COLS))
        corners = np.zeros((len(self.prims), 8, 3))
        cos_max = math.cos(math.radians(self.max_slope_deg))
        for i, p in enumerate(self.prims):
            m = mats.setdefault(p.material, len(mats))
            r = rows[i]
            r[1] = m
            c = p.corners(t)
            corners[i, : len(c)] = c
            corners[i, len(c):] = c[-1]
            if isinstance(p, Quad):
                r[0] = QUAD
                n = p.normal()
                r[2] = WALK_TOP if (p.ground and n[1] >= cos_max) else 0
                r[3:6] = p.p0
                r[6:9] = p.u
                r[9:12] = p.v
                r[12:15] = n
                r[15] = float(np.dot(p.u, p.u))
                r[16] = float(np.dot(p.v, p.v))
            elif isinstance(p, Box):
                r[0] = BOX
                r[2] = (WALK_TOP if p.walk_top else 0) | (
                    WALK_SIDES if (p.climbable and p.size[1] <= self.step_limit + 1e-9) else 0)
                r[3:6] = p.center_at(t)
                r[6:9] = 0.5 * np.asarray(p.size, float)
                r[9] = math.cos(p.yaw)
                r[10] = math.sin(p.yaw)
            else:
                r[0] = CYL
                r[3:6] = p.base
                r[6] = p.radius
                r[7] = p.height
        mat = np.zeros((max(len(mats), 1), MAT_COLS))
        for m, k in mats.items():
            mat[k] = m.row()
        return rows, mat, corners
