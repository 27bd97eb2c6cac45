"""Saved calibration shots and the alignment overlay."""

from __future__ import annotations

import glob
import os
import re

import cv2
import numpy as np

from ..errors import BVSError

__all__ = ["SHOT_PATTERN", "draw_grid_overlay", "load_shots", "save_shot"]

#: File names of saved shots inside ``directory``: ``shot_0007_2.png`` = shot 7, node 2.
SHOT_PATTERN = "shot_{SHOT:04d}_{NODE}.png"
_SHOT_RE = re.compile(r"shot_(\d+)_(\d+)\.png$")


def save_shot(directory: str, shot: int, images: list[np.ndarray]) -> list[str]:
    """Write the images of one shot (one per node) as PNG; returns the paths."""
    os.makedirs(directory, exist_ok=True)
    paths = []
    for node, img in enumerate(images, start=1):
        p = os.path.join(directory, SHOT_PATTERN.format(SHOT=shot, NODE=node))
        if not cv2.imwrite(p, np.ascontiguousarray(img)):
            raise BVSError(f"cannot write calibration shot {p}")
        paths.append(p)
    return paths


def load_shots(directory: str, num_nodes: int) -> list[list[np.ndarray]]:
    """Read all saved shots of ``directory`` in shot order: ``shots[k][node]``.

    Shots missing an image of some node are skipped. Raises ``BVSError`` when the folder
    holds no complete shot.
    """
    found: dict[int, dict[int, str]] = {}
    for p in glob.glob(os.path.join(directory, "shot_*_*.png")):
        m = _SHOT_RE.search(os.path.basename(p))
        if m:
            found.setdefault(int(m.group(1)), {})[int(m.group(2))] = p
    shots = []
    for k in sorted(found):
        nodes = found[k]
        if not all(n in nodes for n in range(1, num_nodes + 1)):
            continue
        imgs = [cv2.imread(nodes[n], cv2.IMREAD_UNCHANGED) for n in range(1, num_nodes + 1)]
        if any(i is None for i in imgs):
            continue
        shots.append(imgs)
    if not shots:
        raise BVSError(f"no saved calibration shots ({SHOT_PATTERN.format(SHOT=0, NODE=1)} "
                       f"...) for {num_nodes} node(s) in {directory}")
    return shots


def draw_grid_overlay(image: np.ndarray, spacing: int = 32,
                      color: tuple[int, int, int] = (0, 255, 0)) -> np.ndarray:
    """BGR copy of ``image`` with horizontal lines every ``spacing`` rows, to check by eye
    that rectified stereo images are row-aligned."""
    img = np.asarray(image)
    img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img[:, :, :3].copy()
    img[spacing // 2::spacing, :] = color
    return img
