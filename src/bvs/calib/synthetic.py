"""Synthetic calibration shots: a flat pattern seen by a known (stereo) camera.

Used by the tests and for trying the calibration without a camera. Each output
pixel ``u`` is traced back exactly: ``n = undistort(u; K, D)`` gives the normalised
ray, the board plane pose ``(R_b, t_b)`` gives the homography ``H = [r1 r2 t_b]``
from board to normalised coordinates, so the board point is ``H^-1 n`` and its
texture pixel ``A H^-1 n`` (``A`` from :func:`~bvs.calib.patterns.render_pattern`).
The texture is sampled with ``cv2.remap`` (bilinear), then blurred and noised.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["Rig", "demo_rig", "random_board_poses", "render_stereo_shots", "render_view"]


@dataclass
class Rig:
    """A stereo rig: ``x2 = R x1 + T`` (camera 1 = left)."""

    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    size: tuple[int, int]

    def pose2(self, rvec: np.ndarray, tvec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Board pose in camera 2 from its pose in camera 1."""
        Rb = cv2.Rodrigues(np.asarray(rvec, float))[0]
        return (cv2.Rodrigues(self.R @ Rb)[0],
                self.R @ np.asarray(tvec, float).reshape(3, 1) + self.T.reshape(3, 1))


_RAYS: dict[bytes, np.ndarray] = {}


