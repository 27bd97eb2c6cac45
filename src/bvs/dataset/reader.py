"""Reading a dataset in the thesis layout (see :mod:`bvs.dataset.layout`)."""

from __future__ import annotations

import os
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import BVSError
from . import layout

__all__ = ["Dataset", "DatasetError", "read_video_list"]


class DatasetError(BVSError):
    """A dataset folder is missing, malformed or lacks what a command needs."""


def read_video_list(path: layout.PathLike) -> list[str]:
    """Video names from ``videos.txt``: one a line, blank lines and ``#`` comments skipped."""
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise DatasetError(f"{path}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); "
                           "save the video list as UTF-8") from None
    names = []
    for line in text.splitlines():
        name = line.split("#", 1)[0].strip()
        if name:
            names.append(name)
    return names


class Dataset:
    """A dataset folder in the thesis layout.

    Parameters
    ----------
    root : path
        The folder ``DIR``.
    videos : list of str, optional
        Restrict to (and order by) these videos; default: ``videos.txt`` if present,
        else every folder under ``img/`` in sorted order.

    Examples
    --------
    >>> import tempfile
    >>> root = tempfile.mkdtemp()
    >>> layout.write_frame(root, "walk", 30, np.zeros((8, 8), np.uint8), label=np.ones((8, 8)))
    >>> ds = Dataset(root)
    >>> ds.videos, ds.frames("walk"), ds.labelled("walk")
    (['walk'], [30], [30])
    """

    def __init__(self, root: layout.PathLike, videos: list[str] | None = None) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DatasetError(f"{self.root}: dataset folder not found")
        if not (self.root / layout.IMG).is_dir():
            raise DatasetError(f"{self.root}: no {layout.IMG}/ folder (expected "
                               f"{layout.IMG}/VIDEO/frame_%05d.png)")
        self._videos = list(videos) if videos else None

    @cached_property
    def videos(self) -> list[str]:
        """Video names in evaluation order."""
        if self._videos:
            return self._videos
        listed = layout.videos_path(self.root)
        if listed.is_file():
            return read_video_list(listed)
        img = self.root / layout.IMG
        return sorted(p.name for p in img.iterdir() if p.is_dir())

    def _numbers(self, folder: Path) -> list[int]:
        if not folder.is_dir():
            return []
        out = []
        for name in os.listdir(folder):
            m = layout.FRAME_RE.match(name)
            if m:
                out.append(int(m.group(1)))
        return sorted(out)

    def frames(self, video: str) -> list[int]:
        """Frame numbers that have a left image."""
        return self._numbers(self.root / layout.IMG / video)

    def labelled(self, video: str) -> list[int]:
        """Frame numbers that have a label file."""
        return self._numbers(self.root / layout.LABELS / video)

    def left(self, video: str, frame: int, grey: bool = False) -> np.ndarray:
        return layout.read_image(layout.left_path(self.root, video, frame), grey)

    def right(self, video: str, frame: int, grey: bool = False) -> np.ndarray:
        return layout.read_image(layout.right_path(self.root, video, frame), grey)

    def label(self, video: str, frame: int) -> np.ndarray:
        """Bool mask of the labelled accessible section."""
        return layout.read_label(layout.label_path(self.root, video, frame))

    def disparity(self, video: str, frame: int) -> np.ndarray:
        """Precomputed disparity (``meta/disparities``), float32."""
        return layout.read_disparity(layout.disparity_path(self.root, video, frame))

    def gt_disparity(self, video: str, frame: int) -> np.ndarray:
        """Ground-truth disparity (``meta/gt_disparity``), float32, invalid -10."""
        return layout.read_gt_disparity(layout.gt_disparity_path(self.root, video, frame))

    @property
    def calib(self) -> Path | None:
        p = layout.calib_path(self.root)
        return p if p.is_file() else None

    def __repr__(self) -> str:
        return f"Dataset({os.fspath(self.root)!r})"
