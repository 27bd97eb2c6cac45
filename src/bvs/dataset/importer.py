"""``bvs dataset import``: a stereo video pair into the thesis layout."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import cv2

from . import layout
from .reader import DatasetError

__all__ = ["import_videos"]

log = logging.getLogger("bvs.dataset")


def _existing_frames(out: layout.PathLike, name: str) -> list[Path]:
    folder = Path(out, layout.IMG, name)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir()
                  if p.name.startswith("frame_") and p.suffix == ".png")


def import_videos(left_video: layout.PathLike, right_video: layout.PathLike,
                  out: layout.PathLike, name: str, start: int = 0, grey: bool = False,
                  max_frames: int | None = None, progress: bool = True,
                  force: bool = False) -> int:
    """Extract the frames of a left and a right video into ``out/img/name/``.

    Frames are numbered from ``start`` (``frame_%05d.png`` / ``frame_%05dR.png``), read in
    lockstep until the shorter video ends. The video name is appended to
    ``out/videos.txt`` when that file exists.

    Parameters
    ----------
    name : str
        The video's folder name: one plain name (no path separator, not empty, not
        ``.``/``..``; see :func:`bvs.dataset.layout.video_name_problem`).
    start : int
        Number of the first frame, >= 0.
    max_frames : int, optional
        At most this many frame pairs (>= 1).
    force : bool
        Replace the images of an existing video of that name (its labels and
        disparities under ``meta/`` are kept). Without it an existing video is an error.

    Returns
    -------
    int
        Number of frame pairs written.

    Raises
    ------
    DatasetError
        A bad name, start or max_frames, an existing video (without ``force``), or
        videos that cannot be read.
    """
    problem = layout.video_name_problem(name)
    if problem:
        raise DatasetError(f"--name: {problem}")
    if int(start) != start or start < 0:
        raise DatasetError(f"--start must be an integer >= 0, got {start}")
    if max_frames is not None and (int(max_frames) != max_frames or max_frames < 1):
        raise DatasetError(f"--max-frames must be an integer >= 1, got {max_frames}")
    existing = _existing_frames(out, name)
    if existing and not force:
        raise DatasetError(f"{Path(out, layout.IMG, name)}: video {name!r} already exists "
                           f"({len(existing)} images); use --force to replace its images")
    caps = [cv2.VideoCapture(os.fspath(p)) for p in (left_video, right_video)]
    for cap, p in zip(caps, (left_video, right_video), strict=True):
        if not cap.isOpened():
            for c in caps:
                c.release()
            raise DatasetError(f"{p}: cannot open video")
    counts = [int(c.get(cv2.CAP_PROP_FRAME_COUNT)) for c in caps]
    total = min(counts) if min(counts) > 0 else None
    if max_frames is not None:
        total = min(total, max_frames) if total else max_frames
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="frame", desc=f"import {name}")
    n = 0
    try:
        while max_frames is None or n < max_frames:
            ok_l, left = caps[0].read()
            ok_r, right = caps[1].read()
            if not (ok_l and ok_r):
                if ok_l != ok_r:
                    log.warning("%s and %s differ in length; stopped after %d frames",
                                left_video, right_video, n)
                break
            if grey:
                left = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY)
                right = cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
            if n == 0:
                for stale in existing:   # --force: no image of the old video left behind
                    stale.unlink()
            layout.write_frame(out, name, start + n, left, right)
            n += 1
            if bar is not None:
                bar.update()
    finally:
        for c in caps:
            c.release()
        if bar is not None:
            bar.close()
    if n == 0:
        raise DatasetError(f"{left_video}: no frames could be read")
    listed = layout.videos_path(out)
    if listed.is_file():
        from .reader import read_video_list

        if name not in read_video_list(listed):
            text = listed.read_text(encoding="utf-8-sig")
            # never glue the name onto an unterminated line
            with open(listed, "a", encoding="utf-8") as f:
                f.write(("" if not text or text.endswith("\n") else "\n") + f"{name}\n")
    log.info("wrote %d frame pairs to %s", n, Path(out, layout.IMG, name))
    return n
