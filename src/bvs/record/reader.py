"""Reading MCAP files -- complete, split or cut off by a crash -- with random access.

:class:`Bag` indexes every message of a file (or of a split set ``NAME_0.mcap``,
``NAME_1.mcap``, ...) in write order. A complete file is indexed from its
summary and message indexes without decompressing anything. A file without a
summary (the writer was killed) is scanned record by record: every chunk that
is whole and passes its CRC is indexed, and the scan stops at the first record
that is cut off or corrupt. So the reader itself is the recovery path; it never
returns a message of a broken chunk.
"""

from __future__ import annotations

import io
import logging
import struct
import zlib
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, MessageIndex, Schema

from ..errors import BVSError
from . import codec
from .writer import split_path

log = logging.getLogger("bvs.record")

MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")  # record opcode and length


class BagError(BVSError):
    """A file that is not an MCAP recording, or a message that cannot be read."""


class Entry(NamedTuple):
    """Where one message is: file, chunk record offset and offset inside the chunk."""

    channel: int     # global channel number (index into Bag.channels)
    log_time: int
    file: int
    chunk: int       # file offset of the chunk record (-1: a message outside chunks)
    offset: int      # offset of the message record in the uncompressed chunk


@dataclass
class ChannelInfo:
    """One channel of a recording (a split set's files share channels by topic and type)."""

    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    schema: Schema | None
    count: int = 0
    ids: dict[int, int] = field(default_factory=dict)   # file index -> channel id there


@dataclass
class FileInfo:
    """What :func:`bvs bag info` reports per file."""

    path: str
    size: int
    complete: bool                # has a summary (closed properly)
    chunks: int = 0
    compression: set[str] = field(default_factory=set)
    messages: int = 0
    lost_bytes: int = 0           # bytes after the last readable record (crash)


class Record(NamedTuple):
    """A message read back: its channel's topic, times, sequence and value."""

    topic: str
    log_time: int
    publish_time: int
    sequence: int
    value: Any


def files_of(path: str | Path) -> list[Path]:
    """The file itself, or the files of a split recording ``NAME_0..k`` when ``path``
    does not exist but ``split_path(path, 0)`` does."""
    p = Path(path)
    if p.is_file():
        return [p]
    found = []
    i = 0
    while split_path(p, i).is_file():
        found.append(split_path(p, i))
        i += 1
    if not found:
        raise BagError(f"{p}: no such recording (nor {split_path(p, 0).name}, ...)")
    return found


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        return lz4.frame.decompress(data)
    if compression == "":
        return data
    raise BagError(f"unsupported chunk compression {compression!r}")


