"""Procedural surface textures, evaluated at a point of the surface (numba kernels).

A texture is a function of the 2-D surface coordinate ``(s, t)`` in metres, so a
surface point has the same brightness in both cameras and stereo correspondence is
exact. Fine detail is faded out once its wavelength drops below about two sample
footprints on the surface (a cheap analytic low-pass), which keeps distant textures
from aliasing differently in the two views. The footprint is that of one ray: a pixel,
or ``1/n`` of one with ``n x n`` supersampling (:mod:`bvs.sim.render`), whose box
filter then does the rest.

Material rows (``float64``, :data:`MAT_COLS` columns) hold
``[kind, albedo, contrast, scale, p1, p2, p3, seed]``:

========= ================================================================
kind      meaning of ``scale, p1, p2, p3``
========= ================================================================
NOISE     multi-octave value noise (fBm); ``scale`` = largest wavelength (m)
PAVING    rectangular slabs ``p1 x p2`` (m), joints ``p3`` wide, noise on top
ASPHALT   fine grain (``scale`` = grain size) over a faint large-scale mottle
BRICK     running-bond bricks ``p1 x p2`` with light mortar joints ``p3``
PLAIN     deliberately low texture (white walls, snow): faint large-scale noise
STRIPES   planks / slats ``p1`` wide along ``s`` with noise (doors, fences)
========= ================================================================
"""

from __future__ import annotations

import numpy as np
from numba import njit

NOISE, PAVING, ASPHALT, BRICK, PLAIN, STRIPES = 0, 1, 2, 3, 4, 5
KINDS = {"noise": NOISE, "paving": PAVING, "asphalt": ASPHALT, "brick": BRICK,
         "plain": PLAIN, "stripes": STRIPES}
MAT_COLS = 8


@njit(cache=True, nogil=True, inline="always")
def _mix(h: int) -> float:
    """Finish a lattice hash: xorshift-multiply mix on 32 bits, to [0, 1)."""
    h = h & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    h = h ^ (h >> 16)
    return h / 4294967296.0


@njit(cache=True, nogil=True, inline="always")
def _hash(ix: int, iy: int, seed: int) -> float:
    """Integer lattice hash to [0, 1) (xorshift-multiply mix on 32 bits)."""
    return _mix(ix * 374761393 + iy * 668265263 + seed * 1442695041)


@njit(cache=True, nogil=True, inline="always")
def _fade(x: float) -> float:
    return x * x * x * (x * (x * 6.0 - 15.0) + 10.0)


@njit(cache=True, nogil=True, inline="always")
def value_noise(x: float, y: float, seed: int) -> float:
    """Value noise in [0, 1): hashed lattice values, quintic interpolation."""
    fx = np.floor(x)
    fy = np.floor(y)
    ix = int(fx)
    iy = int(fy)
    u = _fade(x - fx)
    v = _fade(y - fy)
    h = ix * 374761393 + iy * 668265263 + seed * 1442695041  # _hash(ix, iy, seed), unmixed
    a = _mix(h)
    b = _mix(h + 374761393)
    c = _mix(h + 668265263)
    d = _mix(h + 374761393 + 668265263)
    return (a + (b - a) * u) * (1.0 - v) + (c + (d - c) * u) * v


@njit(cache=True, nogil=True)
def fbm(s: float, t: float, wavelength: float, octaves: int, footprint: float,
        seed: int) -> float:
    """Fractal value noise, zero mean, about [-1, 1].

    Octave ``o`` has wavelength ``wavelength / 2**o`` and amplitude ``0.5**o``; its
    weight fades linearly from 1 (wavelength >= 4 footprints) to 0 (<= 2 footprints).
    """
    total = 0.0
    norm = 0.0
    lam = wavelength
    amp = 1.0
    for o in range(octaves):
        w = lam / max(footprint, 1e-9)
        k = min(max((w - 2.0) / 2.0, 0.0), 1.0)
        if k > 0.0:
            total += amp * k * (value_noise(s / lam + 0.37 * o, t / lam - 0.71 * o,
                                            seed + 17 * o) - 0.5)
        norm += amp
        lam *= 0.5
        amp *= 0.55
    return 2.0 * total / norm * 1.7


