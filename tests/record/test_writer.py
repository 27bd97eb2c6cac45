"""BagWriter's chunks, splitting and QueuedWriter's bounded queue."""

from __future__ import annotations

import shutil
import threading

import numpy as np
import pytest

from bvs.record import Bag, BagWriter, QueuedWriter, RecordError, files_of, split_path


def _snapshot(path, tmp_path, name="snap.mcap"):
    """What a crash right now would leave: the bytes on disk, copied."""
    dst = tmp_path / name
    shutil.copyfile(path, dst)
    return Bag(dst)


def test_closed_chunks_are_on_disk_while_the_writer_runs(tmp_path):
    path = tmp_path / "live.mcap"
    w = BagWriter(path, chunk_bytes=1000)
    for i in range(30):
        w.write("src/out", np.full(100, i, np.int32), log_time=i)   # 400 B + header each
        snap = _snapshot(path, tmp_path)
        # every message up to the last closed chunk (at most 2 in the open one)
        assert [r.value[0] for r in snap] == list(range(len(snap)))
        assert i + 1 - 2 <= len(snap) <= i + 1
        snap.close()
    w.close()
    bag = Bag(path)
    assert len(bag) == 30 and bag.info[0].complete and bag.info[0].chunks >= 10


def test_a_chunk_closes_after_chunk_seconds(tmp_path):
    now = [0.0]
    path = tmp_path / "t.mcap"
    w = BagWriter(path, chunk_bytes=1 << 30, chunk_seconds=0.5, clock=lambda: now[0])
    w.write("a", 1, log_time=1)
    now[0] = 0.4
    w.tick()
    assert len(_snapshot(path, tmp_path)) == 0      # still open
    now[0] = 0.5
    w.tick()                                        # what the writer thread does when idle
    assert [r.value for r in _snapshot(path, tmp_path)] == [1]
    w.close()


def test_split_by_size(tmp_path):
    path = tmp_path / "walk.mcap"
    with BagWriter(path, compression="none", chunk_bytes=2000, split_size=6000) as w:
        for i in range(40):
            w.write("cam/out1", np.full(250, i, np.int32), log_time=i * 1000)
    files = files_of(path)
    assert files == [split_path(path, i) for i in range(len(files))] and len(files) >= 4
    assert not path.exists()
    for f in files:
        one = Bag(f)
        assert one.info[0].complete and one.channels[0].topic == "cam/out1"
        assert f.stat().st_size <= 6000 + 2000 + 1500   # limit + one chunk + summary
    bag = Bag(path)                                     # the split set as one recording
    assert [r.value[0] for r in bag] == list(range(40))


def test_split_by_duration(tmp_path):
    path = tmp_path / "d.mcap"
    with BagWriter(path, split_duration=1.0) as w:
        for i in range(10):
            w.write("x", i, log_time=int(i * 0.25e9))   # 4 messages a second
    assert [len(Bag(f)) for f in files_of(path)] == [4, 4, 2]
    assert [r.log_time for r in Bag(path)] == [int(i * 0.25e9) for i in range(10)]


def test_bad_parameters_are_refused(tmp_path):
    for kw, msg in [({"compression": "gzip"}, "compression"), ({"chunk_bytes": 0}, "chunk"),
                    ({"split_size": -1}, "split"), ({"quality": 0}, "quality"),
                    ({"image_encoding": "webp"}, "image encoding")]:
        with pytest.raises(RecordError, match=msg):
            BagWriter(tmp_path / "b.mcap", **kw)
    (tmp_path / "afile").write_text("x")
    with pytest.raises(RecordError, match="cannot write"):
        BagWriter(tmp_path / "afile" / "b.mcap")


class _SlowWriter:
    """Stands in for a BagWriter on a disk that stalls until released."""

    def __init__(self, tmp_path):
        self.path = tmp_path / "slow.mcap"
        self.chunk_seconds = 1.0
        self.release = threading.Event()
        self.written = []
        self.stats = "stats"

    def write(self, topic, value, stamp, seq):
        self.release.wait(10)
        self.written.append(value)

    def tick(self):
        pass

    def close(self):
        pass


def test_queue_overflow_is_counted_and_nothing_blocks(tmp_path):
    slow = _SlowWriter(tmp_path)
    q = QueuedWriter(slow, maxsize=3)
    results = [q.put("t", i, i) for i in range(10)]
    # one value may already be in the writer's hands, 3 wait; the rest are dropped
    assert q.dropped == results.count(False) and q.dropped >= 6
    slow.release.set()
    assert q.close() == "stats"
    assert len(slow.written) == 10 - q.dropped and slow.written == sorted(slow.written)


def test_a_writer_error_is_reported_by_put_and_close(tmp_path):
    class Broken(_SlowWriter):
        def write(self, *a):
            raise OSError(28, "No space left on device")

    q = QueuedWriter(Broken(tmp_path))
    q.put("t", 1, 1)
    q._thread.join(5)
    with pytest.raises(RecordError, match="No space left"):
        q.put("t", 2, 2)
    with pytest.raises(RecordError, match="No space left"):
        q.close()


def test_queued_writer_writes_everything_in_order(tmp_path):
    path = tmp_path / "q.mcap"
    q = QueuedWriter(BagWriter(path, compression="zstd"), maxsize=1000)
    for i in range(200):
        assert q.put(f"m/out{i % 3}", np.full(10, i), stamp=i, seq=i // 3 + 1)
    stats = q.close()
    assert stats.messages == 200 and q.dropped == 0
    bag = Bag(path)
    assert [r.log_time for r in bag] == list(range(200))
    assert [r.sequence for r in bag][:6] == [1, 1, 1, 2, 2, 2]
    assert bag.topics() == ["m/out0", "m/out1", "m/out2"]


def test_the_writer_thread_closes_an_idle_chunk(tmp_path):
    import time

    path = tmp_path / "idle.mcap"
    q = QueuedWriter(BagWriter(path, chunk_seconds=0.05), maxsize=10)
    q.put("a", 7, stamp=1)          # then nothing more: the thread's tick closes the chunk
    deadline = time.monotonic() + 30
    while True:
        snap = _snapshot(path, tmp_path)
        if len(snap):
            break
        assert time.monotonic() < deadline, "the open chunk never reached the disk"
        time.sleep(0.02)
    assert [r.value for r in snap] == [7] and not snap.info[0].complete
    q.close()
    assert Bag(path).info[0].complete