def _normalised_rays(K: np.ndarray, D: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Undistorted normalised coordinates of every pixel (cached per camera)."""
    key = K.tobytes() + D.tobytes() + np.array(size).tobytes()
    if key not in _RAYS:
        w, h = size
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        pix = np.stack([u.ravel(), v.ravel()], 1).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 30, 1e-10)
        if len(_RAYS) > 8:
            _RAYS.clear()
        _RAYS[key] = cv2.undistortPoints(pix, K, D, R=np.eye(3), P=np.eye(3),
                                         criteria=crit).reshape(-1, 2)
    return _RAYS[key]


def render_view(texture: np.ndarray, A: np.ndarray, K: np.ndarray, D: np.ndarray,
                rvec: np.ndarray, tvec: np.ndarray, size: tuple[int, int],
                blur: float = 0.6, noise: float = 2.0,
                rng: np.random.Generator | None = None) -> np.ndarray:
    """Image (uint8, ``size = (w, h)``) of the flat ``texture`` at pose ``rvec, tvec``."""
    w, h = size
    n = _normalised_rays(np.asarray(K, float), np.asarray(D, float), (int(w), int(h)))
    Rb = cv2.Rodrigues(np.asarray(rvec, float))[0]
    H = np.column_stack([Rb[:, 0], Rb[:, 1], np.asarray(tvec, float).ravel()])
    M = A @ np.linalg.inv(H)
    q = M @ np.vstack([n.T, np.ones(len(n))])
    mx = (q[0] / q[2]).reshape(h, w).astype(np.float32)
    my = (q[1] / q[2]).reshape(h, w).astype(np.float32)
    img = cv2.remap(texture, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=255).astype(np.float32)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise > 0:
        rng = rng or np.random.default_rng(0)
        img = img + rng.normal(0, noise, img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def random_board_poses(n: int, pattern_size: tuple[float, float], rig: Rig,
                       object_points: np.ndarray, distance: tuple[float, float] = (0.45, 0.8),
                       max_tilt_deg: float = 35.0, margin: int = 15,
                       rng: np.random.Generator | None = None,
                       centres: list[tuple[float, float]] | None = None
                       ) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` board poses ``(rvec, tvec)`` in camera 1 with all points inside both images
    (``margin`` px from the border), tilted up to ``max_tilt_deg`` about x and y. The board
    centre lands on a random pixel, or on ``centres[k]`` (pixels of camera 1) for pose k."""
    rng = rng or np.random.default_rng(1)
    w, h = rig.size
    out = []
    cx, cy = pattern_size[0] / 2, pattern_size[1] / 2
    for _ in range(100 * n):
        if len(out) == n:
            break
        ax, ay = np.deg2rad(rng.uniform(-max_tilt_deg, max_tilt_deg, 2))
        az = np.deg2rad(rng.uniform(-15, 15))
        Rb = cv2.Rodrigues(np.array([ax, 0, 0]))[0] @ cv2.Rodrigues(np.array([0, ay, 0]))[0] \
            @ cv2.Rodrigues(np.array([0, 0, az]))[0]
        z = rng.uniform(*distance)
        # the board centre lands on a random pixel of camera 1
        if centres is not None:
            px = np.array([*centres[len(out)], 1.0])
        else:
            px = np.array([rng.uniform(0.1, 0.9) * w, rng.uniform(0.1, 0.9) * h, 1.0])
        ray = np.linalg.inv(rig.K1) @ px
        centre = ray / ray[2] * z
        t = centre - Rb @ np.array([cx, cy, 0.0])
        rvec = cv2.Rodrigues(Rb)[0]
        ok = True
        for K, D, (r, tt) in ((rig.K1, rig.D1, (rvec, t)), (rig.K2, rig.D2, rig.pose2(rvec, t))):
            p, _ = cv2.projectPoints(object_points.astype(np.float64), r, tt, K, D)
            p = p.reshape(-1, 2)
            Xc = (cv2.Rodrigues(r)[0] @ object_points.T.astype(float)).T + np.ravel(tt)
            if (Xc[:, 2] <= 0.05).any() or (p < margin).any() or (p[:, 0] > w - margin).any() \
                    or (p[:, 1] > h - margin).any():
                ok = False
                break
        if ok:
            out.append((rvec.ravel(), t.ravel()))
    return out


def demo_rig(size: tuple[int, int] = (640, 480)) -> Rig:
    """A plausible small stereo rig: f ≈ 520 px at 640x480, 12 cm baseline, mild barrel
    distortion and a slight relative rotation (so rectification is not trivial)."""
    s = size[0] / 640.0
    K1 = np.array([[520.0 * s, 0, 322 * s], [0, 518 * s, 243 * s], [0, 0, 1]])
    K2 = np.array([[515.0 * s, 0, 318 * s], [0, 516 * s, 238 * s], [0, 0, 1]])
    D1 = np.array([-0.12, 0.05, 0.001, -0.0005, 0])
    D2 = np.array([-0.10, 0.03, -0.0008, 0.0006, 0])
    R = cv2.Rodrigues(np.array([0.01, -0.03, 0.008]))[0]
    T = np.array([[-0.12], [0.003], [0.002]])
    return Rig(K1, D1, K2, D2, R, T, tuple(size))


def render_stereo_shots(rig: Rig, spec, n: int, seed: int = 3,
                        distance: tuple[float, float] = (0.38, 0.62), noise: float = 2.0,
                        centres: list[tuple[float, float]] | None = None, max_tilt_deg=35.0
                        ) -> list[tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]]:
    """``n`` stereo shots ``(left, right, (rvec, tvec))`` of the pattern ``spec`` (a
    :class:`~bvs.calib.patterns.PatternSpec`) at random poses fully visible in both cameras."""
    from .patterns import render_pattern

    tex, A = render_pattern(spec, 1200)
    poses = random_board_poses(n, spec.size, rig, spec.object_points(), distance=distance,
                               rng=np.random.default_rng(seed), centres=centres,
                               max_tilt_deg=max_tilt_deg)
    if len(poses) < n:
        raise ValueError(f"found only {len(poses)} of {n} board poses visible in both cameras")
    rng = np.random.default_rng(seed + 100)
    shots = []
    for rv, tv in poses:
        r2, t2 = rig.pose2(rv, tv)
        shots.append((render_view(tex, A, rig.K1, rig.D1, rv, tv, rig.size, noise=noise, rng=rng),
                      render_view(tex, A, rig.K2, rig.D2, r2, t2, rig.size, noise=noise, rng=rng),
                      (rv, tv)))
    return shots
