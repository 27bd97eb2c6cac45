"""Sun shadows from an orthographic shadow map of the static scene.

The map is a depth image seen from the sun: with ``L`` the unit direction towards the sun
and ``e1, e2`` an orthonormal basis of the plane perpendicular to it, a point ``P`` has map
coordinates ``(P·e1, P·e2)`` and sun depth ``c = P·L``. Each texel stores the largest
``c`` of the scene along its sun ray (the first surface the sunlight meets). ``P`` lies in
shadow when ``c(P) < c_map - bias``; the lookup averages the test over the 2x2 nearest
texels (percentage-closer filtering), so shadow edges are soft at texel scale.

The map depends only on 3-D points, never on the camera, so both views see the same
shadows. The texel grid is aligned to multiples of the texel size, so overlapping maps of
neighbouring path sections agree. Moving slabs (pedestrians, cyclists) cast no shadow.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .render import INF, SHADOW_PARAMS, _hit_box, _hit_cyl, _hit_quad, bin_tiles, lit_fraction
from .scene import BOX, QUAD

__all__ = ["build_shadow_map", "lit_fraction", "no_shadows", "sun_basis"]


def sun_basis(sun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(e1, e2, L)``: unit sun direction ``L`` and a right-handed basis of its normal plane."""
    L = np.asarray(sun, float)
    L = L / np.linalg.norm(L)
    up = np.array([0.0, 0.0, 1.0]) if abs(L[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(up, L)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(L, e1)
    return e1, e2, L


@njit(cache=True, nogil=True, parallel=True)
def _trace_ortho(e1, e2, L, a0, b0, texel, far, prims, offsets, indices, tile, out):
    H, W = out.shape
    tx = (W + tile - 1) // tile
    dx, dy, dz = -L[0], -L[1], -L[2]
    for i in prange(H):
        for j in range(W):
            a = a0 + (j + 0.5) * texel
            b = b0 + (i + 0.5) * texel
            ox = a * e1[0] + b * e2[0] + far * L[0]
            oy = a * e1[1] + b * e2[1] + far * L[1]
            oz = a * e1[2] + b * e2[2] + far * L[2]
            best = INF
            tl = (i // tile) * tx + j // tile
            for q in range(offsets[tl], offsets[tl + 1]):
                p = prims[indices[q]]
                typ = int(p[0])
                if typ == QUAD:
                    t, f = _hit_quad(p, ox, oy, oz, dx, dy, dz)
                elif typ == BOX:
                    t, f = _hit_box(p, ox, oy, oz, dx, dy, dz)
                else:
                    t, f = _hit_cyl(p, ox, oy, oz, dx, dy, dz)
                if t < best:
                    best = t
            out[i, j] = far - best if best < INF else -INF


def build_shadow_map(prims: np.ndarray, corners: np.ndarray, sun, box_min, box_max,
                     texel: float = 0.04) -> tuple[np.ndarray, np.ndarray]:
    """Shadow map covering the world box ``[box_min, box_max]``; ``(map, params)``.

    ``prims``/``corners`` come from :meth:`bvs.sim.scene.Scene.pack` (static primitives).
    """
    e1, e2, L = sun_basis(sun)
    lo, hi = np.asarray(box_min, float), np.asarray(box_max, float)
    cube = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])
    a, b = cube @ e1, cube @ e2
    a0 = math.floor(a.min() / texel) * texel
    b0 = math.floor(b.min() / texel) * texel
    W = int(math.ceil((a.max() - a0) / texel))
    H = int(math.ceil((b.max() - b0) / texel))
    far = float(np.abs(cube).max() * 4 + 100.0)
    # bin primitives by their projected bounding corners (exact for the orthographic view)
    ca = (corners @ e1 - a0) / texel
    cb = (corners @ e2 - b0) / texel
    ranges = np.stack([np.floor(cb.min(1)) - 1, np.ceil(cb.max(1)) + 1,
                       np.floor(ca.min(1)) - 1, np.ceil(ca.max(1)) + 1], 1)
    ranges = np.clip(ranges, -1, max(H, W) + 1).astype(np.int64)
    tile = 16
    offsets, indices = bin_tiles(ranges, H, W, tile)
    out = np.empty((H, W), np.float32)
    _trace_ortho(e1, e2, L, a0, b0, texel, far, np.ascontiguousarray(prims), offsets, indices,
                 tile, out)
    params = np.zeros(SHADOW_PARAMS)
    params[0:3], params[3:6], params[6:9] = e1, e2, L
    params[9], params[10], params[11], params[12] = a0, b0, texel, 1.0
    return out, params


def no_shadows() -> tuple[np.ndarray, np.ndarray]:
    """A disabled shadow map (``params[12] = 0``)."""
    return np.zeros((1, 1), np.float32), np.zeros(SHADOW_PARAMS)
