"""Record and replay connector values in MCAP files (thesis 5.1; docs/record.md).

- :mod:`bvs.record.codec`: values <-> messages (Foxglove images, ``bvs.NDArray``,
  JSON; reading also ROS 2 images).
- :mod:`bvs.record.writer`: :class:`BagWriter` (chunked, crash-safe, split files)
  and :class:`QueuedWriter` (off the round thread, bounded queue, drops counted).
- :mod:`bvs.record.reader`: :class:`Bag`, random access to every message of a
  complete, split or crash-truncated recording.
- :mod:`bvs.record.player`: :class:`Timeline`, frames, seek/skip/back, pacing.
"""

from .codec import CodecError
from .reader import Bag, BagError, Record, files_of
from .writer import BagWriter, QueuedWriter, RecordError, split_path

__all__ = ["Bag", "BagError", "BagWriter", "CodecError", "QueuedWriter", "Record",
           "RecordError", "files_of", "split_path"]
