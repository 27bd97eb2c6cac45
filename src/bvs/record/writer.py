"""Writing connector values into MCAP files, crash-safe and off the round thread.

:class:`BagWriter` writes synchronously: one channel per (topic, kind), chunks
closed after ``chunk_bytes`` of message data or ``chunk_seconds`` since the
chunk's first message, whichever comes first, and every byte handed straight to
the operating system (no user-space buffer). So after a SIGKILL every chunk that
was closed before the kill is on disk and readable by :class:`~bvs.record.Bag`,
whatever the file's end looks like. Splitting starts a new file
(``NAME_0.mcap``, ``NAME_1.mcap``, ...) after ``split_size`` bytes or
``split_duration`` seconds of log time.

:class:`QueuedWriter` runs a :class:`BagWriter` in its own thread behind a
bounded queue: :meth:`QueuedWriter.put` never blocks the round; when the queue
is full the value is dropped and counted in :attr:`QueuedWriter.dropped`.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from ..errors import BVSError
from . import codec

log = logging.getLogger("bvs.record")

COMPRESSIONS = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4,
                "zstd": CompressionType.ZSTD}
IMAGE_ENCODINGS = ("raw", "png", "jpeg")
PROFILE = "bvs"


class RecordError(BVSError):
    """A recording could not be written."""


def split_path(path: str | Path, index: int) -> Path:
    """File ``index`` of a split recording: ``walk.mcap`` -> ``walk_3.mcap``."""
    p = Path(path)
    return p.with_name(f"{p.stem}_{index}{p.suffix or '.mcap'}")


class _DirectFile:
    """A write-only file whose writes go to the OS at once (nothing buffered in the
    process that a SIGKILL could lose). Only what mcap's Writer needs."""

    def __init__(self, path: Path) -> None:
        self._f = open(path, "wb", buffering=0)  # noqa: SIM115 - closed in close()
        self._pos = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        done = 0
        while done < len(view):
            done += self._f.write(view[done:])
        self._pos += done
        return done

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._f.close()


@dataclass
class WriterStats:
    """What a writer has written so far."""

    messages: int = 0
    bytes: int = 0                      # message payload bytes
    files: list[str] = field(default_factory=list)
    per_topic: dict[str, int] = field(default_factory=dict)
    rejected: int = 0                   # values that could not be encoded


