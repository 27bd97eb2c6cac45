"""Ray casting of a packed scene (numba, analytic intersections, optional supersampling).

For a camera with centre ``o`` and camera-to-world rotation ``R``, the ray of pixel
``(i, j)`` is ``o + t * R @ r[i, j]`` where ``r`` is the pixel's direction in camera
coordinates scaled so that its ``z`` component is 1. The ray parameter ``t`` of the
nearest hit is therefore the depth ``Z`` of the hit point in that camera, and the
disparity of a rectified pair with focal length ``f`` and baseline ``B`` is ``f*B/Z``.

Intersections:

* quad ``p0 + a*u + b*v``: ``t = (p0 - o)·n / (d·n)``, hit when ``a, b`` in [0, 1];
* box: slab method in the box frame (yaw about the vertical);
* vertical cylinder: the quadratic in ``x, z`` plus the top cap.

Anti-aliasing: with ``supersample = n`` a pixel's brightness is the mean of ``n x n``
rays on a rotated grid inside the pixel (:func:`sample_offsets`), a box filter over the
pixel like a sensor's; the texture low-pass (:mod:`bvs.sim.textures`) then works at the
sample spacing ``1/n`` px. Depth and walk flag always come from the pixel-centre ray.

Shading is Lambertian: ``albedo * (ambient + (1 - ambient) * max(0, n·L) * lit)`` with the
normal facing the camera and ``lit`` the sunlit fraction from the shadow map
(:mod:`bvs.sim.shadow`; 1 without one).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .scene import BOX, QUAD, WALK_SIDES, WALK_TOP
from .textures import shade_texture

INF = 1e30
SHADOW_PARAMS = 13  # shadow map: e1(3) e2(3) L(3) a0 b0 texel enabled (see bvs.sim.shadow)


@njit(cache=True, nogil=True)
def lit_fraction(smap, sp, x, y, z, lam):
    """Fraction of sunlight reaching ``(x, y, z)`` in [0, 1] (2x2 percentage-closer filter)."""
    if sp[12] == 0.0:
        return 1.0
    a = x * sp[0] + y * sp[1] + z * sp[2]
    b = x * sp[3] + y * sp[4] + z * sp[5]
    c = x * sp[6] + y * sp[7] + z * sp[8]
    texel = sp[11]
    u = (a - sp[9]) / texel - 0.5
    v = (b - sp[10]) / texel - 0.5
    j0 = int(math.floor(u))
    i0 = int(math.floor(v))
    H, W = smap.shape
    if i0 < 0 or j0 < 0 or i0 + 1 >= H or j0 + 1 >= W:
        return 1.0
    fu = u - j0
    fv = v - i0
    bias = 0.02 + 1.5 * texel * math.sqrt(max(1.0 - lam * lam, 0.0)) / max(lam, 0.05)
    s00 = 1.0 if c >= smap[i0, j0] - bias else 0.0
    s01 = 1.0 if c >= smap[i0, j0 + 1] - bias else 0.0
    s10 = 1.0 if c >= smap[i0 + 1, j0] - bias else 0.0
    s11 = 1.0 if c >= smap[i0 + 1, j0 + 1] - bias else 0.0
    return (s00 * (1 - fu) + s01 * fu) * (1 - fv) + (s10 * (1 - fu) + s11 * fu) * fv


@njit(cache=True, nogil=True)
def _hit_quad(p, ox, oy, oz, dx, dy, dz, tmax=INF):
    nx, ny, nz = p[12], p[13], p[14]
    den = dx * nx + dy * ny + dz * nz
    if abs(den) < 1e-12:
        return INF, 0
    t = ((p[3] - ox) * nx + (p[4] - oy) * ny + (p[5] - oz) * nz) / den
    if t <= 1e-6 or t >= tmax:  # behind, or no nearer than the best hit so far
        return INF, 0
    wx = ox + t * dx - p[3]
    wy = oy + t * dy - p[4]
    wz = oz + t * dz - p[5]
    a = (wx * p[6] + wy * p[7] + wz * p[8]) / p[15]
    if a < 0.0 or a > 1.0:
        return INF, 0
    b = (wx * p[9] + wy * p[10] + wz * p[11]) / p[16]
    if b < 0.0 or b > 1.0:
        return INF, 0
    return t, 0


@njit(cache=True, nogil=True)
def _to_box(p, x, y, z):
    c, s = p[9], p[10]
    return c * x - s * z, y, s * x + c * z


@njit(cache=True, nogil=True)
def _hit_box(p, ox, oy, oz, dx, dy, dz, tmax=INF):
    qx, qy, qz = _to_box(p, ox - p[3], oy - p[4], oz - p[5])
    lx, ly, lz = _to_box(p, dx, dy, dz)
    tn = -INF
    tf = INF
    face = -1
    q = (qx, qy, qz)
    dl = (lx, ly, lz)
    for a in range(3):
        h = p[6 + a]
        if abs(dl[a]) < 1e-12:
            if q[a] < -h or q[a] > h:
                return INF, 0
            continue
        t1 = (-h - q[a]) / dl[a]
        t2 = (h - q[a]) / dl[a]
        f = 2 * a
        if t1 > t2:
            t1, t2 = t2, t1
            f = 2 * a + 1  # entering through the + face
        if t1 > tn:
            tn = t1
            face = f
        if t2 < tf:
            tf = t2
        if tn > tf or tn >= tmax:
            return INF, 0
    if tn <= 1e-6:  # behind, or the camera is inside the box
        return INF, 0
    return tn, face


@njit(cache=True, nogil=True)
def _hit_cyl(p, ox, oy, oz, dx, dy, dz, tmax=INF):
    r = p[6]
    y0 = p[4]
    y1 = y0 + p[7]
    best = INF
    face = 0
    ex = ox - p[3]
    ez = oz - p[5]
    a = dx * dx + dz * dz
    if a > 1e-12:
        b = ex * dx + ez * dz
        c = ex * ex + ez * ez - r * r
        disc = b * b - a * c
        if disc >= 0.0:
            t = (-b - math.sqrt(disc)) / a
            if t > 1e-6:
                y = oy + t * dy
                if y0 <= y <= y1:
                    best = t
    if abs(dy) > 1e-12:
        t = (y1 - oy) / dy
        if 1e-6 < t < best:
            x = ex + t * dx
            z = ez + t * dz
            if x * x + z * z <= r * r:
                best = t
                face = 1
    return best, face


@njit(cache=True, nogil=True)
def _surface(p, face, hx, hy, hz):
    """Normal ``(nx, ny, nz)``, texture coordinate ``(s, t)`` and walk flag at a hit."""
    typ = int(p[0])
    flags = int(p[2])
    if typ == QUAD:
        wx, wy, wz = hx - p[3], hy - p[4], hz - p[5]
        s = (wx * p[6] + wy * p[7] + wz * p[8]) / math.sqrt(p[15])
        t = (wx * p[9] + wy * p[10] + wz * p[11]) / math.sqrt(p[16])
        walk = 1 if (flags & WALK_TOP) else 0
        return p[12], p[13], p[14], s, t, walk
    if typ == BOX:
        lx, ly, lz = _to_box(p, hx - p[3], hy - p[4], hz - p[5])
        ax = face // 2
        sg = 1.0 if face % 2 == 1 else -1.0
        c, sn = p[9], p[10]
        if ax == 0:
            nx, ny, nz = sg * c, 0.0, -sg * sn
            s, t = lz + p[8], ly + p[7]
        elif ax == 1:
            nx, ny, nz = 0.0, sg, 0.0
            s, t = lx + p[6], lz + p[8]
        else:
            nx, ny, nz = sg * sn, 0.0, sg * c
            s, t = lx + p[6], ly + p[7]
        s += 3.7 * face
        if ax == 1 and sg > 0:
            walk = 1 if (flags & (WALK_TOP | WALK_SIDES)) else 0
        else:
            walk = 1 if (flags & WALK_SIDES) else 0
        return nx, ny, nz, s, t, walk
    # cylinder
    ex, ez = hx - p[3], hz - p[5]
    if face == 1:
        return 0.0, 1.0, 0.0, ex, ez, 0
    r = p[6]
    return ex / r, 0.0, ez / r, math.atan2(ez, ex) * r, hy - p[4], 0


TILE = 16


@njit(cache=True, nogil=True)
def bin_tiles(ranges, h, w, tile):
    """Primitive lists per ``tile x tile`` pixel block (CSR: ``offsets``, ``indices``)."""
    ty = (h + tile - 1) // tile
    tx = (w + tile - 1) // tile
    counts = np.zeros(ty * tx + 1, np.int64)
    n = ranges.shape[0]
    for k in range(n):
        r0 = max(ranges[k, 0], 0)
        r1 = min(ranges[k, 1], h - 1)
        c0 = max(ranges[k, 2], 0)
        c1 = min(ranges[k, 3], w - 1)
        if r0 > r1 or c0 > c1:
            continue
        for a in range(r0 // tile, r1 // tile + 1):
            for b in range(c0 // tile, c1 // tile + 1):
                counts[a * tx + b + 1] += 1
    offsets = np.cumsum(counts)
    fill = offsets[:-1].copy()
    indices = np.empty(offsets[-1], np.int64)
    for k in range(n):
        r0 = max(ranges[k, 0], 0)
        r1 = min(ranges[k, 1], h - 1)
        c0 = max(ranges[k, 2], 0)
        c1 = min(ranges[k, 3], w - 1)
        if r0 > r1 or c0 > c1:
            continue
        for a in range(r0 // tile, r1 // tile + 1):
            for b in range(c0 // tile, c1 // tile + 1):
                indices[fill[a * tx + b]] = k
                fill[a * tx + b] += 1
    return offsets, indices


@njit(cache=True, nogil=True)
def _cast(prims, offsets, indices, tl, ox, oy, oz, dx, dy, dz):
    """Nearest hit ``(t, primitive, face)`` of one ray among tile ``tl``'s primitives."""
    best = INF
    bk = -1
    bf = 0
    for q in range(offsets[tl], offsets[tl + 1]):
        k = indices[q]
        p = prims[k]
        typ = int(p[0])
        if typ == QUAD:
            t, f = _hit_quad(p, ox, oy, oz, dx, dy, dz, best)
        elif typ == BOX:
            t, f = _hit_box(p, ox, oy, oz, dx, dy, dz, best)
        else:
            t, f = _hit_cyl(p, ox, oy, oz, dx, dy, dz)
        if t < best:
            best = t
            bk = k
            bf = f
    return best, bk, bf


