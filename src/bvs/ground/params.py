"""The ground detector's parameters, declared once (thesis 4.1.3-4.1.4).

:data:`PARAMETERS` is read by the ``GroundDetector`` module (its options, under the
camelCase aliases), by ``bvs eval`` (``--set ground.NAME=VALUE``, either spelling) and
by its settings. A detector registry can hold one such :class:`~bvs.parameters.ParamSet`
per detector.
"""

from __future__ import annotations

import math

from ..parameters import Param, ParamSet
from .section import DEFAULT_BLOCK_SIZE, DEFAULT_MAX_DEVIATION, DEFAULT_MIN_VALID_FRACTION

__all__ = ["PARAMETERS", "max_deviation"]

PARAMETERS = ParamSet("ground parameter", (
    Param("block_size", int, DEFAULT_BLOCK_SIZE, "block edge in pixels", alias="blockSize",
          low=2),
    Param("max_deviation", float, float(DEFAULT_MAX_DEVIATION),
          "allowed deviation of θ from π/2, radians", alias="maxDeviation", low=0.0),
    Param("max_deviation_degrees", float, 0.0,
          "the same in degrees; used instead when > 0", alias="maxDeviationDegrees",
          low=0.0),
    Param("min_valid_fraction", float, DEFAULT_MIN_VALID_FRACTION,
          "blocks with fewer valid disparities are obstacles", alias="minValidFraction",
          low=0.0, high=1.0),
))


def max_deviation(max_deviation: float = float(DEFAULT_MAX_DEVIATION),
                  max_deviation_degrees: float | None = 0.0) -> float:
    """The threshold in radians: ``max_deviation_degrees`` when set (> 0), else
    ``max_deviation``.

    Examples
    --------
    >>> round(max_deviation(0.4, 30.0), 4), max_deviation(0.4)
    (0.5236, 0.4)
    """
    if max_deviation_degrees:
        return math.radians(max_deviation_degrees)
    return float(max_deviation)
