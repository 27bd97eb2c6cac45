"""Stereo matching with OpenCV: functional core of the StereoCV module (thesis 3.4.3).

``match(left, right, algorithm="sgbm3way", **params)`` returns the float32 left
disparity with invalid pixels = -10.
"""

from .matchers import (
    ALGORITHMS,
    CPU_ALGORITHMS,
    CUDA_ALGORITHMS,
    DEFAULTS,
    INVALID,
    Matcher,
    cuda_available,
    make_matcher,
    match,
    match_pair,
    to_gray,
)
from .pairing import receive_pair

__all__ = [
    "ALGORITHMS", "CPU_ALGORITHMS", "CUDA_ALGORITHMS", "DEFAULTS", "INVALID", "Matcher",
    "cuda_available", "make_matcher", "match", "match_pair", "receive_pair",
    "to_gray",
]