@njit(cache=True, nogil=True, inline="always")
def _smoothstep(e0: float, e1: float, x: float) -> float:
    if e1 <= e0:
        return 1.0 if x >= e0 else 0.0
    y = min(max((x - e0) / (e1 - e0), 0.0), 1.0)
    return y * y * (3.0 - 2.0 * y)


@njit(cache=True, nogil=True)
def _tiles(s: float, t: float, w: float, h: float, joint: float, bond: float,
           footprint: float, seed: int):
    """Tile index hash in [0, 1) and joint factor (0 on a joint, 1 inside a tile)."""
    row = np.floor(t / h)
    s2 = s + bond * w * (row - 2.0 * np.floor(row / 2.0))
    col = np.floor(s2 / w)
    ds = min(s2 - col * w, (col + 1.0) * w - s2)
    dt = min(t - row * h, (row + 1.0) * h - t)
    d = min(ds, dt)
    half = 0.5 * joint
    fp = 0.5 * footprint
    inside = _smoothstep(half - fp, half + fp, d)
    # joints much narrower than a pixel fade out instead of aliasing
    inside = 1.0 - (1.0 - inside) * min(2.0 * joint / max(footprint, 1e-9), 1.0)
    # tiles smaller than a few pixels: fade the per-tile brightness towards the mean
    k = min(max((min(w, h) / max(footprint, 1e-9) - 2.0) / 2.0, 0.0), 1.0)
    return 0.5 + k * (_hash(int(col), int(row), seed) - 0.5), inside


@njit(cache=True, nogil=True)
def shade_texture(mat: np.ndarray, s: float, t: float, footprint: float) -> float:
    """Albedo in [0, 1] of material row ``mat`` at surface coordinate ``(s, t)`` (m).

    ``footprint`` is the size of one pixel on the surface (m); detail finer than about
    two footprints is faded to its mean.
    """
    kind = int(mat[0])
    alb = mat[1]
    con = mat[2]
    sc = mat[3]
    seed = int(mat[7])
    if kind == NOISE:
        v = alb + con * fbm(s, t, sc, 7, footprint, seed)
    elif kind == PAVING or kind == BRICK:
        bond = 0.5 if kind == BRICK else 0.0
        hsh, inside = _tiles(s, t, mat[4], mat[5], mat[6], bond, footprint, seed)
        tile = alb * (1.0 + con * (hsh - 0.5))
        tile += 0.6 * con * alb * fbm(s, t, sc, 6, footprint, seed + 5)
        joint = alb * (1.35 if kind == BRICK else 0.55)
        v = joint + (tile - joint) * inside
    elif kind == ASPHALT:
        v = alb * (1.0 + 0.25 * con * fbm(s, t, 3.0, 3, footprint, seed + 1)
                   + con * fbm(s, t, sc, 7, footprint, seed))
    elif kind == STRIPES:
        p = mat[4]
        k = np.floor(s / p)
        hsh = _hash(int(k), 7, seed)
        d = min(s - k * p, (k + 1.0) * p - s)
        inside = _smoothstep(0.006 - 0.5 * footprint, 0.006 + 0.5 * footprint, d)
        tile = alb * (1.0 + con * (hsh - 0.5)) + 0.5 * con * alb * fbm(s * 3.0, t * 0.3, sc, 6,
                                                                       footprint, seed)
        v = 0.6 * alb + (tile - 0.6 * alb) * inside
    else:  # PLAIN: low texture
        v = alb + con * fbm(s, t, sc, 3, footprint, seed)
    return min(max(v, 0.0), 1.0)
