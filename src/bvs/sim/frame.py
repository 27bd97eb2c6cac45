"""One stereo frame of a synthetic walk: images, ground-truth disparity and label."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .camera import FPS, Rig, camera_rotation, make_rig, undistorted_rays
from .labels import accessible_section
from .photometric import Photometric, expose, vignette
from .render import pinhole_rays, ray_derivatives, render_view
from .scenes import build_scene, resolve_name
from .shadow import build_shadow_map


@dataclass
class Frame:
    """Everything rendered for one frame.

    ``left``/``right`` are the 8-bit grey views as written to disk (unrectified and
    distorted for a raw rig). ``disparity`` is the ground-truth disparity of the
    (rectified) left view, ``f·B/Z`` (float32, 0 where the ray hits the sky);
    ``disparity_right`` the same for the right view (``d_R(x - d) = d`` where visible;
    for a raw rig only with ``rectified=True``, else None).
    ``walkable`` marks walkable surface pixels, ``label`` the accessible section (0/255).
    ``rect_left``/``rect_right`` are the views rendered directly with the rectified
    cameras of a raw rig (only with ``rectified=True``).
    """

    index: int
    time: float
    left: np.ndarray
    right: np.ndarray
    disparity: np.ndarray
    disparity_right: np.ndarray | None
    walkable: np.ndarray
    label: np.ndarray
    pose: tuple
    rect_left: np.ndarray | None = None
    rect_right: np.ndarray | None = None


def video_seed(name: str, seed: int) -> list[int]:
    """Seed sequence of a video: ``[seed, crc32(name)]`` (stable across runs and platforms)."""
    return [int(seed), zlib.crc32(name.encode())]


@lru_cache(maxsize=32)
def _scene(name: str, seed: int):
    return build_scene(name, np.random.default_rng(video_seed(name, seed)))


SHADOW_CHUNK = 20.0  # metres of path per shadow map


@lru_cache(maxsize=4)
def _shadow(name: str, seed: int, chunk: int):
    """Shadow map of the static scene around path section ``chunk`` (see bvs.sim.shadow)."""
    scene = _scene(name, seed)[0]
    prims, corners = scene.static()
    z0 = chunk * SHADOW_CHUNK
    return build_shadow_map(prims, corners, scene.sun, (-16.0, -1.5, z0 - 10.0),
                            (16.0, 12.5, z0 + SHADOW_CHUNK + 40.0))


@lru_cache(maxsize=8)
def _rig(scale: float, raw: bool) -> Rig:
    return make_rig(scale, raw)


def _rays(rig: Rig, key: str) -> np.ndarray:
    if key not in rig.rays:
        if key == "L":
            rig.rays[key] = (undistorted_rays(rig.K1, rig.D1, rig.size) if rig.raw
                             else pinhole_rays(rig.K1, rig.size))
        elif key == "R":
            rig.rays[key] = (undistorted_rays(rig.K2, rig.D2, rig.size) if rig.raw
                             else pinhole_rays(rig.K2, rig.size))
        elif key == "rL":
            rig.rays[key] = pinhole_rays(rig.P1[:, :3], rig.size)
        else:
            rig.rays[key] = pinhole_rays(rig.P2[:, :3], rig.size)
    return rig.rays[key]


def _ray_derivs(rig: Rig, key: str):
    dkey = key + "/d"
    if dkey not in rig.rays:
        rig.rays[dkey] = ray_derivatives(_rays(rig, key))
    return rig.rays[dkey]


#: Default rays per pixel along each axis (``supersample = 2``: 4 rays, a rotated grid).
SUPERSAMPLE = 2


def render_frame(video: str, frame: int, *, scale: float = 1.0, seed: int = 0,
                 raw: bool = False, photometric: bool | Photometric = True,
                 rectified: bool = False, supersample: int = SUPERSAMPLE) -> Frame:
    """Render frame ``frame`` (at ``frame / 15`` s) of the named synthetic video.

    Parameters
    ----------
    video : str
        Folder or display name of a scene (see :data:`bvs.sim.SCENES`), e.g. ``"sidewalk"``.
    frame : int
        Frame index; the walk runs at 15 frames/s.
    scale : float
        Image scale; 1 gives 1028x768 with ``fx = 800`` (thesis 4.2.1), 0.5 gives 514x384.
    seed : int
        Seed of the scene layout, the walk's oscillation phases and the sensor noise.
    raw : bool
        Render unrectified views with lens distortion and a slightly rotated right
        camera. Ground truth always refers to the rectified left camera ``P1``.
    photometric : bool or Photometric
        Camera response (gain drift, left/right mismatch, vignetting, noise); ``False``
        renders an ideal camera (``round(255 · 0.95 · L)``).
    rectified : bool
        With ``raw``, also render the views of the rectified cameras directly.
    supersample : int
        Anti-aliasing: each pixel's brightness is the mean of ``supersample²`` rays on a
        rotated grid inside the pixel (:func:`bvs.sim.render.sample_offsets`), so thin
        joints and distant texture are box-filtered alike in both views; 1 casts one ray
        through the pixel centre. Ground-truth disparity, walkable mask and label always
        come from the pixel-centre ray.

    Returns
    -------
    Frame

    Examples
    --------
    >>> f = render_frame("corridor", 0, scale=0.1, photometric=False)
    >>> f.left.shape, f.left.dtype, bool(f.disparity.max() > 0)
    ((77, 103), dtype('uint8'), True)
    """
    try:
        video = resolve_name(video)
    except KeyError:
        raise KeyError(f"unknown synthetic video '{video}'") from None
    scene, walk, phases = _scene(video, int(seed))
    rig = _rig(float(scale), bool(raw))
    params = photometric if isinstance(photometric, Photometric) else (
        Photometric() if photometric else Photometric.off())
    t = frame / FPS
    pos, yaw, pitch, roll = walk.pose(t, phases)
    Rwc = camera_rotation(yaw, pitch, roll)
    prims, mats, corners = scene.pack(t)
    shadow = _shadow(video, int(seed), int(pos[2] // SHADOW_CHUNK)) if scene.shadows else None
    common = dict(sun=scene.sun, ambient=scene.ambient, sky=scene.sky, shadow=shadow)
    fB = rig.fx * rig.baseline

    ss = int(supersample)
    if ss < 1:
        raise ValueError(f"supersample must be at least 1, got {supersample}")

    def view(key, rot, origin, K, distorted=False):
        return render_view(prims, mats, corners, _rays(rig, key), rot, origin, K,
                           distorted=distorted, supersample=ss,
                           ray_derivs=_ray_derivs(rig, key) if ss > 1 else None, **common)

    c2 = pos + Rwc @ rig.right_center()
    if raw:
        aL, _, _ = view("L", Rwc, pos, rig.K1, True)
        aR, _, _ = view("R", Rwc @ rig.R.T, c2, rig.K2, True)
        rL, dL, wL = view("rL", Rwc @ rig.R1.T, pos, rig.P1)
        rR = dR = None
        if rectified:
            rR, dR, _ = view("rR", Rwc @ rig.R.T @ rig.R2.T, c2, rig.P2)
    else:
        aL, dL, wL = view("L", Rwc, pos, rig.K1)
        aR, dR, _ = view("R", Rwc, c2, rig.K2)
    disp = np.where(dL > 0, fB / np.maximum(dL, 1e-6), 0).astype(np.float32)
    disp_r = None if dR is None else np.where(dR > 0, fB / np.maximum(dR, 1e-6), 0).astype(
        np.float32)
    walkable = (wL > 0) & (dL > 0)
    label = accessible_section(walkable).astype(np.uint8) * 255

    rng = np.random.default_rng(video_seed(video, seed) + [int(frame)])
    gl, gr, off = params.gains(t, float(phases[6]))
    vig = vignette(rig.size, params.vignetting) if params.vignetting else None
    left = expose(aL, gl, 0.0, params, rng, vig)
    right = expose(aR, gr, off, params, rng, vig)
    out = Frame(int(frame), t, left, right, disp, disp_r, walkable, label,
                (pos, yaw, pitch, roll))
    if raw and rectified:
        out.rect_left = expose(rL, gl, 0.0, params, rng, vig)
        out.rect_right = expose(rR, gr, off, params, rng, vig)
    return out

