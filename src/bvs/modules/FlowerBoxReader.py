"""FlowerBoxReader: serves a dataset in the thesis layout (section 4.2), frame by frame.

Videos in order (``videoList`` or the dataset's), frames ``counterStart``,
``counterStart + stepSize``, ... while the left image exists (thesis: from 30 in steps
of 5, the labelled frames). Each output is loaded only when something is connected to
it. After the last frame of the last video ``execute()`` returns SHUTDOWN.
"""

from __future__ import annotations

import time

import numpy as np

import bvs
from bvs.dataset import Dataset, layout


class FlowerBoxReader(bvs.Module):
    """Reads ``DIR/img``, ``DIR/meta/section`` and the disparities of a dataset."""

    imgCounter = bvs.Output(int, doc="frame number")
    videoSequence = bvs.Output(str, doc="video name")
    imgL = bvs.Output(np.ndarray, doc="left image as stored")
    imgR = bvs.Output(np.ndarray, doc="right image as stored")
    # attribute ``label``: ``self.section`` is the module's config section name
    label = bvs.Output(np.ndarray, name="section", doc="label, uint8 0/255")
    disparity = bvs.Output(np.ndarray, doc="disparity, float32, invalid -10")

    directory = bvs.Option(str, "", "dataset folder DIR", mutable=False, path=True)
    videoList = bvs.Option(list[str], [], "videos to play (default: videos.txt or all)",
                           mutable=False)
    counterStart = bvs.Option(int, 30, "first frame number", min=0)
    stepSize = bvs.Option(int, 5, "frame number step", min=1)
    disparitySource = bvs.Option(str, "precomputed", "meta/disparities (precomputed) or "
                                 "meta/gt_disparity (gt)", choices=("precomputed", "gt"))

    def setup(self) -> None:
        if not self.directory:
            raise bvs.ConfigError(f"module {self.id!r}: option directory is not set")
        self.dataset = Dataset(self.directory, list(self.videoList) or None)
        self._video = 0
        self._frame = self.counterStart
        self.log.info("%s: %d videos", self.directory, len(self.dataset.videos))

    def _next(self) -> tuple[str, int] | None:
        videos = self.dataset.videos
        while self._video < len(videos):
            name = videos[self._video]
            if layout.left_path(self.dataset.root, name, self._frame).is_file():
                pos = (name, self._frame)
                self._frame += self.stepSize
                return pos
            self._video += 1
            self._frame = self.counterStart
        return None

    def execute(self):
        if not hasattr(self, "dataset"):
            self.setup()
        pos = self._next()
        if pos is None:
            self.log.info("end of dataset")
            return bvs.Status.SHUTDOWN
        video, frame = pos
        ds = self.dataset
        stamp = time.time_ns()  # capture stamp of everything read for this frame
        self.imgCounter.send(frame, stamp=stamp)
        self.videoSequence.send(video, stamp=stamp)
        if self.imgL.active:
            self.imgL.send(ds.left(video, frame), stamp=stamp)
        if self.imgR.active:
            self.imgR.send(ds.right(video, frame), stamp=stamp)
        if self.label.active:
            if layout.label_path(ds.root, video, frame).is_file():   # unlabelled: no send
                self.label.send(ds.label(video, frame).astype(np.uint8) * 255, stamp=stamp)
        if self.disparity.active:
            gt = self.disparitySource == "gt"
            path = (layout.gt_disparity_path if gt else layout.disparity_path)(ds.root, video,
                                                                              frame)
            if path.is_file():
                self.disparity.send(ds.gt_disparity(video, frame) if gt
                                    else ds.disparity(video, frame), stamp=stamp)
            else:
                self.log.debug("%s: no disparity for this frame", path)
        return bvs.Status.OK
