"""Whether the compiled ELAS kernels are ready: numba's on-disk cache (``cache=True``).

The first call in a fresh install compiles every kernel (about 25 s on 2 cores); the
tools print one line then (:data:`COMPILE_MESSAGE`) instead of a silent wait.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numba

__all__ = ["COMPILE_MESSAGE", "compile_pending", "kernels"]

COMPILE_MESSAGE = "compiling ELAS kernels, once (about 25 s on 2 cores)..."

_STAGES = ("descriptor", "support", "triangulation", "grid", "dense", "postprocess")


def kernels() -> list[numba.core.dispatcher.Dispatcher]:
    """The numba dispatchers of the ELAS stages that numba caches on disk (helpers
    with ``inline="always"`` are compiled into their callers, not cached alone)."""
    import numba  # here: importing this module (for COMPILE_MESSAGE) loads no numba

    found = []
    for stage in _STAGES:
        mod = importlib.import_module(f"{__package__}.{stage}")
        found += [v for v in vars(mod).values()
                  if isinstance(v, numba.core.dispatcher.Dispatcher)
                  and v.targetoptions.get("inline", "never") != "always"]
    return found


def _on_disk(dispatcher) -> bool:
    """True when numba's cache index of ``dispatcher`` exists and matches its source."""
    try:
        index = dispatcher._cache._cache_file._load_index()  # {} when absent or stale
    except Exception:  # noqa: BLE001 - numba internals: treat as not cached
        return False
    return bool(index)


def compile_pending() -> bool:
    """True when a match in this process will first compile for seconds (cold cache).

    A kernel is ready when this process already compiled it, or numba's cache index
    holds it for its current source (a private numba API; unreadable counts as not
    cached). The cache counts as cold when fewer than half of the kernels are ready: a
    fresh install has none, while one match caches all but the few that other settings
    use (the median filter of MIDDLEBURY, say), which compile in about a second.
    """
    ks = kernels()
    ready = sum(1 for k in ks if k.signatures or _on_disk(k))
    return 2 * ready < len(ks)
