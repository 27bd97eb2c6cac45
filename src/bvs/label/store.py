"""Saving a label (mask PNG + polygons JSON) as one unit, with a version for edit conflicts.

A label of frame ``frame_NNNNN`` is two files side by side,
``meta/section/VIDEO/frame_NNNNN.png`` (the mask every reader uses) and
``frame_NNNNN.json`` (the polygons it was made from). A crash must never leave them out of
step, and two editors of the same frame must not overwrite each other unknowingly.

**Atomic pair.** The JSON is the commit record: it names the mask it belongs to by the
SHA-256 of the PNG file (``mask_sha256``) and of its pixels (``pixels_sha256``). A save

1. writes the new JSON and PNG to temporary files in the same folder and fsyncs them,
2. renames the JSON into place and fsyncs the folder: **the commit point**,
3. renames the PNG into place and fsyncs the folder.

A crash before 2 leaves the old pair (and a stale temporary file, removed by
:func:`clean_temporaries`). A crash between 2 and 3 leaves the new JSON with the old (or
no) PNG: the digests no longer match, which :func:`check` detects, and :func:`heal`
finishes the save by rendering the mask again from the committed polygons with
:func:`bvs.label.mask.label_mask` (deterministic, so it is the mask the save would have
written). Because the folder is fsynced between the renames, a power loss cannot make the
second rename durable without the first. A PNG without a JSON (made by another tool), a
JSON without digests (format version 1) and a PNG newer than its JSON (edited by another
tool after the save; an interrupted save leaves the older mask) are taken as they are.

**Permissions.** A replaced file keeps its mode (and, where allowed, its owner); a new file
gets ``0666 & ~umask`` like any file the user creates (``mkstemp`` alone would give 0600).

**Versions.** :func:`version` is a digest of both files' bytes ("0" when there is no
label). A writer passes the version it loaded; :func:`save` compares it with the current
one under an exclusive ``flock`` on the folder (which serialises writers across threads and
processes) and raises :class:`StaleLabel` when someone else saved in between.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import logging
import os
import stat
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..errors import BVSError

try:
    import fcntl
except ImportError:                                # not POSIX: threads still serialise
    fcntl = None  # type: ignore[assignment]

log = logging.getLogger("bvs.label")

#: Version of a frame that has no label files.
NO_LABEL = "0"
FORMAT = 2
_TMP_SUFFIX = ".tmp"
#: Temporary files older than this are stale (a save takes milliseconds).
STALE_AFTER_S = 60.0


class StaleLabel(BVSError):
    """The label changed since the writer loaded it (HTTP 409: reload)."""

    def __init__(self, path: Path, expected: str, current: str):
        super().__init__(f"{path}: changed since you loaded it (version {expected}, now "
                         f"{current}); reload the frame to see the other edit")
        self.expected = expected
        self.current = current


class ForeignMask(BVSError):
    """A mask without polygons JSON exists and ``overwrite`` was not given (HTTP 409)."""


def _read(path: Path) -> bytes | None:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return None


def _digest(*parts: bytes | None) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(b"-" if p is None else b"+%d:" % len(p) + p)
    return h.hexdigest()


def version(png: Path, doc: Path) -> str:
    """The version of a label: digest of both files (``NO_LABEL`` when neither exists)."""
    a, b = _read(png), _read(doc)
    if a is None and b is None:
        return NO_LABEL
    return _digest(a, b)[:16]


def _umask() -> int:
    # os.umask() can only be read by setting it, which races with other threads.
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022


def _temp(target: Path, data: bytes) -> Path:
    """Write ``data`` to a fsynced temporary file beside ``target`` with target's mode."""
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=_TMP_SUFFIX,
                               dir=target.parent)
    try:
        try:
            st = target.stat()
            mode, owner = stat.S_IMODE(st.st_mode), (st.st_uid, st.st_gid)
        except FileNotFoundError:
            mode, owner = 0o666 & ~_umask(), None
        os.fchmod(fd, mode)
        if owner is not None and owner != (os.getuid(), os.getgid()):
            with contextlib.suppress(OSError):      # only root may give files away
                os.fchown(fd, *owner)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(tmp)


def _fsync_dir(fd: int | None) -> None:
    if fd is not None:
        with contextlib.suppress(OSError):         # some file systems refuse; best effort
            os.fsync(fd)


@contextlib.contextmanager
def locked(folder: Path) -> Iterator[int | None]:
    """Hold an exclusive lock on ``folder`` (created if missing); yields its fd."""
    folder.mkdir(parents=True, exist_ok=True)
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        yield None
        return
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield fd
    finally:
        os.close(fd)                                 # releases the flock


def encode_mask(mask: np.ndarray, where: Path) -> bytes:
    ok, png = cv2.imencode(".png", np.ascontiguousarray(mask, dtype=np.uint8))
    if not ok:
        raise BVSError(f"{where}: PNG encoding failed")
    return png.tobytes()


def pixels_digest(mask: np.ndarray) -> str:
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    return _digest(str(m.shape).encode(), m.tobytes())


