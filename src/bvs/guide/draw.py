"""The advice drawn on a frame: the free corridor, the heading arrow, the distance."""

from __future__ import annotations

import math

import cv2
import numpy as np

from .advice import Advice, ground_point_to_image
from .camera import Camera

__all__ = ["draw_advice"]

_FREE = (80, 200, 80)       # BGR
_BLOCKED = (40, 40, 230)
_ARROW = (0, 220, 255)


def _bgr(image: np.ndarray | None, shape) -> np.ndarray:
    if image is None:
        return np.zeros(tuple(shape[:2]) + (3,), np.uint8)
    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = cv2.normalize(img.astype(np.float32), None, 0, 255, cv2.NORM_MINMAX).astype(
            np.uint8)
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    return img[..., :3].copy()


def _corridor(advice: Advice, camera: Camera, heading_deg: float, length: float):
    a = math.radians(heading_deg)
    s = np.linspace(0.3, max(length, 0.31), 24)
    half = advice.corridor_width / 2
    dx, dz = math.sin(a), math.cos(a)
    left = np.stack([s * dx - half * dz, s * dz + half * dx], 1)
    right = np.stack([s * dx + half * dz, s * dz - half * dx], 1)
    pts = np.concatenate([left, right[::-1]])
    uv = ground_point_to_image(advice.plane, camera, pts[:, 0], pts[:, 1])
    return uv[np.isfinite(uv).all(axis=1)]


def draw_advice(advice: Advice, camera: Camera, image: np.ndarray | None = None,
                shape: tuple[int, int] | None = None) -> np.ndarray:
    """A BGR uint8 picture of the advice over ``image`` (grey, BGR or None: black of ``shape``).

    The straight-ahead corridor is tinted up to the free distance (green, red when
    blocked), the heading corridor is outlined with an arrow at its end, and the text gives
    the free distance, the heading and the plane source.
    """
    img = _bgr(image, shape if image is None else np.shape(image))
    h, w = img.shape[:2]
    colour = _BLOCKED if advice.blocked else _FREE
    if advice.plane is not None:
        poly = _corridor(advice, camera, 0.0, advice.free_distance_m)
        if len(poly) >= 3:
            over = img.copy()
            cv2.fillPoly(over, [np.round(poly).astype(np.int32)], colour, cv2.LINE_AA)
            img = cv2.addWeighted(over, 0.35, img, 0.65, 0)
        length = max(1.0, advice.reach_at(advice.heading_deg))
        a = math.radians(advice.heading_deg)
        ends = ground_point_to_image(advice.plane, camera, [0.5 * math.sin(a), length *
                                                            math.sin(a)],
                                     [0.5 * math.cos(a), length * math.cos(a)])
        if np.isfinite(ends).all():
            p0, p1 = (tuple(int(round(c)) for c in e) for e in ends)
            cv2.arrowedLine(img, p0, p1, _ARROW, max(2, w // 300), cv2.LINE_AA,
                            tipLength=0.08)
    text = "STOP" if advice.blocked else f"{advice.free_distance_m:.1f} m"
    scale = max(0.5, w / 900)
    cv2.putText(img, text, (10, int(36 * scale)), cv2.FONT_HERSHEY_SIMPLEX, 1.2 * scale,
                colour, max(2, int(2 * scale)), cv2.LINE_AA)
    cv2.putText(img, f"heading {advice.heading_deg:+.0f} deg  plane {advice.plane_source}",
                (10, int(64 * scale)), cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale, (230, 230, 230),
                1, cv2.LINE_AA)
    return img