@njit(cache=True, nogil=True)
def _shade(prims, mats, best, bk, bf, ox, oy, oz, dx, dy, dz, sun, ambient, sky, inv_f,
           smap, sparams):
    """Brightness (0..1) and walk flag of a ray's hit (sky when ``bk < 0``)."""
    dn = math.sqrt(dx * dx + dy * dy + dz * dz)
    if bk < 0:
        el = dy / dn
        return sky * (0.8 + 0.2 * min(max(el * 3.0, 0.0), 1.0)), 0
    p = prims[bk]
    hx, hy, hz = ox + best * dx, oy + best * dy, oz + best * dz
    nx, ny, nz, s, t, walk = _surface(p, bf, hx, hy, hz)
    cosi = (nx * dx + ny * dy + nz * dz) / dn
    if cosi > 0.0:  # make the normal face the camera
        nx, ny, nz = -nx, -ny, -nz
        cosi = -cosi
    foot = best * dn * inv_f / max(-cosi, 0.15)
    a = shade_texture(mats[int(p[1])], s, t, foot)
    lam = max(nx * sun[0] + ny * sun[1] + nz * sun[2], 0.0)
    if lam > 0.0:
        lam *= lit_fraction(smap, sparams, hx, hy, hz, lam)
    return a * (ambient + (1.0 - ambient) * lam), walk


