"""Camera response: gain changes, left/right gain mismatch, vignetting and sensor noise.

Grey value ``g = clip(round(255 · gain(t) · c · V(r) · L + n), 0, 255)`` where ``L`` is the
rendered brightness (0..1), ``c = 0.95`` the exposure scale, ``V(r) = 1 - k r²`` the
vignetting with ``r`` the distance to the image centre relative to the half diagonal,
and ``n ~ N(0, σ² + q·255·L)`` read plus shot noise. ``gain(t)`` varies slowly (auto
exposure), and the right camera's gain differs by a few percent (a mismatch that itself
drifts), as with two real cameras whose gains are only nominally synchronised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Photometric:
    """Parameters of the camera response; ``Photometric.off()`` gives an ideal camera."""

    gain_amplitude: float = 0.12
    gain_period: float = 9.0
    mismatch: float = 0.04
    offset_right: float = 2.0
    vignetting: float = 0.22
    read_noise: float = 1.2
    shot_noise: float = 0.01
    exposure: float = 0.95

    @classmethod
    def off(cls) -> Photometric:
        return cls(0.0, 9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.95)

    def gains(self, t: float, phase: float) -> tuple[float, float, float]:
        """``(gain_left, gain_right, offset_right)`` at time ``t`` seconds."""
        g = 1.0 + self.gain_amplitude * (
            0.7 * math.sin(2 * math.pi * t / self.gain_period + phase)
            + 0.3 * math.sin(2 * math.pi * t / (0.37 * self.gain_period) + 2.1 * phase))
        m = 1.0 + self.mismatch * (1.0 + 0.3 * math.sin(2 * math.pi * t / 23.0 + phase))
        return g, g * m, self.offset_right


def vignette(size: tuple[int, int], k: float) -> np.ndarray:
    """``V = 1 - k r²`` with ``r`` relative to the half diagonal; float32 ``(h, w)``."""
    w, h = size
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((x - (w - 1) / 2) ** 2 + (y - (h - 1) / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    return (1.0 - k * r2).astype(np.float32)


def expose(radiance: np.ndarray, gain: float, offset: float, params: Photometric,
           rng: np.random.Generator | None, vig: np.ndarray | None = None) -> np.ndarray:
    """Turn rendered brightness (0..1) into an 8-bit grey image (see module docstring)."""
    v = radiance.astype(np.float32) * np.float32(255.0 * params.exposure * gain)
    if vig is not None and params.vignetting:
        v *= vig
    v += np.float32(offset)
    if rng is not None and (params.read_noise or params.shot_noise):
        sigma = np.sqrt(params.read_noise ** 2 + params.shot_noise * np.maximum(v, 0.0))
        v += sigma * rng.standard_normal(v.shape, dtype=np.float32)
    return np.clip(np.rint(v), 0, 255).astype(np.uint8)
