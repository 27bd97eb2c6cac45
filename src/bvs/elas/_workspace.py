"""Per-thread scratch buffers reused from call to call.

The large intermediate arrays of one match (descriptors, support rows, triangle maps,
raw disparities: ~60 bytes per pixel) are kept between calls instead of being allocated
afresh: fresh memory costs page faults, and their cost grew 2-3x whenever another
library (OpenCV SGBM) had run in between. Buffers are thread-local, so parallel
StereoELAS instances never share one; they never leave ``bvs.elas``.
"""

from __future__ import annotations

import threading

import numpy as np

_local = threading.local()


def buffer(name: str, shape: tuple[int, ...], dtype) -> np.ndarray:
    """An uninitialised array for ``name``, reused when shape and dtype match."""
    bufs = getattr(_local, "bufs", None)
    if bufs is None:
        bufs = _local.bufs = {}
    a = bufs.get(name)
    if a is None or a.shape != tuple(shape) or a.dtype != np.dtype(dtype):
        a = bufs[name] = np.empty(shape, dtype)
    return a


def release() -> None:
    """Drop this thread's buffers (e.g. after matching very large images once)."""
    _local.bufs = {}
