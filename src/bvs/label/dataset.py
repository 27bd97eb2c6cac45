"""Which frames of a dataset are to be labelled, and where their labels live.

Layout (:mod:`bvs.dataset.layout`, shared with ``bvs sim`` and ``bvs eval``)::

    DIR/videos.txt                              optional: one video name a line
    DIR/img/VIDEO/frame_%05d.png                left image ("R" suffix: right image)
    DIR/meta/section/VIDEO/frame_%05d.png       label mask, uint8 0/255, image size
    DIR/meta/section/VIDEO/frame_%05d.json      polygons the mask was made from

Mask and polygons are saved as one unit (:mod:`bvs.label.store`).

Frames to label are those ``n >= start`` with ``(n - start) % step == 0`` whose left image
exists (thesis 4.2.2: every fifth frame, the first 30 skipped).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..dataset import Dataset, layout, png_size
from ..errors import BVSError
from . import store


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
    data = store.read_doc(polygons_path(root, f))
    polys = data.get("polygons") if data is not None else None
    return polys if isinstance(polys, list) else None


def label_version(root: Path, f: Frame) -> str:
    """The frame's label version (:func:`bvs.label.store.version`; "0" when unlabelled)."""
    return store.version(mask_path(root, f), polygons_path(root, f))


def heal_label(root: Path, f: Frame) -> bool:
    """Finish a save of this frame that a crash interrupted (see :mod:`bvs.label.store`)."""
    folder = mask_path(root, f).parent
    if not polygons_path(root, f).is_file():
        return False
    with store.locked(folder):
        return store.heal(mask_path(root, f), polygons_path(root, f))


def heal_labels(root: Path) -> list[Path]:
    """Heal every video's label folder of a dataset; returns the masks restored."""
    base = Path(root, layout.LABELS)
    if not base.is_dir():
        return []
    return [p for d in sorted(base.iterdir()) if d.is_dir() for p in store.heal_folder(d)]


def write_label(root: Path, f: Frame, mask: np.ndarray, polygons: list,
                expect: str | None = None, overwrite: bool = True) -> str:
    """Write mask PNG and polygons JSON as one unit; returns the new label version.

    See :func:`bvs.label.store.save` for the crash-safe order, the kept permissions and the
    version check (``expect``: the version the writer loaded; ``overwrite``: replace a mask
    that has no polygons JSON).
    """
    doc = {"video": f.video, "frame": f.number,
           "height": int(mask.shape[0]), "width": int(mask.shape[1]),
           "rasterization": "bvs.label.mask.label_mask", "polygons": polygons}
    return store.save(mask_path(root, f), polygons_path(root, f), mask, doc,
                      expect=expect, overwrite=overwrite)
