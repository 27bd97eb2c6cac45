"""The thesis detector (chapter 4.1.3-4.1.4) as the registry entry ``thesis``.

Its score is the critical threshold per block (:func:`bvs.ground.critical_threshold`):
the smallest allowed deviation of the block angle from π/2 at which the block is
reached by the upward search. Operating threshold: ``max_deviation`` (π/8), or
``max_deviation_degrees`` when > 0. Parameters: :data:`bvs.ground.PARAMETERS`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .params import PARAMETERS, max_deviation
from .registry import BlockScore, Detector, Output, register
from .section import detect

__all__ = ["THESIS"]


def _threshold(p: dict[str, Any]) -> float:
    return max_deviation(p["max_deviation"], p["max_deviation_degrees"])


def _score(disparity: np.ndarray, p: dict[str, Any], *, image=None, camera=None,
           state=None) -> Output:
    r = detect(disparity, p["block_size"], _threshold(p), p["min_valid_fraction"])
    return Output(blocks=BlockScore(r.critical, r.block_size, r.shape), extra=r)


THESIS = register(Detector(
    "thesis", PARAMETERS, _score, "max_deviation",
    summary="block gradients, angle to the upright normal, upward search from the bottom "
    "(thesis 4.1; the reference)",
    reference="Köster 2013, sections 4.1.3-4.1.4", threshold_of=_threshold))