class Bag:
    """A recording opened for reading, with every message indexed in write order.

    Parameters
    ----------
    path : str or Path
        An MCAP file, or the name of a split set (see :func:`files_of`).
    cache_chunks : int
        Decompressed chunks kept in memory for random access.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from bvs.record import BagWriter, Bag
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "a.mcap"
    >>> with BagWriter(f) as w:
    ...     _ = w.write("src/out", np.arange(3.0), log_time=5)
    >>> bag = Bag(f)
    >>> bag.topics(), bag.read(0).value.tolist(), bag.read(0).log_time
    (['src/out'], [0.0, 1.0, 2.0], 5)
    """

    def __init__(self, path: str | Path, cache_chunks: int = 4) -> None:
        self.path = Path(path)
        self.files = files_of(path)
        self.channels: list[ChannelInfo] = []
        self.entries: list[Entry] = []
        self.info: list[FileInfo] = []
        self._by_key: dict[tuple[str, str, str], int] = {}
        self._cache: OrderedDict[tuple[int, int], bytes] = OrderedDict()
        self._cache_size = max(1, cache_chunks)
        self._streams: dict[int, Any] = {}
        self._decoders: dict[int, Any] = {}
        for i, f in enumerate(self.files):
            self._index_file(i, f)

    # -- indexing ---------------------------------------------------------------

    def _global_channel(self, fi: int, channel: Channel, schema: Schema | None) -> int:
        sname = schema.name if schema else ""
        key = (channel.topic, sname, channel.message_encoding)
        g = self._by_key.get(key)
        if g is None:
            g = self._by_key[key] = len(self.channels)
            self.channels.append(ChannelInfo(channel.topic, sname,
                                             schema.encoding if schema else "",
                                             channel.message_encoding, schema))
        self.channels[g].ids[fi] = channel.id
        return g

    def _stream(self, fi: int) -> Any:
        s = self._streams.get(fi)
        if s is None:
            s = self._streams[fi] = open(self.files[fi], "rb")  # noqa: SIM115 - close()
        return s

    def _index_file(self, fi: int, path: Path) -> None:
        f = self._stream(fi)
        size = path.stat().st_size
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{path}: not an MCAP file")
        info = FileInfo(str(path), size, complete=False)
        self.info.append(info)
        summary = None
        try:
            f.seek(0)
            summary = SeekingReader(f).get_summary()
        except (McapError, EOFError, ValueError, struct.error, OSError):
            summary = None
        info.complete = summary is not None
        if summary is not None and summary.chunk_indexes:
            self._index_from_summary(fi, summary, info)
        else:
            self._index_by_scan(fi, f, size, info)

    def _index_from_summary(self, fi: int, summary: Any, info: FileInfo) -> None:
        f = self._stream(fi)
        gmap = {cid: self._global_channel(fi, ch, summary.schemas.get(ch.schema_id))
                for cid, ch in summary.channels.items()}
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            info.chunks += 1
            info.compression.add(ci.compression or "none")
            f.seek(ci.chunk_start_offset + ci.chunk_length)
            raw = f.read(ci.message_index_length)
            found = []
            pos = 0
            while pos + _HEAD.size <= len(raw):
                op, length = _HEAD.unpack_from(raw, pos)
                body = raw[pos + _HEAD.size:pos + _HEAD.size + length]
                if op == Opcode.MESSAGE_INDEX:
                    rec = MessageIndex.read(ReadDataStream(io.BytesIO(body)))
                    g = gmap[rec.channel_id]
                    found.extend((off, g, t) for t, off in rec.records)
                pos += _HEAD.size + length
            if not found and not ci.message_index_offsets:
                # a writer that wrote no message indexes: walk the chunk itself
                schemas = dict(summary.schemas)
                channels = dict(gmap)
                found = self._walk_chunk(fi, self._chunk(fi, ci.chunk_start_offset),
                                         schemas, channels)
            found.sort()
            self._add(fi, ci.chunk_start_offset, found, info)

    def _index_by_scan(self, fi: int, f: Any, size: int, info: FileInfo) -> None:
        schemas: dict[int, Schema] = {}
        channels: dict[int, int] = {}
        pos = len(MAGIC)
        while pos + _HEAD.size <= size:
            f.seek(pos)
            op, length = _HEAD.unpack(f.read(_HEAD.size))
            end = pos + _HEAD.size + length
            if end > size:
                break                        # cut off by the crash
            body = f.read(length)
            try:
                if op == Opcode.CHUNK:
                    chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
                    data = _decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
                    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
                        raise BagError("chunk CRC mismatch")
                    found = self._walk_chunk(fi, data, schemas, channels)
                    info.chunks += 1
                    info.compression.add(chunk.compression or "none")
                    self._cache_put((fi, pos), data)
                    self._add(fi, pos, found, info)
                elif op == Opcode.SCHEMA:
                    s = Schema.read(ReadDataStream(io.BytesIO(body)))
                    schemas[s.id] = s
                elif op == Opcode.CHANNEL:
                    c = Channel.read(ReadDataStream(io.BytesIO(body)))
                    channels[c.id] = self._global_channel(fi, c, schemas.get(c.schema_id))
                elif op == Opcode.MESSAGE:        # an unchunked file: messages at top level
                    cid, _, log_time = struct.unpack_from("<HIQ", body, 0)
                    if cid not in channels:
                        raise BagError(f"message on unknown channel {cid}")
                    self._add(fi, -1, [(pos, channels[cid], log_time)], info)
                elif op == Opcode.DATA_END:   # the data is whole; only the summary is cut
                    pos = size
                    break
            except Exception as exc:  # a corrupt record ends the readable prefix
                log.warning("%s: unreadable record at byte %d (%s); reading stops there",
                            self.files[fi], pos, exc)
                break
            pos = end
        info.lost_bytes = size - pos

    def _walk_chunk(self, fi: int, data: bytes, schemas: dict[int, Schema],
                    channels: dict[int, int]) -> list[tuple[int, int, int]]:
        found = []
        pos, n = 0, len(data)
        while pos + _HEAD.size <= n:
            op, length = _HEAD.unpack_from(data, pos)
            body = pos + _HEAD.size
            if body + length > n:
                raise BagError("record runs past the end of its chunk")
            if op == Opcode.MESSAGE:
                cid, _, log_time = struct.unpack_from("<HIQ", data, body)
                if cid not in channels:
                    raise BagError(f"message on unknown channel {cid}")
                found.append((pos, channels[cid], log_time))
            elif op == Opcode.SCHEMA:
                s = Schema.read(ReadDataStream(io.BytesIO(data[body:body + length])))
                schemas[s.id] = s
            elif op == Opcode.CHANNEL:
                c = Channel.read(ReadDataStream(io.BytesIO(data[body:body + length])))
                channels[c.id] = self._global_channel(fi, c, schemas.get(c.schema_id))
            pos = body + length
        return found

    def _add(self, fi: int, chunk: int, found: list[tuple[int, int, int]],
             info: FileInfo) -> None:
        for off, g, t in found:
            self.entries.append(Entry(g, t, fi, chunk, off))
            self.channels[g].count += 1
        info.messages += len(found)

    # -- reading ----------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.entries)

    def topics(self) -> list[str]:
        """Topics in the order of their first message."""
        seen: dict[str, None] = {}
        firsts = {}
        for e in self.entries:
            if e.channel not in firsts:
                firsts[e.channel] = True
                seen.setdefault(self.channels[e.channel].topic, None)
        return list(seen)

    def _cache_put(self, key: tuple[int, int], data: bytes) -> None:
        self._cache[key] = data
        self._cache.move_to_end(key)
        while len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)

    def _chunk(self, fi: int, offset: int) -> bytes:
        key = (fi, offset)
        data = self._cache.get(key)
        if data is not None:
            self._cache.move_to_end(key)
            return data
        f = self._stream(fi)
        f.seek(offset)
        _, length = _HEAD.unpack(f.read(_HEAD.size))
        chunk = Chunk.read(ReadDataStream(io.BytesIO(f.read(length))))
        data = _decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
        self._cache_put(key, data)
        return data

    def raw(self, i: int) -> Message:
        """The MCAP message record of entry ``i`` (undecoded)."""
        e = self.entries[i]
        if e.chunk < 0:                     # a top-level message record (unchunked file)
            f = self._stream(e.file)
            f.seek(e.offset)
            head = f.read(_HEAD.size)
            _, length = _HEAD.unpack(head)
            data, e = head + f.read(length), e._replace(offset=0)
        else:
            data = self._chunk(e.file, e.chunk)
        _, length = _HEAD.unpack_from(data, e.offset)
        start = e.offset + _HEAD.size
        return Message.read(ReadDataStream(io.BytesIO(data[start:start + length])), length)

    def read(self, i: int) -> Record:
        """Entry ``i`` decoded to the value it holds (see :mod:`bvs.record.codec`)."""
        e = self.entries[i]
        ch = self.channels[e.channel]
        m = self.raw(i)
        decoded = None
        if ch.message_encoding == "cdr" and ch.schema is not None:
            decoded = self._ros2_decoder(e.channel)(m.data)
        try:
            value = codec.decode(ch.schema_name, ch.message_encoding, m.data, decoded)
        except (codec.CodecError, ValueError, KeyError) as exc:
            raise BagError(f"{self.files[e.file].name}: message {i} on {ch.topic}: "
                           f"{exc}") from None
        return Record(ch.topic, m.log_time, m.publish_time, m.sequence, value)

    def _ros2_decoder(self, g: int) -> Any:
        dec = self._decoders.get(g)
        if dec is None:
            from mcap_ros2.decoder import DecoderFactory

            ch = self.channels[g]
            # a factory per channel: it caches by schema id, which split files reuse
            dec = DecoderFactory().decoder_for(ch.message_encoding, ch.schema)
            if dec is None:
                raise BagError(f"{ch.topic}: no ROS 2 decoder for schema {ch.schema_name!r}")
            self._decoders[g] = dec
        return dec

    def __iter__(self):
        for i in range(len(self.entries)):
            yield self.read(i)

    @property
    def start_time(self) -> int | None:
        return min((e.log_time for e in self.entries), default=None)

    @property
    def end_time(self) -> int | None:
        return max((e.log_time for e in self.entries), default=None)

    def close(self) -> None:
        for s in self._streams.values():
            s.close()
        self._streams.clear()
        self._cache.clear()

    def __enter__(self) -> Bag:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
