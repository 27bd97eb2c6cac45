"""Datasets in the thesis layout (section 4.2, the Flower-Box dataset).

- :mod:`bvs.dataset.layout`: path helpers, ``write_frame``, encoders and readers;
- :class:`Dataset`: list videos and frames, load images, labels and disparities;
- :func:`check` / :func:`require`: the ``bvs dataset check`` report;
- :func:`import_videos`: ``bvs dataset import``.
"""

from . import layout
from .check import CheckReport, VideoSummary, check, png_size, require
from .importer import import_videos
from .layout import write_frame, write_videos
from .reader import Dataset, DatasetError, read_video_list

__all__ = [
    "CheckReport", "Dataset", "DatasetError", "VideoSummary", "check", "import_videos",
    "layout", "png_size", "read_video_list", "require", "write_frame", "write_videos",
]
