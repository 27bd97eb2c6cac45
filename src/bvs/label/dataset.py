"""Which frames of a dataset are to be labelled, and where their labels live.

Layout (:mod:`bvs.dataset.layout`, shared with ``bvs sim`` and ``bvs eval``)::

    DIR/videos.txt                              optional: one video name a line
    DIR/img/VIDEO/frame_%05d.png                left image ("R" suffix: right image)
    DIR/meta/section/VIDEO/frame_%05d.png       label mask, uint8 0/255, image size
    DIR/meta/section/VIDEO/frame_%05d.json      polygons the mask was made from

Frames to label are those ``n >= start`` with ``(n - start) % step == 0`` whose left image
exists (thesis 4.2.2: every fifth frame, the first 30 skipped).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..dataset import Dataset, layout, png_size
from ..errors import BVSError


@dataclass(frozen=True)
class Frame:
    """One frame to label: video name and frame number."""

    video: str
    number: int

    @property
    def name(self) -> str:
        return f"frame_{self.number:05d}"


def read_videos(root: Path) -> list[str]:
    """Video names as :class:`bvs.dataset.Dataset` lists them (``videos.txt``, else every
    folder under ``img/``); a listed video without an image folder is an error."""
    videos = Dataset(root).videos
    for name in videos:
        if name in (".", "..") or "/" in name or "\\" in name:
            raise BVSError(f"{layout.videos_path(root)}: bad video name {name!r}")
        if not (root / layout.IMG / name).is_dir():
            raise BVSError(f"{layout.videos_path(root)}: video {name!r} has no folder "
                           f"{root / layout.IMG / name}")
    return videos


def list_frames(root: Path | str, start: int = 30, step: int = 5) -> list[Frame]:
    """All frames to label, in video order then frame order.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for n in (29, 30, 31, 35, 45):
    ...     _ = (d / "img" / "v").mkdir(parents=True, exist_ok=True)
    ...     _ = (d / "img" / "v" / f"frame_{n:05d}.png").write_bytes(b"")
    >>> [f.number for f in list_frames(d)]
    [30, 35, 45]
    """
    root = Path(root)
    if step < 1:
        raise BVSError(f"--step must be >= 1, got {step}")
    ds = Dataset(root)
    frames = []
    for video in read_videos(root):
        frames.extend(Frame(video, n) for n in ds.frames(video)
                      if n >= start and (n - start) % step == 0)
    return frames


def image_path(root: Path, f: Frame) -> Path:
    return layout.left_path(root, f.video, f.number)


def mask_path(root: Path, f: Frame) -> Path:
    return layout.label_path(root, f.video, f.number)


def polygons_path(root: Path, f: Frame) -> Path:
    return mask_path(root, f).with_suffix(".json")


def image_size(path: Path) -> tuple[int, int]:
    """``(H, W)`` of a PNG from its IHDR chunk (falls back to decoding the image)."""
    size = png_size(path)
    if size is not None:
        return size
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise BVSError(f"{path}: cannot read image")
    return int(img.shape[0]), int(img.shape[1])


def read_polygons(root: Path, f: Frame) -> list | None:
    """The saved polygons of a frame, or None when there is no (readable) JSON."""
    p = polygons_path(root, f)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    polys = data.get("polygons") if isinstance(data, dict) else None
    return polys if isinstance(polys, list) else None


def _atomic_temp(target: Path, data: bytes) -> Path:
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(tmp)


def write_label(root: Path, f: Frame, mask: np.ndarray, polygons: list) -> None:
    """Write mask PNG and polygons JSON, each via a temporary file and ``os.replace``.

    Both temporary files are complete before either replaces its target, so a failure
    (disk full, bad data) leaves the previous label untouched.
    """
    ok, png = cv2.imencode(".png", np.ascontiguousarray(mask, dtype=np.uint8))
    if not ok:
        raise BVSError(f"{mask_path(root, f)}: PNG encoding failed")
    doc = {"version": 1, "video": f.video, "frame": f.number,
           "height": int(mask.shape[0]), "width": int(mask.shape[1]),
           "rasterization": "bvs.label.mask.label_mask", "polygons": polygons}
    text = (json.dumps(doc, indent=1) + "\n").encode("utf-8")
    tmp_mask = _atomic_temp(mask_path(root, f), png.tobytes())
    try:
        tmp_json = _atomic_temp(polygons_path(root, f), text)
    except BaseException:
        tmp_mask.unlink(missing_ok=True)
        raise
    os.replace(tmp_mask, mask_path(root, f))
    os.replace(tmp_json, polygons_path(root, f))
