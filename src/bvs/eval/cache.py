"""The per-frame cache of ``bvs eval`` (``OUT/cache/KEY/VIDEO/frame_%05d.npz``).

The cache is an optimisation, never a source of errors:

- an entry that cannot be read (empty, truncated, not an ``.npz``, missing or malformed
  arrays) is a miss: it is deleted, with a warning, and the frame is recomputed;
- an entry is written to a temporary file in the same folder and renamed over the entry
  (``os.replace``), so a crash never leaves a half-written entry under the entry's name;
- temporary files left by a crashed run (their process is gone, or they are older than
  :data:`STALE_SECONDS`) are removed by :func:`clean_stale`;
- a cache that cannot be written (read-only folder, full disk) is warned once and skipped.
"""

from __future__ import annotations

import logging
import os
import time
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["STALE_SECONDS", "TMP_MARK", "clean_stale", "entry_path", "load_entry",
           "save_entry", "temp_path"]

log = logging.getLogger("bvs.eval")

#: Part of every temporary file name: ``frame_00030.npz.<pid>.tmp.npz``.
TMP_MARK = ".tmp"
#: A temporary file this old is stale even if a process of its pid is alive (pid reuse).
STALE_SECONDS = 3600.0

_ARRAYS = ("stamp", "metrics", "shape", "critical", "positives", "pixels")
#: Arrays of other detectors (bvs.eval.detectors): block edge, packed fixed prediction.
_OPTIONAL = ("block", "fixed")
_warned_unwritable: set[str] = set()


def entry_path(cache_dir: str | os.PathLike, video: str, frame: int) -> Path:
    """``cache_dir/VIDEO/frame_%05d.npz``"""
    return Path(cache_dir, video, f"frame_{int(frame):05d}.npz")


def temp_path(path: Path, pid: int | None = None) -> Path:
    """The temporary name an entry is written under before the rename."""
    return path.with_name(f"{path.name}.{os.getpid() if pid is None else pid}{TMP_MARK}.npz")


def _discard(path: Path, why: str) -> None:
    log.warning("eval cache: %s is unreadable (%s); deleted, recomputing the frame", path, why)
    try:
        path.unlink()
    except FileNotFoundError:
        pass
    except OSError as exc:
        log.warning("eval cache: cannot delete %s: %s", path, exc)


def load_entry(path: str | os.PathLike, stamp: str, n_metrics: int
               ) -> dict[str, np.ndarray] | None:
    """The arrays of a cache entry, or None for a miss.

    A missing entry or one made from other inputs (``stamp`` differs) is a plain miss; an
    unreadable or malformed entry is deleted first (see the module docstring).

    Parameters
    ----------
    path : path
        The entry (:func:`entry_path`).
    stamp : str
        Fingerprint of the code and input files the entry must have been made from.
    n_metrics : int
        Expected length of the ``metrics`` array.

    Returns
    -------
    dict or None
        ``metrics`` (float64), ``shape`` (2 ints), ``critical``, ``positives``,
        ``pixels`` (2-D arrays of one shape).
    """
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in _ARRAYS if k not in z.files]
            if missing:
                raise ValueError(f"no {', '.join(missing)}")
            if str(z["stamp"]) != stamp:
                return None
            out = {k: np.asarray(z[k]) for k in _ARRAYS[1:]}
            out.update({k: np.asarray(z[k]) for k in _OPTIONAL if k in z.files})
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        _discard(path, f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__)
        return None
    problem = _malformed(out, n_metrics)
    if problem:
        _discard(path, problem)
        return None
    return out


def _malformed(arrays: dict[str, np.ndarray], n_metrics: int) -> str | None:
    m, shape = arrays["metrics"], arrays["shape"]
    if m.shape != (n_metrics,) or not np.issubdtype(m.dtype, np.floating):
        return f"metrics has shape {m.shape} and dtype {m.dtype}"
    if shape.shape != (2,) or not np.issubdtype(shape.dtype, np.integer) or (shape < 1).any():
        return f"bad image shape {shape.tolist()}"
    blocks = arrays["critical"].shape
    if len(blocks) != 2 or any(arrays[k].shape != blocks for k in ("positives", "pixels")):
        return "block arrays of different shapes"
    if not all(np.issubdtype(arrays[k].dtype, np.number)
               for k in ("critical", "positives", "pixels")):
        return "non-numeric block arrays"
    return None


def save_entry(path: str | os.PathLike, stamp: str, **arrays: np.ndarray) -> bool:
    """Write a cache entry atomically (temporary file + rename).

    Returns False (after one warning per folder) when the cache cannot be written; the
    evaluation goes on without it.
    """
    path = Path(path)
    tmp = temp_path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            np.savez(f, stamp=np.array(stamp), **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        return True
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        folder = str(path.parent.parent)
        if folder not in _warned_unwritable:
            _warned_unwritable.add(folder)
            log.warning("eval cache: cannot write %s (%s); going on without the cache", path,
                        exc)
        return False


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True         # exists, but another user's
    return True


def clean_stale(cache_root: str | os.PathLike, now: float | None = None) -> int:
    """Remove temporary files under ``cache_root`` left by crashed runs.

    A temporary file is stale when the process named in it is gone, or when it is older
    than :data:`STALE_SECONDS`. Returns the number of files removed.
    """
    root = Path(cache_root)
    if not root.is_dir():
        return 0
    now = time.time() if now is None else now
    removed = 0
    for tmp in root.rglob(f"*{TMP_MARK}*"):
        parts = tmp.name.split(".")
        pid = int(parts[-3]) if len(parts) >= 3 and parts[-3].isdigit() else None
        try:
            old = now - tmp.stat().st_mtime > STALE_SECONDS
            if old or pid is None or not _pid_alive(pid):
                tmp.unlink()
                removed += 1
        except OSError:
            continue
    if removed:
        log.info("eval cache: removed %d stale temporary file(s) under %s", removed, root)
    return removed
