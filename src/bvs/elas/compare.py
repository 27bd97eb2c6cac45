"""Parity figures between two disparity maps (used by the tests and benchmarks/elas.py)."""

from __future__ import annotations

import numpy as np


def parity(ours: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """Agreement figures of ``ours`` against ``ref`` (invalid: negative).

    Returns a dict with ``agree1`` and ``agree3`` (share of the pixels valid in both whose
    difference is within 1 / 3 px), ``density`` and ``density_ref`` (share of valid
    pixels, in %), and ``valid_agree`` (share of all pixels that are valid in both or
    invalid in both), all in percent.

    Examples
    --------
    >>> a = np.array([[1.0, 2.0, -10.0, 4.0]])
    >>> parity(a, np.array([[1.5, 5.0, -10.0, -10.0]]))["valid_agree"]
    75.0
    """
    va = ours >= 0
    vb = ref >= 0
    both = va & vb
    diff = np.abs(ours[both] - ref[both])
    n = max(int(both.sum()), 1)
    return {
        "agree1": 100.0 * float((diff <= 1.0).sum()) / n,
        "agree3": 100.0 * float((diff <= 3.0).sum()) / n,
        "density": 100.0 * float(va.mean()),
        "density_ref": 100.0 * float(vb.mean()),
        "valid_agree": 100.0 * float((va == vb).mean()),
        "mean_abs": float(diff.mean()) if both.any() else 0.0,
    }