def read_doc(doc: Path) -> dict[str, Any] | None:
    """The polygons JSON as a dict, or None when missing or unreadable."""
    try:
        data = json.loads(doc.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def check(png: Path, doc: Path) -> bool:
    """True when the pair is in step (or is not ours to judge: foreign mask, format 1)."""
    d = read_doc(doc)
    if d is None or "mask_sha256" not in d:
        return True
    data = _read(png)
    if data is None:
        return False
    if hashlib.sha256(data).hexdigest() == d["mask_sha256"]:
        return True
    # Same pixels re-encoded by another tool still count as in step.
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is not None and pixels_digest(img) == d.get("pixels_sha256"):
        return True
    # An interrupted save leaves the mask of an earlier save, older than the committed JSON;
    # a mask newer than its JSON was edited by someone else afterwards: not ours to undo.
    try:
        return png.stat().st_mtime_ns > doc.stat().st_mtime_ns
    except OSError:
        return False


def _render(d: dict[str, Any]) -> np.ndarray:
    from .mask import label_mask
    return label_mask((int(d["height"]), int(d["width"])), d["polygons"])


def heal(png: Path, doc: Path) -> bool:
    """Finish a save a crash interrupted: re-render the PNG from the committed JSON.

    Returns True when something was repaired. Call it with the folder locked
    (:func:`save` and :func:`heal_folder` do).
    """
    if check(png, doc):
        return False
    d = read_doc(doc)
    assert d is not None
    try:
        mask = _render(d)
    except (BVSError, KeyError, TypeError, ValueError) as exc:
        raise BVSError(f"{doc}: cannot restore the mask from its polygons ({exc})") from None
    tmp = _temp(png, encode_mask(mask, png))
    os.replace(tmp, png)
    return True


def clean_temporaries(folder: Path, older_than: float = STALE_AFTER_S) -> int:
    """Remove temporary files of interrupted saves; returns how many."""
    n, now = 0, time.time()
    for p in folder.glob(f".frame_*{_TMP_SUFFIX}"):
        try:
            if now - p.stat().st_mtime >= older_than:
                p.unlink()
                n += 1
        except OSError:
            pass
    return n


def heal_folder(folder: Path) -> list[Path]:
    """Under the folder lock: drop stale temporaries and heal every out-of-step pair.

    Returns the masks that were restored; a pair that cannot be restored is logged.
    """
    if not folder.is_dir():
        return []
    fixed = []
    with locked(folder) as fd:
        clean_temporaries(folder)
        for doc in sorted(folder.glob("frame_*.json")):
            png = doc.with_suffix(".png")
            try:
                if heal(png, doc):
                    fixed.append(png)
            except BVSError as exc:                 # one bad file must not stop the rest
                log.warning("%s", exc)
        if fixed:
            _fsync_dir(fd)
    return fixed


def save(png: Path, doc_path: Path, mask: np.ndarray, doc: dict[str, Any],
         expect: str | None = None, overwrite: bool = False) -> str:
    """Write mask and polygons as one unit (see the module docstring); returns the new version.

    Parameters
    ----------
    png, doc_path : pathlib.Path
        The mask PNG and polygons JSON of one frame (same folder).
    mask : numpy.ndarray
        The mask to write (uint8, 0/255).
    doc : dict
        The JSON document; ``format``, ``mask_sha256`` and ``pixels_sha256`` are added.
    expect : str, optional
        The version the writer loaded; None writes unconditionally.
    overwrite : bool
        Replace a mask that has no polygons JSON (else :class:`ForeignMask`).

    Raises
    ------
    StaleLabel
        ``expect`` is not the current version.
    ForeignMask
        A foreign mask exists and ``overwrite`` is false.
    """
    folder = png.parent
    data = encode_mask(mask, png)
    doc = {**doc, "version": FORMAT, "mask_sha256": hashlib.sha256(data).hexdigest(),
           "pixels_sha256": pixels_digest(mask)}
    text = (json.dumps(doc, indent=1) + "\n").encode("utf-8")
    with locked(folder) as fd:
        heal(png, doc_path)
        if expect is not None and (current := version(png, doc_path)) != expect:
            raise StaleLabel(png, expect, current)
        if png.is_file() and not doc_path.is_file() and not overwrite:
            raise ForeignMask(f"{png} exists without polygons JSON; send 'overwrite': true "
                              "to replace it")
        tmp_doc = _temp(doc_path, text)
        try:
            tmp_png = _temp(png, data)
        except BaseException:
            tmp_doc.unlink(missing_ok=True)
            raise
        try:
            _replace(tmp_doc, doc_path)              # commit point
            _fsync_dir(fd)
        except BaseException:
            tmp_png.unlink(missing_ok=True)
            raise
        _replace(tmp_png, png)
        _fsync_dir(fd)
        return version(png, doc_path)


def _replace(src: Path, dst: Path) -> None:
    try:
        os.replace(src, dst)
    except OSError as exc:
        src.unlink(missing_ok=True)
        if exc.errno == errno.EXDEV:               # cannot happen: same folder
            raise BVSError(f"{dst}: temporary file on another file system") from None
        raise
