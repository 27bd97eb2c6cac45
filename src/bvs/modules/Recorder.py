"""Record any connectors into one MCAP file (thesis 5.1; docs/record.md).

``rec(Recorder).in1(cap.out1).in2(cap.out2).in3(elas.outL)`` writes one channel per
input, named after the output it is connected to (``cap/out1``, ``elas/outL``).
Each message's log time is the value's capture stamp, its publish time the time
it was written, its sequence the output's sequence number. Writing runs in a
thread behind a bounded queue, so a slow disk never holds up a round: a value
that finds the queue full is dropped, counted and reported (a warning at the
first drop, then every 100, and a summary at teardown).
"""

from __future__ import annotations

import bvs
from bvs.errors import ModuleConfigError
from bvs.record.writer import COMPRESSIONS, IMAGE_ENCODINGS, BagWriter, QueuedWriter, RecordError


class Recorder(bvs.Module):
    """Write the values of inputs ``in1..N`` (option ``numNodes``) to the MCAP ``file``."""

    numNodes = bvs.Option(int, 1, "number of inputs in1..N", mutable=False, min=1)
    file = bvs.Option(str, "", "MCAP file to write (split files: NAME_0.mcap, NAME_1.mcap, "
                      "...)", mutable=False, path=True)
    compression = bvs.Option(str, "lz4", "chunk compression", choices=tuple(COMPRESSIONS),
                             mutable=False)
    imageEncoding = bvs.Option(str, "raw", "uint8 images: raw (foxglove.RawImage), png or "
                               "jpeg (foxglove.CompressedImage)", choices=IMAGE_ENCODINGS,
                               mutable=False)
    quality = bvs.Option(int, 90, "JPEG quality", mutable=False, min=1, max=100)
    chunkSize = bvs.Option(int, 4 << 20, "close a chunk after this many bytes",
                           mutable=False, min=1)
    chunkDuration = bvs.Option(float, 1.0, "close a chunk this many seconds after its first "
                               "message (what a crash can lose at most)", mutable=False,
                               min=0.001)
    splitSize = bvs.Option(int, 0, "start a new file after this many bytes (0: never)",
                           mutable=False, min=0)
    splitDuration = bvs.Option(float, 0.0, "start a new file after this many seconds of "
                               "log time (0: never)", mutable=False, min=0.0)
    queueSize = bvs.Option(int, 64, "values waiting to be written before new ones are "
                           "dropped (counted)", mutable=False, min=1)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        for i in range(1, self.numNodes + 1):
            self.add_input(f"in{i}", object, f"value {i} to record")
        self.queue: QueuedWriter | None = None
        self.dropped = 0

    def setup(self) -> None:
        if not self.file:
            raise ModuleConfigError(self.id, "file", "empty; name the MCAP file to write")
        try:
            writer = BagWriter(self.file, self.compression, self.chunkSize, self.chunkDuration,
                               self.splitSize, self.splitDuration, self.imageEncoding,
                               self.quality)
        except RecordError as exc:
            raise ModuleConfigError(self.id, "file", str(exc)) from None
        self.queue = QueuedWriter(writer, self.queueSize)

    def topic(self, port: bvs.connector.InputPort) -> str:
        """Channel name of an input: the connected output as ``module/output``."""
        src = port.source
        owner = getattr(src.module, "id", None) or self.id
        return f"{owner}/{src.name}"

    def execute(self) -> bvs.Status:
        got = 0
        q = self.queue
        for port in self.inputs.values():
            value = port.receive()
            if value is None:
                continue
            got += 1
            if not q.put(self.topic(port), value, port.stamp, port.seq):
                self.dropped = q.dropped
                if q.dropped == 1 or q.dropped % 100 == 0:
                    self.log.warning("writing falls behind: %d value(s) dropped so far "
                                     "(queue of %d full)", q.dropped, self.queueSize)
        return bvs.Status.OK if got else bvs.Status.NOINPUT

    def teardown(self) -> None:
        if self.queue is None:
            return
        q, self.queue = self.queue, None
        stats = q.close()       # raises RecordError when writing failed
        self.dropped = q.dropped
        self.log.info("recorded %d message(s) in %s; %d dropped, %d not recordable",
                      stats.messages, ", ".join(stats.files), q.dropped, stats.rejected)
        if q.dropped:
            self.log.warning("%d value(s) were dropped: the disk or the compression was "
                             "too slow (try compression=lz4 or a larger queueSize)", q.dropped)
