"""Advice values built by hand for the cue tests."""

from __future__ import annotations

import numpy as np

from bvs.guide import Advice


def make_advice(free: float, heading: float = 0.0, blocked: bool | None = None,
                obstacles=(), stop_distance: float = 1.5, max_range: float = 10.0) -> Advice:
    if blocked is None:
        blocked = free < stop_distance
    return Advice(free, heading, blocked, tuple(obstacles), None, "fit", np.zeros(1),
                  np.zeros(1), free, heading, heading, 0.8, stop_distance, max_range)
