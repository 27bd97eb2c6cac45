"""Ground-truth accessible section (thesis 4.1.4 and 4.2.2).

A pixel is *walkable* when its ray hits

* a ground surface (a ground quad or the top of a platform or step) whose slope is
  below the scene's ``max_slope_deg`` (20 degrees by default), or
* any face of a curb or step no higher than the scene's ``step_limit`` (0.15 m by
  default); higher curbs and steps are obstacles.

Sky, walls, poles, cars, hedges, bars and other obstacles are not walkable.

The *accessible section* is the set of walkable pixels reachable from the bottom image
border through walkable pixels of the same column: in every column, the run of
walkable pixels that starts at the bottom row. It is the directly accessible section of
the thesis: connected to the bottom border, nothing in between, no "peeking around
corners". Ground seen beyond an obstacle (behind a pole, between ladder beams) is
therefore not part of it.
"""

from __future__ import annotations

import numpy as np


def accessible_section(walkable: np.ndarray) -> np.ndarray:
    """Per column, the walkable run that touches the bottom row; boolean ``(h, w)``.

    Examples
    --------
    >>> w = np.array([[1, 1, 0], [0, 1, 1], [1, 1, 0]], bool)
    >>> accessible_section(w).astype(int).tolist()
    [[0, 1, 0], [0, 1, 0], [1, 1, 0]]
    """
    w = np.asarray(walkable, dtype=bool)
    # cumulative AND from the bottom row upwards
    return np.logical_and.accumulate(w[::-1], axis=0)[::-1]
