"""Small images, labels and videos for the tests of `bvs.dataset` and `bvs dataset`."""

from __future__ import annotations

import cv2
import numpy as np


def image(h: int = 48, w: int = 64, seed: int = 0) -> np.ndarray:
    """A random 8-bit grey image."""
    return (np.random.default_rng(seed).random((h, w)) * 255).astype(np.uint8)


def label(h: int = 48, w: int = 64) -> np.ndarray:
    """A bool label: the lower half between columns 10 and 50."""
    lab = np.zeros((h, w), bool)
    lab[h // 2:, 10:50] = True
    return lab


def write_video(path, frames: int, shift: int = 0):
    """A 64x48 MJPG video of a moving vertical line; returns ``path``."""
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15, (64, 48))
    assert w.isOpened()
    for i in range(frames):
        img = np.zeros((48, 64, 3), np.uint8)
        img[:, (i * 4 + shift) % 64] = 255
        w.write(img)
    w.release()
    return path
