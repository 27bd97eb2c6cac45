"""Disparity sources of ``bvs eval --stereo``: elas, sgbm, precomputed, gt."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dataset import Dataset, DatasetError

__all__ = ["SOURCES", "disparity_for"]

SOURCES = ("elas", "sgbm", "precomputed", "gt")


def _elas(left: np.ndarray, right: np.ndarray, params: dict[str, Any]) -> np.ndarray:
    from .. import elas  # lazy: numba compile only when asked for

    d1, _ = elas.match(left, right, elas.Params.thesis(), **params)
    return d1


def _sgbm(left: np.ndarray, right: np.ndarray, params: dict[str, Any]) -> np.ndarray:
    from .. import stereo

    return stereo.match(left, right, algorithm="sgbm3way", **params)


def disparity_for(ds: Dataset, video: str, frame: int, stereo: str,
                  params: dict[str, Any] | None = None) -> np.ndarray:
    """The disparity map of one frame from the chosen source (float32, invalid < 0)."""
    params = dict(params or {})
    if stereo == "gt":
        return ds.gt_disparity(video, frame)
    if stereo == "precomputed":
        return ds.disparity(video, frame)
    if stereo in ("elas", "sgbm"):
        left = ds.left(video, frame, grey=True)
        right = ds.right(video, frame, grey=True)
        return _elas(left, right, params) if stereo == "elas" else _sgbm(left, right, params)
    raise DatasetError(f"unknown --stereo {stereo!r}; one of {', '.join(SOURCES)}")
