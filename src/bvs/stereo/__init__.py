"""Stereo matching: the OpenCV matchers (functional core of the StereoCV module, thesis
3.4.3), the registry of every matcher (:mod:`.registry`, ELAS included), disparity
pictures (:mod:`.colour`) and the search-range check (:mod:`.search`).

``match(left, right, algorithm="sgbm3way", **params)`` returns the float32 left
disparity with invalid pixels = -10.
"""

from .matchers import (
    ALGORITHMS,
    CPU_ALGORITHMS,
    CUDA_ALGORITHMS,
    DEFAULTS,
    INVALID,
    PARAMETERS,
    Matcher,
    cuda_available,
    make_matcher,
    match,
    match_pair,
    to_gray,
)
from .pairing import receive_pair

__all__ = [
    "ALGORITHMS", "CPU_ALGORITHMS", "CUDA_ALGORITHMS", "DEFAULTS", "INVALID", "PARAMETERS",
    "Matcher", "cuda_available", "make_matcher", "match", "match_pair", "receive_pair",
    "registry", "to_gray",
]


def __getattr__(name: str):
    # the registry imports bvs.elas (numba) for its parameters: only when asked for
    if name == "registry":
        import importlib

        return importlib.import_module(f"{__name__}.registry")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
