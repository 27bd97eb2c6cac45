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


def import_videos(left_video: layout.PathLike, right_video: layout.PathLike,
                  out: layout.PathLike, name: str, start: int = 0, grey: bool = False,
                  max_frames: int | None = None, progress: bool = True) -> int:
    """Extract the frames of a left and a right video into ``out/img/name/``.

    Frames are numbered from ``start`` (``frame_%05d.png`` / ``frame_%05dR.png``), read in
    lockstep until the shorter video ends. The video name is appended to
    ``out/videos.txt`` when that file exists.

    Returns
    -------
    int
        Number of frame pairs written.
    """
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
            text = listed.read_text()
            with open(listed, "a") as f:  # never glue the name onto an unterminated line
                f.write(("" if not text or text.endswith("\n") else "\n") + f"{name}\n")
    log.info("wrote %d frame pairs to %s", n, Path(out, layout.IMG, name))
    return n
