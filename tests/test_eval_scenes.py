"""A small synthetic dataset in the thesis layout for the evaluation tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from test_ground_scenes import INVALID, ground_plane

from bvs.dataset import layout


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


def test_scene_label_is_reachable_ground():
    img, d, label = scene(0)
    assert label[-1].any() and not label.all()
    # every labelled pixel is on the ground (positive disparity) below no obstacle
    assert (d[label] > 0).all()
    assert img.dtype == np.uint8 and d.dtype == np.float32
