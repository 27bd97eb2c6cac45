"""Block angles and the accessible section (thesis 4.1.3 eq. 4.4 and 4.1.4).

Per block, θ = arctan(∇Y / ∇X) (eq. 4.4), computed with ``atan2`` and folded to
``[0, π]``; an upright surface normal (ground) gives θ ≈ π/2. The deviation is
``|θ - π/2|``. The accessible section at threshold ``t`` (thesis: π/8) is found by
walking up every block column from the bottom block row while the deviation is
``<= t``; it is the union of those blocks.

``critical_threshold`` is, per block (and pixel), the smallest ``t`` at which it is
accessible: the running maximum of the deviation up its column. Rejected blocks
(too few valid disparities, see :func:`bvs.ground.block_gradients`) have deviation
``+inf``: they are obstacles at every threshold and hide everything above them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gradient import block_gradients, block_grid, expand_blocks

__all__ = [
    "DEFAULT_BLOCK_SIZE", "DEFAULT_MAX_DEVIATION", "DEFAULT_MIN_VALID_FRACTION", "GroundResult",
    "accessible_blocks", "accessible_section", "block_angles", "block_deviation",
    "critical_blocks", "critical_threshold", "detect",
]

DEFAULT_BLOCK_SIZE = 32
DEFAULT_MAX_DEVIATION = np.pi / 8
DEFAULT_MIN_VALID_FRACTION = 0.5


def block_angles(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Surface orientation θ per block (thesis eq. 4.4), folded to ``[0, π]``.

    ``θ = atan2(∇Y, ∇X)``, plus π where negative. ``NaN`` gradients give ``NaN``.

    Examples
    --------
    >>> block_angles(np.array([0.0, 1.0, -1.0, 0.0]), np.array([1.0, 1.0, -1.0, -1.0]))
    array([1.57079633, 0.78539816, 0.78539816, 1.57079633])
    """
    theta = np.arctan2(gy, gx)
    return np.where(theta < 0, theta + np.pi, theta)


def block_deviation(theta: np.ndarray) -> np.ndarray:
    """Deviation ``|θ - π/2|`` from an upright normal; ``NaN`` angles give ``+inf``.

    Examples
    --------
    >>> block_deviation(np.array([np.pi / 2, 0.0, np.nan]))
    array([0.        , 1.57079633,        inf])
    """
    dev = np.abs(np.asarray(theta, dtype=np.float64) - np.pi / 2)
    return np.where(np.isnan(dev), np.inf, dev)


def critical_blocks(deviation: np.ndarray) -> np.ndarray:
    """Smallest threshold at which each block is accessible: the running maximum of the
    deviation from the bottom block row upward.

    Examples
    --------
    >>> critical_blocks(np.array([[0.1], [0.5], [0.2]]))   # bottom row last
    array([[0.5],
           [0.5],
           [0.2]])
    """
    dev = np.asarray(deviation, dtype=np.float64)
    return np.maximum.accumulate(dev[::-1], axis=0)[::-1]


def accessible_blocks(deviation: np.ndarray, max_deviation: float = DEFAULT_MAX_DEVIATION
                      ) -> np.ndarray:
    """Upward search (thesis 4.1.4): per block column, the blocks reached from the bottom
    row while the deviation stays ``<= max_deviation``.

    Examples
    --------
    >>> dev = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    >>> accessible_blocks(dev, 0.4)
    array([[False,  True],
           [False,  True],
           [ True,  True]])
    """
    return critical_blocks(deviation) <= max_deviation


