"""The stereo rig and the walking person who carries it.

Camera frame (OpenCV): ``x`` right, ``y`` down, ``z`` forward. The left camera is the
rig's reference; the right one sits ``baseline`` metres along the left camera's ``x``.

The orientation of the left camera in the world (``X`` right, ``Y`` up, ``Z`` forward) is
``R_wc = Ry(yaw) · Rx(pitch) · diag(1, -1, 1) · Rz(roll)``: yaw turns the view to the
right (+X), a positive pitch looks down, roll turns about the optical axis.

The walk (:class:`Walk`) follows a polyline of way points at about 1.2 m/s. The head
bobs and the view pitches at the step frequency (about 1.8 steps/s) and rolls at half of
it (the body sways from one foot to the other); the yaw drifts slowly. All oscillation
phases come from the seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

FPS = 15.0
BASE_SIZE = (1028, 768)
BASE_FX = 800.0
BASELINE = 0.12


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def camera_rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Camera-to-world rotation ``Ry(yaw) Rx(pitch) diag(1,-1,1) Rz(roll)``.

    Examples
    --------
    >>> R = camera_rotation(0.0, math.radians(30), 0.0)
    >>> np.round(R @ [0, 0, 1], 3).tolist()   # optical axis looks 30 degrees down
    [0.0, -0.5, 0.866]
    """
    return rot_y(yaw) @ rot_x(pitch) @ np.diag([1.0, -1.0, 1.0]) @ rot_z(roll)


@dataclass
class Rig:
    """Intrinsics and extrinsics of the stereo pair, OpenCV conventions.

    ``R, T`` map left-camera coordinates to right-camera ones, ``x2 = R x1 + T``.
    ``R1, R2, P1, P2, Q`` are the rectification of ``cv2.stereoRectify``; the rectified
    cameras are what the ground truth refers to. For a rectified rig (``raw=False``)
    they are the identity, and ``P1 = [K | 0]``, ``P2 = [K | (-f B, 0, 0)]``.
    """

    size: tuple[int, int]
    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Q: np.ndarray
    roi1: tuple[int, int, int, int]
    roi2: tuple[int, int, int, int]
    raw: bool = False
    rays: dict = field(default_factory=dict, repr=False)

    @property
    def fx(self) -> float:
        """Focal length of the rectified pair (pixels)."""
        return float(self.P1[0, 0])

    @property
    def baseline(self) -> float:
        """Baseline of the rectified pair, ``-P2[0,3] / P2[0,0]`` (metres)."""
        return float(-self.P2[0, 3] / self.P2[0, 0])

    def right_center(self) -> np.ndarray:
        """Centre of the right camera in left-camera coordinates, ``-R^T T``."""
        return (-self.R.T @ self.T).ravel()


def make_rig(scale: float = 1.0, raw: bool = False, alpha: float = 0.0) -> Rig:
    """The default rig: ``fx = 800·scale`` at ``1028·scale x 768·scale``, baseline 0.12 m.

    With ``raw=True`` both cameras get radial distortion ``(k1, k2)`` and slightly different
    intrinsics, and the right camera is turned by a small rotation (about 0.5 degrees);
    the rectification is ``cv2.stereoRectify(..., flags=CALIB_ZERO_DISPARITY, alpha)``.

    Examples
    --------
    >>> rig = make_rig(0.5)
    >>> rig.size, rig.fx, rig.baseline
    ((514, 384), 400.0, 0.12)
    """
    w, h = (int(round(BASE_SIZE[0] * scale)), int(round(BASE_SIZE[1] * scale)))
    f = BASE_FX * scale
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1]], dtype=float)
    if not raw:
        P1 = np.hstack([K, np.zeros((3, 1))])
        P2 = P1.copy()
        P2[0, 3] = -f * BASELINE
        Q = np.array([[1, 0, 0, -cx], [0, 1, 0, -cy], [0, 0, 0, f], [0, 0, 1 / BASELINE, 0]])
        return Rig((w, h), K, np.zeros((1, 5)), K.copy(), np.zeros((1, 5)), np.eye(3),
                   np.array([[-BASELINE], [0.0], [0.0]]), np.eye(3), np.eye(3), P1, P2, Q,
                   (0, 0, w, h), (0, 0, w, h), False)
    K1 = np.array([[f * 1.004, 0, cx + 3.0 * scale], [0, f * 1.006, cy - 2.0 * scale],
                   [0, 0, 1]])
    K2 = np.array([[f * 0.996, 0, cx - 4.0 * scale], [0, f * 0.998, cy + 2.5 * scale],
                   [0, 0, 1]])
    D1 = np.array([[-0.16, 0.05, 0.0, 0.0, 0.0]])
    D2 = np.array([[-0.15, 0.045, 0.0, 0.0, 0.0]])
    R, _ = cv2.Rodrigues(np.array([0.004, -0.007, 0.003]))
    c2 = np.array([[BASELINE], [0.0015], [-0.001]])  # right centre in left coordinates
    T = -R @ c2
    R1, R2, P1, P2, Q, roi1, roi2 = cv2.stereoRectify(
        K1, D1, K2, D2, (w, h), R, T, flags=cv2.CALIB_ZERO_DISPARITY, alpha=alpha)
    return Rig((w, h), K1, D1, K2, D2, R, T, R1, R2, P1, P2, Q, tuple(int(v) for v in roi1),
               tuple(int(v) for v in roi2), True)


