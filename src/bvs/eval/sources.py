"""Disparity sources of ``bvs eval --stereo``: every matcher of the stereo registry
(:mod:`bvs.stereo.registry`, ELAS with its default preset, the thesis settings) and the
dataset's own maps, ``precomputed`` (``meta/disparities``) and ``gt``
(``meta/gt_disparity``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dataset import Dataset, DatasetError
from ..stereo import registry

__all__ = ["DATASET_SOURCES", "SOURCES", "disparity_for", "sources"]

#: Sources read from the dataset instead of computed.
DATASET_SOURCES = ("precomputed", "gt")


def sources() -> tuple[str, ...]:
    """Every ``--stereo`` value: the registry's matchers, then the dataset's maps."""
    return (*registry.names(), *DATASET_SOURCES)


#: The sources at import time (:func:`sources` sees matchers registered later too).
SOURCES = sources()


def disparity_for(ds: Dataset, video: str, frame: int, stereo: str,
                  params: dict[str, Any] | None = None) -> np.ndarray:
    """The disparity map of one frame from the chosen source (float32, invalid < 0).

    ``params`` are typed parameters of the matcher (see its registry entry).
    """
    params = dict(params or {})
    if stereo == "gt":
        return ds.gt_disparity(video, frame)
    if stereo == "precomputed":
        return ds.disparity(video, frame)
    if stereo in registry.names():
        left = ds.left(video, frame, grey=True)
        right = ds.right(video, frame, grey=True)
        return registry.get(stereo).match(left, right, **params)
    raise DatasetError(f"unknown --stereo {stereo!r}; one of {', '.join(sources())}")
