"""How big and how long a ``bvs sim`` render will be, said before it starts.

The figures come from ``benchmarks/RESULTS-sim.md`` (2-core machine, numba JIT cache
warm): a stereo frame at 1028x768 renders in about 0.14 s with one ray per pixel and
0.56 s with the default 2x2 supersampling (the cost grows with the rays per pixel, about
``0.14 s · n²``), raw renders take 1.4 times as long, and the written dataset holds about
1.3 bytes per pixel and frame (left, right and ground-truth PNGs of noisy images, labels
every 5th frame; the 180-frame 514x384 sample is 47 MB).
"""

from __future__ import annotations

from dataclasses import dataclass

from .camera import BASE_SIZE

__all__ = ["BIG_RENDER_FRAMES", "Estimate", "estimate"]

#: Renders of at least this many stereo frames are announced with :func:`estimate`.
BIG_RENDER_FRAMES = 1000

_SECONDS_PER_MEGAPIXEL_RAY = 0.14 / (BASE_SIZE[0] * BASE_SIZE[1] / 1e6)
_RAW_FACTOR = 1.4
_BYTES_PER_PIXEL = 1.3


@dataclass(frozen=True)
class Estimate:
    """A render's size: ``frames`` stereo frames of ``width`` x ``height``, about
    ``bytes`` on disk and ``seconds`` of rendering."""

    frames: int
    width: int
    height: int
    bytes: float
    seconds: float

    def text(self) -> str:
        """``1800 stereo frames at 1028x768: about 1.8 GB and 17 min``"""
        return (f"{self.frames} stereo frames at {self.width}x{self.height}: about "
                f"{_size(self.bytes)} and {_duration(self.seconds)}")


def estimate(frames: int, scale: float = 1.0, supersample: int = 2,
             raw: bool = False) -> Estimate:
    """Disk size and rendering time of ``frames`` stereo frames (rough, see module doc).

    Examples
    --------
    >>> e = estimate(1800)
    >>> e.width, e.height, round(e.bytes / 1e9, 1), round(e.seconds / 60)
    (1028, 768, 1.8, 17)
    >>> estimate(1800).text()
    '1800 stereo frames at 1028x768: about 1.8 GB and 17 min'
    """
    w, h = int(round(BASE_SIZE[0] * scale)), int(round(BASE_SIZE[1] * scale))
    megapixels = w * h / 1e6
    per_frame = _SECONDS_PER_MEGAPIXEL_RAY * megapixels * max(1, int(supersample)) ** 2
    if raw:
        per_frame *= _RAW_FACTOR
    return Estimate(int(frames), w, h, frames * w * h * _BYTES_PER_PIXEL,
                    frames * per_frame)


def _size(n: float) -> str:
    for unit, f in (("GB", 1e9), ("MB", 1e6)):
        if n >= f:
            return f"{n / f:.1f} {unit}"
    return f"{n / 1e3:.0f} kB"


def _duration(s: float) -> str:
    if s >= 3600:
        return f"{s / 3600:.1f} h"
    if s >= 60:
        return f"{s / 60:.0f} min"
    return f"{s:.0f} s"