def undistorted_rays(K: np.ndarray, D: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Camera-frame ray ``(x, y, 1)`` of every pixel of a distorted camera.

    ``cv2.undistortPoints`` inverts the radial model iteratively.
    """
    w, h = size
    jj, ii = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pts = np.stack([jj.ravel(), ii.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
    und = cv2.undistortPoints(pts, K, D, None, None, None, crit).reshape(h, w, 2)
    return np.ascontiguousarray(np.concatenate([und, np.ones((h, w, 1))], axis=-1))


@dataclass
class Walk:
    """Camera path of a walking person (or a pan, ``pan=True``).

    ``waypoints`` are ``(x, z)`` ground positions; the walker starts at the first one and
    stops ``stop`` metres along the path when given (dead ends, blocked paths).
    ``pitch_deg`` is the mean down-pitch; ``leveled`` damps pitch and roll to near zero.
    """

    waypoints: list = field(default_factory=lambda: [(0.0, 0.0), (0.0, 200.0)])
    speed: float = 1.2
    height: float = 1.4
    pitch_deg: float = 22.0
    leveled: bool = False
    pan: bool = False
    pan_amplitude_deg: float = 40.0
    pan_period: float = 14.0
    stop: float | None = None
    step_hz: float = 1.8
    yaw0_deg: float = 0.0
    terrain: list | None = None  # ``(z, y)`` ground height profile along Z, else flat

    def ground(self, z: float) -> float:
        if not self.terrain:
            return 0.0
        zz, yy = zip(*self.terrain)
        return float(np.interp(z, zz, yy))

    def __post_init__(self):
        pts = np.asarray(self.waypoints, dtype=float)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        self._pts = pts
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])

    def _at(self, s: float) -> np.ndarray:
        s = min(max(s, 0.0), self._cum[-1])
        k = int(np.searchsorted(self._cum, s, side="right") - 1)
        k = min(k, len(self._pts) - 2)
        L = self._cum[k + 1] - self._cum[k]
        a = 0.0 if L == 0 else (s - self._cum[k]) / L
        return self._pts[k] + a * (self._pts[k + 1] - self._pts[k])

    def _smooth(self, s: float) -> np.ndarray:
        return np.mean([self._at(s + d) for d in np.linspace(-1.0, 1.0, 9)], axis=0)

    def distance(self, t: float) -> float:
        """Path length walked at time ``t``: constant speed, easing to a stop at ``stop``."""
        s = self.speed * t
        if self.stop is None:
            return s
        ease = 1.5  # metres over which the walker slows down
        if s <= self.stop - ease:
            return s
        x = min((s - (self.stop - ease)) / (2 * ease), 1.0)
        return self.stop - ease + 2 * ease * (x - 0.5 * x * x)

    def pose(self, t: float, rng_phases: np.ndarray) -> tuple[np.ndarray, float, float, float]:
        """Left camera centre (world) and ``(yaw, pitch, roll)`` in radians at time ``t``.

        ``rng_phases`` holds 8 random phases in [0, 2π) (from the seed).
        """
        ph = rng_phases
        f = self.step_hz
        moving = 1.0
        if self.stop is not None:
            moving = max(0.0, min(1.0, (self.stop - self.distance(t)) / 0.8))
        amp = 0.25 if self.leveled else 1.0
        pitch0 = math.radians(2.0 if self.leveled else self.pitch_deg)
        if self.pan:
            xz = self._at(0.0) + 0.05 * np.array([math.sin(0.3 * t + ph[0]),
                                                   math.sin(0.23 * t + ph[1])])
            yaw = math.radians(self.yaw0_deg + self.pan_amplitude_deg
                               * math.sin(2 * math.pi * t / self.pan_period))
            bob = 0.01 * math.sin(0.9 * t + ph[2])
            pitch = pitch0 + math.radians(1.0) * math.sin(0.7 * t + ph[3])
            roll = math.radians(1.5) * math.sin(0.5 * t + ph[4])
            pos = np.array([xz[0], self.ground(xz[1]) + self.height + bob, xz[1]])
            return pos, yaw, pitch, roll
        s = self.distance(t)
        xz = self._smooth(s)
        ahead = self._smooth(s + 1.5) - self._smooth(s - 0.5)
        heading = math.atan2(ahead[0], ahead[1])
        w = 2 * math.pi * f
        step = moving * math.sin(w * t + ph[0])
        sway = moving * math.sin(0.5 * w * t + ph[1])
        yaw = (heading + math.radians(self.yaw0_deg)
               + math.radians(4.0 * amp) * math.sin(2 * math.pi * 0.07 * t + ph[2])
               + math.radians(2.0 * amp) * math.sin(2 * math.pi * 0.19 * t + ph[3])
               + math.radians(1.0 * amp) * sway)
        pitch = (pitch0 + math.radians(3.0 * amp) * step
                 + math.radians(4.0 * amp) * math.sin(2 * math.pi * 0.11 * t + ph[4]))
        roll = (math.radians(3.0 * amp) * sway
                + math.radians(2.0 * amp) * math.sin(2 * math.pi * 0.13 * t + ph[5]))
        lateral = 0.025 * sway
        c, sn = math.cos(heading), math.sin(heading)
        pos = np.array([xz[0] + lateral * c, self.ground(xz[1]) + self.height + 0.025 * step,
                        xz[1] - lateral * sn])
        return pos, yaw, pitch, roll
