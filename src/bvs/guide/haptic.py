"""Vibration cues: per-actuator intensities from the obstacles, and the wire protocol.

Layouts
-------
``belt``: ``n`` actuators (default 8) around the waist, actuator ``k`` at bearing
``k·360/n`` degrees clockwise from straight ahead (8: 0, 45, 90, 135, 180, -135, -90, -45).
``band``: 3 actuators, at -45 (left), 0 (centre) and 45 (right) degrees.

Intensity (0..255), strong and simple patterns because vibration is hard to feel while
holding a cane or a guide dog (ASSETS 2018): only obstacles nearer than
``alert_distance`` count; an obstacle at ``distance < stop_distance`` has the level
``LEVEL_NEAR`` = 255, a farther one ``LEVEL_FAR`` = 160. The actuator whose sector holds the
obstacle's bearing gets the level, the other actuators whose sectors the obstacle's
angular extent (``±atan(width/2 / distance)``) overlaps get half of it. Each actuator takes
the strongest of its obstacles.

Protocol (version 1)
--------------------
One frame per advice, one JSON object per line (UTF-8/ASCII, no spaces, ``\\n``-terminated),
keys in this order::

    {"v":1,"seq":42,"t":2.800,"layout":"belt","n":8,"i":[255,80,0,0,0,0,0,0],"stop":true}

``v`` protocol version; ``seq`` frame counter from 0; ``t`` time in seconds (3 decimals);
``layout`` and ``n`` as above; ``i`` the intensities in actuator order; ``stop`` true when
the advice is blocked: the device then plays the stop pattern (every actuator at 255,
200 ms on / 200 ms off) until a frame with ``"stop":false`` arrives. A device that hears
nothing for 1 s turns every actuator off. Over UDP each datagram holds one line; over a
serial port (115200 8N1 by default) the lines follow one another.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import BVSError
from .advice import Advice

__all__ = ["LAYOUTS", "LEVEL_FAR", "LEVEL_NEAR", "PROTOCOL_VERSION", "HapticFrame",
           "actuator_bearings", "decode_frame", "encode_frame", "intensities", "render_strip"]

LAYOUTS = ("belt", "band")
LEVEL_NEAR = 255
LEVEL_FAR = 160
PROTOCOL_VERSION = 1


def actuator_bearings(layout: str = "belt", n: int = 8) -> np.ndarray:
    """Bearings of the actuators in degrees, in ``(-180, 180]``.

    Examples
    --------
    >>> actuator_bearings("belt", 8).tolist()
    [0.0, 45.0, 90.0, 135.0, 180.0, -135.0, -90.0, -45.0]
    >>> actuator_bearings("band").tolist()
    [-45.0, 0.0, 45.0]
    """
    if layout == "band":
        return np.array([-45.0, 0.0, 45.0])
    if layout != "belt":
        raise BVSError(f"haptic: layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    if n < 1:
        raise BVSError(f"haptic: a belt needs at least 1 actuator, got {n}")
    b = np.arange(n) * 360.0 / n
    return np.where(b > 180.0, b - 360.0, b)


def _sector(layout: str, n: int) -> float:
    return 45.0 if layout == "band" else 360.0 / n


def _wrap(a):
    return (np.asarray(a, float) + 180.0) % 360.0 - 180.0


def intensities(advice: Advice, layout: str = "belt", n: int = 8,
                alert_distance: float = 3.0) -> np.ndarray:
    """Per-actuator intensities 0..255 (uint8) from the advice's obstacles.

    Examples
    --------
    >>> from bvs.guide import Advice
    >>> a = Advice(1.0, 0.0, True, ((-44.0, 1.0, 0.1),), None, "fit", np.zeros(1), np.zeros(1))
    >>> intensities(a).tolist()
    [0, 0, 0, 0, 0, 0, 0, 255]
    """
    bearings = actuator_bearings(layout, n)
    half = _sector(layout, len(bearings)) / 2.0
    out = np.zeros(len(bearings))
    for bearing, distance, width in advice.obstacles:
        if distance >= alert_distance:
            continue
        level = LEVEL_NEAR if distance < advice.stop_distance else LEVEL_FAR
        extent = math.degrees(math.atan2(max(width, 0.0) / 2.0, max(distance, 1e-3)))
        delta = np.abs(_wrap(bearing - bearings))
        home = delta <= half
        if layout == "band" and not home.any():
            continue                        # outside what a 3-actuator band covers
        if not home.any():
            home = delta == delta.min()
        overlap = (delta - extent <= half) & ~home
        out = np.maximum(out, np.where(home, level, np.where(overlap, level / 2, 0)))
    return np.round(out).astype(np.uint8)


@dataclass(frozen=True)
class HapticFrame:
    """One frame of the protocol (see the module docstring)."""

    seq: int
    t: float
    layout: str
    intensities: tuple[int, ...]
    stop: bool

    @classmethod
    def from_advice(cls, advice: Advice, seq: int, t: float, layout: str = "belt", n: int = 8,
                    alert_distance: float = 3.0) -> HapticFrame:
        i = intensities(advice, layout, n, alert_distance)
        return cls(int(seq), round(float(t), 3), layout, tuple(int(v) for v in i),
                   bool(advice.blocked))


def encode_frame(frame: HapticFrame) -> bytes:
    """The frame as one protocol line (bytes, ``\\n``-terminated).

    Examples
    --------
    >>> encode_frame(HapticFrame(3, 0.2, "band", (0, 255, 80), True))
    b'{"v":1,"seq":3,"t":0.2,"layout":"band","n":3,"i":[0,255,80],"stop":true}\\n'
    """
    obj = {"v": PROTOCOL_VERSION, "seq": frame.seq, "t": round(frame.t, 3),
           "layout": frame.layout, "n": len(frame.intensities),
           "i": list(frame.intensities), "stop": frame.stop}
    return (json.dumps(obj, separators=(",", ":")) + "\n").encode("ascii")


def decode_frame(line: bytes | str) -> HapticFrame:
    """Parse one protocol line (what a device does); raises BVSError on a malformed one."""
    try:
        obj = json.loads(line)
        if obj["v"] != PROTOCOL_VERSION:
            raise BVSError(f"haptic frame: protocol version {obj['v']} is not "
                           f"{PROTOCOL_VERSION}")
        i = tuple(int(v) for v in obj["i"])
        if len(i) != obj["n"] or not all(0 <= v <= 255 for v in i):
            raise BVSError("haptic frame: 'i' must hold n intensities in 0..255")
        return HapticFrame(int(obj["seq"]), float(obj["t"]), str(obj["layout"]), i,
                           bool(obj["stop"]))
    except (ValueError, KeyError, TypeError) as e:
        raise BVSError(f"haptic frame: malformed line ({e.__class__.__name__}: {e})") from None


def render_strip(frame: HapticFrame, cell: int = 64) -> np.ndarray:
    """The visual simulator: one disc per actuator, brighter = stronger (BGR uint8).

    Actuators are drawn left to right from -180 to 180 degrees (the wearer's left to right,
    the back at both ends); a red frame marks the stop pattern.
    """
    n = len(frame.intensities)
    bearings = actuator_bearings(frame.layout, n)
    order = np.argsort(bearings, kind="stable")
    img = np.full((cell + 22, cell * n, 3), 30, np.uint8)
    for col, k in enumerate(order):
        v = frame.intensities[k]
        c = (col * cell + cell // 2, cell // 2 + 2)
        cv2.circle(img, c, cell // 2 - 6, (int(v * 0.3), int(v * 0.8), int(v)), -1,
                   cv2.LINE_AA)
        cv2.circle(img, c, cell // 2 - 6, (120, 120, 120), 1, cv2.LINE_AA)
        cv2.putText(img, f"{bearings[k]:+.0f}", (col * cell + 6, cell + 16),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, (200, 200, 200), 1, cv2.LINE_AA)
    if frame.stop:
        cv2.rectangle(img, (0, 0), (img.shape[1] - 1, img.shape[0] - 1), (0, 0, 255), 3)
    return img
