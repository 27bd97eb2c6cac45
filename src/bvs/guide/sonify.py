"""Sonification of the advice: where to go is where the sound is, how far is how fast.

Default mapping (all configurable through :class:`SonifyMapping`; Hu et al. 2020 found no
single mapping that suited every user):

* **direction**: ``spatial = "pan"`` (default) - equal-power stereo pan of the heading,
  ``p = heading / max_heading_deg`` clipped to ``[-1, 1]``, gains ``L = cos((p + 1)·π/4)``,
  ``R = sin((p + 1)·π/4)``; or ``"binaural"`` - the sound placed at the heading's azimuth
  ``θ`` for headphones by an interaural time difference (Woodworth's spherical head,
  ``ITD = a/c·(θ + sin θ)``, ``a`` = 8.75 cm, ``c`` = 343 m/s: at most 0.66 ms) and a level
  difference of ``BINAURAL_ILD_DB``·|sin θ| at the far ear (a simple model, not a measured
  HRTF);
* **free distance**: ``distance_cue = "pulse"`` - a ``tone_hz`` tone pulsed at a rate from
  ``pulse_near_hz`` (at the stop distance) to ``pulse_far_hz`` (at ``max_range``), or
  ``"pitch"`` - a continuous tone from ``pitch_near_hz`` to ``pitch_far_hz``; both are
  geometric in the distance, ``x = near·(far/near)^q``, ``q = log(D/D_stop)/log(D_max/D_stop)``;
* **stop** (``advice.blocked``): a distinct alarm on both ears, two tones
  (``stop_hz``) alternating ``stop_rate_hz`` times a second, with a third harmonic so that
  its timbre differs from the guidance tone.

The renderer is a pure function of the advice, the mapping and the oscillator phases
(returned for the next chunk, so that consecutive chunks join without clicks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .advice import Advice

__all__ = ["DISTANCE_CUES", "SPATIAL", "SonifyMapping", "SonifyPhase", "distance_value",
           "interaural_delay_s", "pan_gains", "render"]

DISTANCE_CUES = ("pulse", "pitch")
SPATIAL = ("pan", "binaural")
HEAD_RADIUS_M = 0.0875
SPEED_OF_SOUND = 343.0
BINAURAL_ILD_DB = 10.0


@dataclass(frozen=True)
class SonifyMapping:
    """How the advice becomes sound (frequencies in Hz, angles in degrees)."""

    distance_cue: str = "pulse"
    max_heading_deg: float = 45.0
    tone_hz: float = 660.0
    pulse_near_hz: float = 8.0
    pulse_far_hz: float = 1.0
    pulse_duty: float = 0.35
    pitch_near_hz: float = 1200.0
    pitch_far_hz: float = 300.0
    stop_hz: tuple[float, float] = (1500.0, 1000.0)
    stop_rate_hz: float = 6.0
    volume: float = 0.5
    stop_volume: float = 0.8
    spatial: str = "pan"

    def __post_init__(self) -> None:
        if self.distance_cue not in DISTANCE_CUES:
            raise ValueError(f"sonify: distance_cue must be one of {', '.join(DISTANCE_CUES)}, "
                             f"got {self.distance_cue!r}")
        if self.spatial not in SPATIAL:
            raise ValueError(f"sonify: spatial must be one of {', '.join(SPATIAL)}, "
                             f"got {self.spatial!r}")


@dataclass(frozen=True)
class SonifyPhase:
    """Oscillator phases carried from one chunk to the next (cycles, in [0, 1))."""

    tone: float = 0.0
    pulse: float = 0.0


def pan_gains(heading_deg: float, max_heading_deg: float = 45.0) -> tuple[float, float]:
    """Equal-power gains ``(left, right)`` of a heading.

    Examples
    --------
    >>> [round(g, 3) for g in pan_gains(0.0)], [round(g, 3) for g in pan_gains(45.0)]
    ([0.707, 0.707], [0.0, 1.0])
    """
    p = max(-1.0, min(1.0, heading_deg / max_heading_deg))
    a = (p + 1.0) * math.pi / 4.0
    return math.cos(a), math.sin(a)


def interaural_delay_s(azimuth_deg: float) -> float:
    """Woodworth's interaural time difference of a source at ``azimuth_deg`` (right > 0).

    Examples
    --------
    >>> round(interaural_delay_s(90.0) * 1e3, 3), interaural_delay_s(0.0)
    (0.656, 0.0)
    """
    a = math.radians(max(-90.0, min(90.0, azimuth_deg)))
    return HEAD_RADIUS_M / SPEED_OF_SOUND * (a + math.sin(a))


def distance_value(distance_m: float, near_m: float, far_m: float, near_value: float,
                   far_value: float) -> float:
    """Geometric map of a distance onto ``[near_value, far_value]``.

    Examples
    --------
    >>> distance_value(1.5, 1.5, 10.0, 8.0, 1.0), distance_value(10.0, 1.5, 10.0, 8.0, 1.0)
    (8.0, 1.0)
    """
    near_m = max(near_m, 0.1)
    far_m = max(far_m, near_m * 1.01)
    d = min(max(distance_m, near_m), far_m)
    q = math.log(d / near_m) / math.log(far_m / near_m)
    return near_value * (far_value / near_value) ** q


def render(advice: Advice, n_samples: int, sample_rate: int = 44100,
           mapping: SonifyMapping = SonifyMapping(),
           phase: SonifyPhase = SonifyPhase()) -> tuple[np.ndarray, SonifyPhase]:
    """``n_samples`` of stereo sound (float32, ``(n, 2)``) for one advice, and the new phases.

    Examples
    --------
    >>> from bvs.guide import Advice
    >>> a = Advice(5.0, 30.0, False, (), None, "fit", np.zeros(1), np.zeros(1))
    >>> audio, ph = render(a, 4410)
    >>> audio.shape, bool((audio[:, 1] ** 2).sum() > (audio[:, 0] ** 2).sum())
    ((4410, 2), True)
    """
    t = np.arange(n_samples) / float(sample_rate)
    if advice.blocked:
        rate = mapping.stop_rate_hz
        p = phase.pulse + rate * t
        f = np.where((p % 1.0) < 0.5, mapping.stop_hz[0], mapping.stop_hz[1])
        cyc = phase.tone + np.cumsum(f) / sample_rate
        w = np.sin(2 * np.pi * cyc) + np.sin(6 * np.pi * cyc) / 3.0
        mono = (mapping.stop_volume * 0.75 * w).astype(np.float32)
        audio = np.stack([mono, mono], 1)
        new = SonifyPhase(float(cyc[-1] % 1.0) if n_samples else phase.tone,
                          float((phase.pulse + rate * n_samples / sample_rate) % 1.0))
        return audio, new
    near, far = advice.stop_distance, advice.max_range
    if mapping.distance_cue == "pitch":
        freq = distance_value(advice.free_distance_m, near, far, mapping.pitch_near_hz,
                              mapping.pitch_far_hz)
        rate = 0.0
    else:
        freq = mapping.tone_hz
        rate = distance_value(advice.free_distance_m, near, far, mapping.pulse_near_hz,
                              mapping.pulse_far_hz)

    def signal(tt):
        if rate == 0.0:
            env = np.ones(len(tt))
        else:
            p = (phase.pulse + rate * tt) % 1.0
            ramp = min(0.25 * mapping.pulse_duty, 0.004 * rate)   # 4 ms edges: no clicks
            env = np.clip(np.minimum(p, mapping.pulse_duty - p) / max(ramp, 1e-9), 0.0, 1.0)
        return mapping.volume * env * np.sin(2 * np.pi * (phase.tone + freq * tt))

    if mapping.spatial == "binaural":
        itd = interaural_delay_s(advice.heading_deg)
        far_gain = 10.0 ** (-BINAURAL_ILD_DB * abs(math.sin(math.radians(
            max(-90.0, min(90.0, advice.heading_deg))))) / 20.0)
        near_ear, far_ear = signal(t), far_gain * signal(t - abs(itd))
        left, right = (far_ear, near_ear) if itd > 0 else (near_ear, far_ear)
        audio = np.stack([left, right], 1).astype(np.float32)
    else:
        mono = signal(t)
        gl, gr = pan_gains(advice.heading_deg, mapping.max_heading_deg)
        audio = np.stack([gl * mono, gr * mono], 1).astype(np.float32)
    new = SonifyPhase(float((phase.tone + freq * n_samples / sample_rate) % 1.0),
                      float((phase.pulse + rate * n_samples / sample_rate) % 1.0))
    return audio, new
