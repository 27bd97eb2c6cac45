"""Analytic disparity maps for the ground tests: a pinhole stereo camera over a plane."""

from __future__ import annotations

import numpy as np

INVALID = -10.0


def ground_plane(shape=(384, 512), focal=400.0, baseline=0.12, height=1.4, pitch=0.0,
                 roll=0.0) -> np.ndarray:
    """Disparity of a ground plane under a camera ``height`` m above it.

    Camera frame: x right, y down, z forward. The unit vector toward the ground is
    ``g = (sin(roll)·cos(pitch), cos(roll)·cos(pitch), sin(pitch))`` (pitch > 0 looks
    down). A ray ``(u, v, f)`` meets the plane ``g·X = height`` at depth
    ``Z = f·height / (g·(u, v, f))``, so ``d = f·baseline / Z = baseline/height · g·(u, v, f)``:
    linear in the image, with gradient direction ``(sin roll, cos roll)``, i.e. block angle
    ``θ = π/2 - roll``. Above the horizon (``d <= 0``) the map is invalid (sky).
    """
    h, w = shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    u -= (w - 1) / 2
    v -= (h - 1) / 2
    gx = np.sin(roll) * np.cos(pitch)
    gy = np.cos(roll) * np.cos(pitch)
    gz = np.sin(pitch)
    d = baseline / height * (gx * u + gy * v + gz * focal)
    d[d <= 0] = INVALID
    return d.astype(np.float32)


def add_box(d: np.ndarray, x0: int, x1: int, y_top: int, y_foot: int) -> np.ndarray:
    """A fronto-parallel box face standing on the ground at row ``y_foot`` (its whole face
    has the ground disparity of its foot), columns ``x0..x1-1``, rows ``y_top..y_foot-1``."""
    out = d.copy()
    foot = float(np.median(d[y_foot, x0:x1]))
    out[y_top:y_foot, x0:x1] = foot
    return out


def add_pole(d: np.ndarray, x0: int, width: int, y_foot: int) -> np.ndarray:
    """A vertical pole from row ``y_foot`` up to the top border."""
    return add_box(d, x0, x0 + width, 0, y_foot)


def test_scene_generator_is_a_plane_below_the_horizon():
    d = ground_plane(pitch=0.3)
    assert (d[-1] > 0).all() and (d[0] == INVALID).all()
    rows = d[200:, 256].astype(np.float64)
    assert np.allclose(np.diff(rows, 2), 0, atol=1e-4)     # linear in the image