@njit(cache=True, nogil=True, parallel=True)
def trace(rays, rays_du, rays_dv, samples, center, rot, origin, prims, mats, offsets, indices,
          tile, sun, ambient, sky, inv_f, smap, sparams, albedo_out, depth_out, walk_out):
    """Cast rays per pixel; fill brightness (0..1), depth ``t`` (0 = sky) and walk flag.

    Depth and walk flag come from the pixel-centre ray ``rays[i, j]``. The brightness is
    the mean over the sub-pixel samples ``samples[k] = (du, dv)`` (pixels), whose rays are
    ``rays + du * rays_du + dv * rays_dv`` (first-order, exact for a pinhole camera);
    ``center`` is the index of the sample at ``(0, 0)``, whose hit is the centre ray's, or
    -1. ``inv_f`` is the sample spacing over the focal length (texture footprint). Only
    the primitives binned to a pixel's tile (:func:`bin_tiles`) are intersected.
    """
    H, W = rays.shape[0], rays.shape[1]
    tx = (W + tile - 1) // tile
    ox, oy, oz = origin[0], origin[1], origin[2]
    ns = samples.shape[0]
    for i in prange(H):
        for j in range(W):
            cx, cy, cz = rays[i, j, 0], rays[i, j, 1], rays[i, j, 2]
            dx = rot[0, 0] * cx + rot[0, 1] * cy + rot[0, 2] * cz
            dy = rot[1, 0] * cx + rot[1, 1] * cy + rot[1, 2] * cz
            dz = rot[2, 0] * cx + rot[2, 1] * cy + rot[2, 2] * cz
            tl = (i // tile) * tx + j // tile
            best, bk, bf = _cast(prims, offsets, indices, tl, ox, oy, oz, dx, dy, dz)
            depth_out[i, j] = best if bk >= 0 else 0.0
            a0 = 0.0
            if center >= 0:
                a0, walk = _shade(prims, mats, best, bk, bf, ox, oy, oz, dx, dy, dz, sun,
                                  ambient, sky, inv_f, smap, sparams)
            elif bk >= 0:
                walk = _surface(prims[bk], bf, ox + best * dx, oy + best * dy, oz + best * dz)[5]
            else:
                walk = 0
            walk_out[i, j] = walk
            if ns == 1 and center == 0:
                albedo_out[i, j] = a0
                continue
            acc = 0.0
            for k in range(ns):
                if k == center:
                    acc += a0
                    continue
                su, sv = samples[k, 0], samples[k, 1]
                ex = cx + su * rays_du[i, j, 0] + sv * rays_dv[i, j, 0]
                ey = cy + su * rays_du[i, j, 1] + sv * rays_dv[i, j, 1]
                ez = cz + su * rays_du[i, j, 2] + sv * rays_dv[i, j, 2]
                sx = rot[0, 0] * ex + rot[0, 1] * ey + rot[0, 2] * ez
                sy = rot[1, 0] * ex + rot[1, 1] * ey + rot[1, 2] * ez
                sz = rot[2, 0] * ex + rot[2, 1] * ey + rot[2, 2] * ez
                t, kk, ff = _cast(prims, offsets, indices, tl, ox, oy, oz, sx, sy, sz)
                a, _ = _shade(prims, mats, t, kk, ff, ox, oy, oz, sx, sy, sz, sun, ambient,
                              sky, inv_f, smap, sparams)
                acc += a
            albedo_out[i, j] = acc / ns


def sample_offsets(n: int) -> tuple[np.ndarray, int]:
    """Sub-pixel sample positions of ``n x n`` supersampling and the index of ``(0, 0)``.

    A rotated grid (``n``-rooks): sample ``(a, b)``, ``a, b = 0..n-1``, sits at
    ``du = (a + (b + 1/2) / n) / n - 1/2``, ``dv = (b + (n - 1 - a + 1/2) / n) / n - 1/2``,
    so every sample has its own column and row offset (for ``n = 2`` the classic
    rotated-grid pattern ``(±1/8, ±3/8)``, ``(±3/8, ∓1/8)``). The pattern is point
    symmetric about the pixel centre: its mean is the centre, so averaging does not shift
    the image. For odd ``n`` the centre is a sample (index returned), else -1.

    Examples
    --------
    >>> s, c = sample_offsets(2)
    >>> (s * 8).tolist(), c
    ([[-3.0, -1.0], [-1.0, 3.0], [1.0, -3.0], [3.0, 1.0]], -1)
    >>> sample_offsets(1)
    (array([[0., 0.]]), 0)
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"supersample must be at least 1, got {n}")
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a, b = a.ravel().astype(float), b.ravel().astype(float)
    du = (a + (b + 0.5) / n) / n - 0.5
    dv = (b + (n - 1 - a + 0.5) / n) / n - 0.5
    s = np.ascontiguousarray(np.stack([du, dv], axis=1))
    hit = np.flatnonzero((np.abs(s) < 1e-12).all(axis=1))
    return s, int(hit[0]) if hit.size else -1


def ray_derivatives(rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Change of the camera-frame ray per pixel along columns and rows, ``(h, w, 3)`` each.

    Central differences (one-sided at the border): exact for a pinhole camera, whose rays
    are linear in the pixel position, and first-order for a distorted one.
    """
    du = np.gradient(rays, axis=1) if rays.shape[1] > 1 else np.zeros_like(rays)
    dv = np.gradient(rays, axis=0) if rays.shape[0] > 1 else np.zeros_like(rays)
    return np.ascontiguousarray(du), np.ascontiguousarray(dv)


def pinhole_rays(K: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Camera-frame ray directions ``K^-1 [j, i, 1]`` of every pixel, shape ``(h, w, 3)``."""
    w, h = size
    Ki = np.linalg.inv(np.asarray(K, float)[:3, :3])
    jj, ii = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    pix = np.stack([jj, ii, np.ones_like(jj)], axis=-1)
    r = pix @ Ki.T
    return np.ascontiguousarray(r / r[..., 2:3])


_PA, _PB = np.triu_indices(8, 1)


def cull_ranges(corners: np.ndarray, rot: np.ndarray, origin: np.ndarray, K: np.ndarray,
                size: tuple[int, int], margin: float = 2.0, near: float = 0.02) -> np.ndarray:
    """Pixel rectangle ``(row0, row1, col0, col1)`` per primitive from its bounding corners.

    The convex hull of the 8 bounding points is clipped at the plane ``z = near`` (every
    pair of points that straddles it adds its crossing point), then projected with the
    pinhole ``K``. Primitives wholly behind the camera get an empty range.
    """
    w, h = size
    cam = (corners - origin) @ rot  # world -> camera: R^T (X - o)
    z = cam[..., 2]
    out = np.empty((len(corners), 4), dtype=np.int64)
    out[:] = (0, h - 1, 0, w - 1)
    front = z > near
    behind = ~front.any(axis=1)
    a, b = cam[:, _PA], cam[:, _PB]
    za, zb = z[:, _PA], z[:, _PB]
    cross = (za > near) != (zb > near)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(cross, (near - za) / (zb - za), np.nan)
    pts = np.concatenate([np.where(front[..., None], cam, np.nan),
                          a + s[..., None] * (b - a)], axis=1)
    with np.errstate(invalid="ignore"):
        u = K[0, 0] * pts[..., 0] / pts[..., 2] + K[0, 1] * pts[..., 1] / pts[..., 2] + K[0, 2]
        v = K[1, 1] * pts[..., 1] / pts[..., 2] + K[1, 2]
    keep = ~behind
    if keep.any():
        lim = 4.0 * max(w, h)
        r = np.stack([np.nanmin(v[keep], 1) - margin, np.nanmax(v[keep], 1) + margin,
                      np.nanmin(u[keep], 1) - margin, np.nanmax(u[keep], 1) + margin], 1)
        r = np.clip(r, -lim, lim)
        r[:, 0::2] = np.floor(r[:, 0::2])
        r[:, 1::2] = np.ceil(r[:, 1::2])
        out[keep] = r.astype(np.int64)
    out[behind] = (1, 0, 1, 0)
    return out


def distorted_ranges(ranges: np.ndarray, rays: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Turn pinhole pixel rectangles into conservative ones of a distorted camera.

    ``rays`` give each distorted pixel's undistorted position ``(u, v) = K (x, y, 1)``. A
    row can see rectangle ``[v0, v1]`` when its ``v`` span meets it; the spans are made
    monotone (running max / min) so the searched row and column bounds stay conservative.
    """
    U = K[0, 0] * rays[..., 0] + K[0, 1] * rays[..., 1] + K[0, 2]
    V = K[1, 1] * rays[..., 1] + K[1, 2]
    vmax = np.maximum.accumulate(V.max(axis=1))
    vmin = np.minimum.accumulate(V.min(axis=1)[::-1])[::-1]
    umax = np.maximum.accumulate(U.max(axis=0))
    umin = np.minimum.accumulate(U.min(axis=0)[::-1])[::-1]
    out = ranges.copy()
    ok = ranges[:, 0] <= ranges[:, 1]
    r = ranges[ok].astype(np.float64)
    out[ok, 0] = np.searchsorted(vmax, r[:, 0], side="left")
    out[ok, 1] = np.searchsorted(vmin, r[:, 1], side="right") - 1
    out[ok, 2] = np.searchsorted(umax, r[:, 2], side="left")
    out[ok, 3] = np.searchsorted(umin, r[:, 3], side="right") - 1
    return out


def render_view(prims: np.ndarray, mats: np.ndarray, corners: np.ndarray, rays: np.ndarray,
                rot: np.ndarray, origin: np.ndarray, K: np.ndarray, *, sun, ambient: float,
                sky: float, cull_margin: float = 2.0, distorted: bool = False,
                cull: bool = True, shadow=None, supersample: int = 1, ray_derivs=None):
    """Render one camera: ``(brightness float32, depth float32, walk uint8)``, each ``(h, w)``.

    ``K`` is used for view culling and the pixel footprint only; the geometry comes from
    ``rays`` (camera frame, ``z = 1``), ``rot`` (camera-to-world) and ``origin``. A
    ``distorted`` camera (rays not those of ``K``) is culled with :func:`distorted_ranges`;
    ``cull=False`` intersects every primitive at every pixel. ``shadow`` is a
    ``(map, params)`` pair of :func:`bvs.sim.shadow.build_shadow_map` (None: no shadows).

    ``supersample = n`` averages the brightness of ``n x n`` rays per pixel
    (:func:`sample_offsets`; 1 = one ray through the pixel centre); depth and walk flag
    always come from the pixel-centre ray. ``ray_derivs`` are
    :func:`ray_derivatives` of ``rays`` (computed when None).
    """
    h, w = rays.shape[:2]
    rot = np.ascontiguousarray(rot, dtype=np.float64)
    origin = np.ascontiguousarray(origin, dtype=np.float64)
    sun = np.asarray(sun, float)
    sun = sun / np.linalg.norm(sun)
    ranges = cull_ranges(corners, rot, origin, K, (w, h), cull_margin)
    if distorted:
        ranges = distorted_ranges(ranges, rays, K)
    if not cull:  # every primitive everywhere (reference for the culling test)
        ranges[:] = (0, h - 1, 0, w - 1)
    offsets, indices = bin_tiles(ranges, h, w, TILE)
    alb = np.empty((h, w), np.float32)
    dep = np.empty((h, w), np.float32)
    walk = np.empty((h, w), np.uint8)
    smap, sparams = shadow if shadow is not None else (np.zeros((1, 1), np.float32),
                                                       np.zeros(SHADOW_PARAMS))
    samples, center = sample_offsets(supersample)
    if samples.shape[0] == 1:
        du = dv = rays  # not read
    else:
        du, dv = ray_derivatives(rays) if ray_derivs is None else ray_derivs
    trace(rays, du, dv, samples, center, rot, origin, prims, mats, offsets, indices, TILE, sun,
          float(ambient), float(sky), 1.0 / (float(K[0, 0]) * int(supersample)), smap, sparams,
          alb, dep, walk)
    return alb, dep, walk