class BagWriter:
    """Write messages into one MCAP file, or a split set.

    Parameters
    ----------
    path : str or Path
        File name; with splitting the files are ``split_path(path, i)``.
    compression : {"lz4", "zstd", "none"}
        Chunk compression.
    chunk_bytes : int
        Close a chunk once its messages reach this many bytes (> 0).
    chunk_seconds : float
        Close a chunk this long after its first message (> 0); also checked by
        :meth:`tick` when no message comes.
    split_size : int
        Start a new file once this one reaches this many bytes (0: never).
    split_duration : float
        Start a new file when a message's log time is this many seconds after the
        file's first (0: never).
    image_encoding : {"raw", "png", "jpeg"}
        How ``uint8`` images are stored (see :mod:`bvs.record.codec`).
    quality : int
        JPEG quality, 1..100.
    clock : callable
        Monotonic clock in seconds for the chunk duration (a test's fake clock).
    """

    def __init__(self, path: str | Path, compression: str = "lz4",
                 chunk_bytes: int = 4 << 20, chunk_seconds: float = 1.0,
                 split_size: int = 0, split_duration: float = 0.0,
                 image_encoding: str = "raw", quality: int = 90,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if compression not in COMPRESSIONS:
            raise RecordError(f"compression {compression!r}: use one of "
                              f"{', '.join(COMPRESSIONS)}")
        if image_encoding not in IMAGE_ENCODINGS:
            raise RecordError(f"image encoding {image_encoding!r}: use one of "
                              f"{', '.join(IMAGE_ENCODINGS)}")
        if chunk_bytes <= 0 or chunk_seconds <= 0:
            raise RecordError("chunk size and chunk duration must be > 0")
        if split_size < 0 or split_duration < 0:
            raise RecordError("split size and split duration must be >= 0 (0: no split)")
        if not 1 <= quality <= 100:
            raise RecordError(f"JPEG quality {quality} is not in 1..100")
        self.path = Path(path)
        self.compression = compression
        self.chunk_bytes = int(chunk_bytes)
        self.chunk_seconds = float(chunk_seconds)
        self.split_size = int(split_size)
        self.split_duration = float(split_duration)
        self.image_encoding = image_encoding
        self.quality = int(quality)
        self.split = bool(split_size or split_duration)
        self._clock = clock
        self.stats = WriterStats()
        self._kinds: dict[str, str] = {}           # topic -> kind of its first value
        self._warned: set[str] = set()
        self._writer: Writer | None = None
        self._file: _DirectFile | None = None
        self._index = 0
        self._open()

    # -- files ------------------------------------------------------------------

    def _open(self) -> None:
        path = split_path(self.path, self._index) if self.split else self.path
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._file = _DirectFile(path)
        except OSError as exc:
            raise RecordError(f"cannot write {path}: {exc.strerror or exc}") from None
        # Chunks are closed by this class (bytes or seconds); the library's own
        # size limit is only a backstop.
        self._writer = Writer(self._file, chunk_size=1 << 40,
                              compression=COMPRESSIONS[self.compression])
        self._writer.start(profile=PROFILE, library="bvs")
        self._writer.add_metadata("bvs", {"split_index": str(self._index),
                                          "image_encoding": self.image_encoding})
        self._channels: dict[tuple[str, str], int] = {}
        self._schemas: dict[str, int] = {}
        self._chunk_open_since: float | None = None
        self._chunk_bytes = 0
        self._file_first_log: int | None = None
        self.stats.files.append(str(path))

    def _close_file(self) -> None:
        if self._writer is not None:
            self._writer.finish()
            self._writer = None
        if self._file is not None:
            self._file.close()
            self._file = None

    def _channel(self, topic: str, kind: str) -> int:
        key = (topic, kind)
        cid = self._channels.get(key)
        if cid is None:
            ct = codec.CHANNEL_TYPES[kind]
            sid = self._schemas.get(kind)
            if sid is None:
                sid = self._schemas[kind] = self._writer.register_schema(
                    ct.schema_name, ct.schema_encoding, ct.schema_data)
            cid = self._channels[key] = self._writer.register_channel(
                topic, ct.message_encoding, sid, {"bvs.kind": kind})
        return cid

    # -- writing ----------------------------------------------------------------

    def write(self, topic: str, value: Any, log_time: int, seq: int = 0,
              publish_time: int | None = None) -> bool:
        """Encode and write one value; False (counted, warned once per topic) when the
        value cannot be recorded."""
        if self._writer is None:
            raise RecordError(f"{self.path}: the writer is closed")
        kind = codec.kind_of(value, self.image_encoding)
        try:
            data = codec.encode(value, kind, log_time, topic, self.image_encoding, self.quality)
        except codec.CodecError as exc:
            self.stats.rejected += 1
            if topic not in self._warned:
                self._warned.add(topic)
                log.warning("%s: a value on %s is not recorded: %s", self.path, topic, exc)
            return False
        if self.split and self._file_first_log is not None and (
                (self.split_duration
                 and log_time - self._file_first_log >= self.split_duration * 1e9)
                or (self.split_size
                    and self._file.tell() + self._chunk_bytes + len(data) > self.split_size)):
            self._close_file()
            self._index += 1
            self._open()
        if self._file_first_log is None:
            self._file_first_log = log_time
        cid = self._channel(topic, kind)
        now = time.time_ns() if publish_time is None else publish_time
        self._writer.add_message(cid, log_time=log_time, data=data, publish_time=now,
                                 sequence=seq & 0xFFFFFFFF)
        st = self.stats
        st.messages += 1
        st.bytes += len(data)
        st.per_topic[topic] = st.per_topic.get(topic, 0) + 1
        self._chunk_bytes += len(data)
        if self._chunk_open_since is None:
            self._chunk_open_since = self._clock()
        if self._chunk_bytes >= self.chunk_bytes:
            self.flush()
        else:
            self.tick()
        return True

    def tick(self) -> None:
        """Close the open chunk if it has been open for ``chunk_seconds``."""
        since = self._chunk_open_since
        if since is not None and self._clock() - since >= self.chunk_seconds:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk now (it is on disk when this returns)."""
        if self._writer is not None and self._chunk_open_since is not None:
            self._writer.flush()
        self._chunk_open_since = None
        self._chunk_bytes = 0

    def close(self) -> None:
        """Finish the file(s): last chunk, indexes and summary."""
        if self._writer is not None:
            self._chunk_bytes = 0
            if self._chunk_open_since is not None:
                self.flush()
            self._close_file()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_STOP = object()


class QueuedWriter:
    """A :class:`BagWriter` in its own thread behind a queue of ``maxsize`` values.

    :meth:`put` never blocks: a value that finds the queue full is dropped and
    counted (:attr:`dropped`). A writer error stops the thread; the next
    :meth:`put` or :meth:`close` raises it as a :class:`RecordError`.
    """

    def __init__(self, writer: BagWriter, maxsize: int = 64) -> None:
        if maxsize < 1:
            raise RecordError(f"queue size {maxsize} must be >= 1")
        self.writer = writer
        self.dropped = 0
        self.error: BaseException | None = None
        self._q: queue.Queue = queue.Queue(maxsize)
        self._thread = threading.Thread(target=self._run, name=f"bvs-record-{writer.path.name}",
                                        daemon=True)
        self._thread.start()

    def put(self, topic: str, value: Any, stamp: int, seq: int = 0) -> bool:
        """Queue one value; False when it was dropped because the queue was full."""
        if self.error is not None:
            raise RecordError(f"recording {self.writer.path} failed: {self.error}")
        try:
            self._q.put_nowait((topic, value, stamp, seq))
            return True
        except queue.Full:
            self.dropped += 1
            return False

    @property
    def pending(self) -> int:
        """Values queued and not written yet."""
        return self._q.qsize()

    def _run(self) -> None:
        w = self.writer
        timeout = min(0.25, w.chunk_seconds / 4)
        try:
            while True:
                try:
                    item = self._q.get(timeout=timeout)
                except queue.Empty:
                    w.tick()
                    continue
                if item is _STOP:
                    return
                topic, value, stamp, seq = item
                w.write(topic, value, stamp, seq)
        except BaseException as exc:  # reported by put()/close(), never lost with the thread
            self.error = exc
            log.error("recording %s failed: %s", w.path, exc)

    def close(self) -> WriterStats:
        """Write what is queued, finish the file(s) and return the statistics."""
        if self._thread.is_alive():
            self._q.put(_STOP)
            self._thread.join()
        try:
            self.writer.close()
        except OSError as exc:
            self.error = self.error or exc
        if self.error is not None:
            raise RecordError(f"recording {self.writer.path} failed: {self.error}")
        return self.writer.stats


def file_size(path: str | Path) -> int:
    """Size of a file in bytes (0 if it does not exist)."""
    try:
        return os.path.getsize(path)
    except OSError:
        return 0