@dataclass(frozen=True)
class GroundResult:
    """Everything :func:`detect` computes for one disparity map.

    Block arrays have shape ``(H // B, W // B)``; block row ``i`` starts at image row
    ``row0 + i·B`` (the grid is anchored at the bottom-left corner).
    """

    shape: tuple[int, int]
    block_size: int
    row0: int
    max_deviation: float
    gx: np.ndarray
    gy: np.ndarray
    valid_fraction: np.ndarray
    theta: np.ndarray
    deviation: np.ndarray
    critical: np.ndarray
    accessible: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        """Accessible section at pixel resolution (bool, ``shape``)."""
        return expand_blocks(self.accessible, self.shape, self.block_size)

    @property
    def score(self) -> np.ndarray:
        """Critical threshold at pixel resolution (float64; ``inf`` = never accessible)."""
        return expand_blocks(self.critical, self.shape, self.block_size)

    def mask_at(self, max_deviation: float) -> np.ndarray:
        """Accessible section at another threshold, without recomputing."""
        return expand_blocks(self.critical <= max_deviation, self.shape, self.block_size)


def detect(disparity: np.ndarray, block_size: int = DEFAULT_BLOCK_SIZE,
           max_deviation: float = DEFAULT_MAX_DEVIATION,
           min_valid_fraction: float = DEFAULT_MIN_VALID_FRACTION) -> GroundResult:
    """Run the thesis' ground detection on one disparity map (sections 4.1.3–4.1.4).

    Parameters
    ----------
    disparity : ndarray, shape (H, W)
        Disparity in pixels; ``< 0`` or non-finite = invalid.
    block_size : int
        Block edge in pixels (thesis: 32).
    max_deviation : float
        Allowed deviation of θ from π/2 in radians (thesis: π/8).
    min_valid_fraction : float
        Blocks with fewer valid pixels are obstacles (precision over recall, thesis 4.3).

    Returns
    -------
    GroundResult

    Examples
    --------
    >>> y = np.mgrid[0:96, 0:128][0].astype(np.float32)
    >>> d = 0.2 * y                       # ground plane seen by a level camera
    >>> d[:, 64:] = 30.0                  # a fronto-parallel wall on the right half
    >>> r = detect(d, 32)
    >>> r.accessible.astype(int)
    array([[1, 1, 0, 0],
           [1, 1, 0, 0],
           [1, 1, 0, 0]])
    """
    d = np.asarray(disparity)
    gx, gy, frac = block_gradients(d, block_size, min_valid_fraction)
    theta = block_angles(gx, gy)
    dev = block_deviation(theta)
    crit = critical_blocks(dev)
    row0, _, _ = block_grid(d.shape, block_size)
    return GroundResult(shape=(int(d.shape[0]), int(d.shape[1])), block_size=int(block_size),
                        row0=row0, max_deviation=float(max_deviation), gx=gx, gy=gy,
                        valid_fraction=frac, theta=theta, deviation=dev, critical=crit,
                        accessible=crit <= max_deviation)


def accessible_section(disparity: np.ndarray, max_deviation: float = DEFAULT_MAX_DEVIATION,
                       block_size: int = DEFAULT_BLOCK_SIZE,
                       min_valid_fraction: float = DEFAULT_MIN_VALID_FRACTION) -> np.ndarray:
    """Boolean accessible-section mask at image size (thesis 4.1.4); see :func:`detect`.

    Examples
    --------
    >>> d = np.tile(np.arange(64, dtype=np.float32)[:, None] * 0.3, (1, 64))
    >>> bool(accessible_section(d, block_size=32).all())
    True
    """
    return detect(disparity, block_size, max_deviation, min_valid_fraction).mask


def critical_threshold(disparity: np.ndarray, block_size: int = DEFAULT_BLOCK_SIZE,
                       min_valid_fraction: float = DEFAULT_MIN_VALID_FRACTION) -> np.ndarray:
    """Per pixel, the smallest threshold ``t`` at which it is in the accessible section.

    ``accessible_section(d, t) == (critical_threshold(d) <= t)`` for every ``t``. Values
    lie in ``[0, π/2]``, or ``+inf`` behind a rejected block. This is the score of the
    ROC/PR evaluation (thesis 4.3).
    """
    return detect(disparity, block_size, 0.0, min_valid_fraction).score
