"""Frame sources and sinks on OpenCV: functional core of the CaptureCV module (thesis 3.4.1).

Sources (``open`` / ``read() -> FrameSet | None`` / ``close``): :class:`ImageSequenceSource`,
:class:`VideoSource`, :class:`CameraSource`. Sinks (``open`` / ``write(node, img)`` /
``close``): :class:`VideoSink`, :class:`ImageSink`. :class:`Prefetcher`,
:class:`WriteBehind` and :class:`SideBySide` (:mod:`.threaded`) wrap them: reading ahead
and writing behind in a thread, and splitting side-by-side stereo frames. File names use
:func:`expand_pattern` placeholders ``{FRAME}``, ``{NODE}``, ``{FOLDER}``.
"""

from .pattern import expand_pattern, node_patterns
from .quiet import opencv_messages
from .sinks import LOSSLESS_FOURCCS, ImageSink, VideoSink, lossless_fourcc, probe_video_writer
from .sources import CameraSource, FrameSet, ImageSequenceSource, VideoSource, read_all
from .threaded import Prefetcher, SideBySide, WriteBehind, split_side_by_side

__all__ = [
    "LOSSLESS_FOURCCS", "CameraSource", "FrameSet", "ImageSequenceSource", "ImageSink",
    "VideoSink", "VideoSource", "expand_pattern", "lossless_fourcc", "node_patterns",
    "opencv_messages", "probe_video_writer", "read_all",
    "Prefetcher", "SideBySide", "WriteBehind", "split_side_by_side",
]
