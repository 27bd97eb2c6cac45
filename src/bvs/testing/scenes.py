"""Analytic scenes for tests and benchmarks: disparity maps of a pinhole stereo camera
over a ground plane, boxes and poles on it, and a small labelled dataset in the thesis
layout built from them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..dataset import layout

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

def scene(seed: int, shape=(192, 256)):
    """Ground plane with one or two boxes; label = ground pixels reachable straight up
    from the bottom border (pixel-exact), like the thesis' hand labels."""
    rng = np.random.default_rng(seed)
    d = ground_plane(shape, focal=220.0, pitch=rng.uniform(0.35, 0.5),
                     roll=rng.uniform(-0.15, 0.15))
    obstacle = np.zeros(shape, bool)
    for _ in range(int(rng.integers(1, 3))):
        x0 = int(rng.integers(0, shape[1] - 60))
        x1 = x0 + int(rng.integers(30, 60))
        foot = int(rng.integers(110, 170))
        top = foot - int(rng.integers(30, 80))
        d[top:foot, x0:x1] = float(np.median(d[foot, x0:x1]))
        obstacle[top:foot, x0:x1] = True
    ground_px = (d > 0) & ~obstacle
    # reachable: walk up each column from the bottom while on the ground
    blocked = np.cumsum(~ground_px[::-1], axis=0)[::-1] > 0
    label = ground_px & ~blocked
    noisy = d + rng.normal(0, 0.05, shape).astype(np.float32)
    noisy[d == INVALID] = INVALID
    img = (np.clip(noisy, 0, 60) * 4).astype(np.uint8)
    return img, noisy, label


def make_dataset(root: Path, videos=("walk", "alley"), frames=(30, 35, 40)) -> Path:
    for vi, v in enumerate(videos):
        for fi, f in enumerate(frames):
            img, d, label = scene(10 * vi + fi)
            layout.write_frame(root, v, f, img, np.roll(img, -4, axis=1), label=label,
                               disparity=d, gt_disparity=d)
        # one unlabelled frame: must be ignored by the evaluation
        img, d, _ = scene(99)
        layout.write_frame(root, v, frames[-1] + 1, img, img)
    layout.write_videos(root, videos)
    return root

