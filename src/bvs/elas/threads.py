"""numba's threading layer and ELAS's thread count.

Layer. With numba's OpenMP layer (GNU libgomp) a match on two threads ran about 2x
*slower* than on one as soon as the second core was busy (static partitions: every
parallel stage waits for its slice on the busy core; benchmarks/RESULTS-elas.md). TBB
schedules by work stealing, so the free core takes over the slices, and two threads stay
at least as fast as one under load. So :func:`choose_layer` (run when ``bvs.elas`` is
imported) selects ``tbb`` when the ``tbb`` package is installed (a dependency of the
project), loading its library from the environment's ``lib`` folder, where pip puts it
but the dynamic loader does not look. ``NUMBA_THREADING_LAYER`` set by the user wins; if
TBB cannot be loaded numba keeps its own choice (OpenMP, else workqueue).

Thread count. ``Params.threads`` (0 = automatic) is resolved by :func:`resolve`: the
usable cores of this process (CPU affinity) minus the cores the caller reserved for
other work with :func:`reserve` (e.g. the framework's other pools running in parallel),
at least 1, at most numba's ``NUMBA_NUM_THREADS``. numba's thread count is per calling
thread, so two StereoELAS instances in two pools each get their own.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import numba

__all__ = ["choose_layer", "free_cores", "limit", "reserve", "reserved", "resolve"]

_reserved = 0
_lock = threading.Lock()


def _tbb_importable() -> bool:
    try:
        from numba.np.ufunc import tbbpool  # noqa: F401
    except ImportError:
        return False
    return True


def _preload_tbb() -> bool:
    """Load libtbb from the environment's lib folder (pip's ``tbb`` wheel puts it there)."""
    import site

    bases = [sys.prefix, sys.exec_prefix, sys.base_prefix, getattr(site, "USER_BASE", None)]
    for base in dict.fromkeys(b for b in bases if b):  # pip --user puts it in ~/.local/lib
        for name in ("libtbb.so.12", "libtbb.12.dylib", "tbb12.dll"):
            lib = Path(base) / ("Library/bin" if name.endswith(".dll") else "lib") / name
            if lib.exists():
                try:
                    ctypes.CDLL(str(lib), mode=getattr(ctypes, "RTLD_GLOBAL", 0))
                except OSError:
                    continue
                return True
    return False


def choose_layer() -> str | None:
    """Make numba use TBB when it can; return the layer chosen here (None: left as is).

    ``NUMBA_THREADING_LAYER`` set by the user is kept (TBB's library is still loaded when
    that choice may use it); nothing changes once numba has started its threads (its
    layer is then fixed for the process).
    """
    chosen = os.environ.get("NUMBA_THREADING_LAYER", "").strip().lower()
    if chosen not in ("", "default", "tbb", "safe", "threadsafe", "forksafe"):
        return None
    try:
        numba.threading_layer()
        return None  # a parallel kernel has run: the layer is fixed
    except ValueError:
        pass
    ok = _tbb_importable() or (_preload_tbb() and _tbb_importable())
    if ok and not chosen:
        numba.config.THREADING_LAYER = "tbb"
        return "tbb"
    return None


def reserve(cores: int) -> None:
    """Tell ELAS that ``cores`` cores are kept busy by other work (e.g. the other pools).

    The automatic thread count (``Params.threads`` 0) is then the usable cores minus
    these. Call again to change it; 0 undoes it.
    """
    global _reserved
    if int(cores) < 0:
        raise ValueError(f"elas.threads.reserve: cores must be >= 0, got {cores}")
    with _lock:
        _reserved = int(cores)


def reserved() -> int:
    """The cores reserved with :func:`reserve`."""
    return _reserved


def free_cores() -> int:
    """Usable cores of this process (CPU affinity) minus the reserved ones, at least 1."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count() or 1
    return max(1, usable - _reserved)


def resolve(threads: int) -> int:
    """The thread count for one match: ``threads``, or :func:`free_cores` when it is 0,
    clamped to 1 .. ``NUMBA_NUM_THREADS``."""
    n = free_cores() if threads <= 0 else int(threads)
    return max(1, min(n, numba.config.NUMBA_NUM_THREADS))


@contextmanager
def limit(n: int):
    """Run the block with ``n`` numba threads in this thread, then restore the count."""
    before = numba.get_num_threads()
    if n == before:
        yield
        return
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(before)
