"""A recording killed at any moment keeps every message of every finished chunk,
and the reader never returns anything corrupt."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from bvs.cli.cmd_bag import recover
from bvs.record import Bag, BagWriter

CHILD = textwrap.dedent('''
    import os, random, sys
    import numpy as np
    from bvs.record import BagWriter

    path, log, compression, seed = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    rng = random.Random(seed)
    w = BagWriter(path, compression=compression, chunk_bytes=20000, chunk_seconds=0.05)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    os.write(fd, b"started\\n")
    i = 0
    while True:
        size = rng.choice((1, 50, 3000, 40000))
        value = np.full(size, i, np.int32) if i % 4 else {"i": i, "pad": "x" * rng.randrange(500)}
        w.write(f"m/out{i % 3}", value, log_time=1_000_000 + i, seq=i + 1)
        i += 1
        if rng.random() < 0.2:
            w.flush()
        if w._chunk_open_since is None:     # a chunk just closed: it is in the kernel now
            os.write(fd, b"%d\\n" % i)
''')


def _index(r):
    v = r.value
    return v["i"] if isinstance(v, dict) else int(v[0])


def _check_prefix(bag, at_least):
    """Messages 0..n-1 in order, each intact; n >= the count the child saw finished."""
    got = [(_index(r), r.log_time, r.sequence, r.topic) for r in bag]
    n = len(got)
    assert n >= at_least
    assert got == [(i, 1_000_000 + i, i + 1, f"m/out{i % 3}") for i in range(n)]
    for r in bag:
        if not isinstance(r.value, dict):
            assert (r.value == r.value[0]).all()


def _sigkill_when(child: subprocess.Popen, ready, file, pause: float) -> None:
    """SIGKILL ``child`` ``pause`` seconds after ``ready(file)`` first holds (which it must
    within 60 s, the child still running); the child is reaped in any case."""
    try:
        deadline = time.monotonic() + 60
        while not ready(file):
            assert child.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
        time.sleep(pause)
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.wait(10)


@pytest.mark.parametrize("compression", ["lz4", "zstd", "none"])
def test_sigkill_at_random_moments(tmp_path, compression):
    rng = random.Random(11)
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    for k in range(3):                       # several kills per compression, bounded
        path, log = tmp_path / f"k{k}.mcap", tmp_path / f"k{k}.log"
        child = subprocess.Popen([sys.executable, str(script), str(path), str(log),
                                  compression, str(k)])
        _sigkill_when(child, lambda f: f.exists() and f.read_text().count("\n") >= 2, log,
                      rng.uniform(0.0, 0.6))
        lines = log.read_text().split()[1:]
        finished = int(lines[-1]) if lines else 0
        bag = Bag(path)
        assert not bag.info[0].complete
        _check_prefix(bag, finished)
        out = tmp_path / f"k{k}.recovered.mcap"
        r = recover(path, out)
        assert r["messages"] == len(bag)
        fixed = Bag(out)
        assert fixed.info[0].complete
        _check_prefix(fixed, len(bag))


def _small_file(tmp_path, compression):
    path = tmp_path / "s.mcap"
    with BagWriter(path, compression=compression, chunk_bytes=300) as w:
        for i in range(25):
            w.write(f"m/out{i % 3}", np.full(20 + i, i, np.int32) if i % 4 else {"i": i},
                    log_time=1_000_000 + i, seq=i + 1)
    return path.read_bytes()


@pytest.mark.parametrize("compression", ["lz4", "zstd", "none"])
def test_every_cut_gives_a_clean_prefix(tmp_path, compression):
    data = _small_file(tmp_path, compression)
    cut = tmp_path / "cut.mcap"
    counts = []
    for n in range(8, len(data) + 1, 7):
        cut.write_bytes(data[:n])
        with Bag(cut) as bag:
            _check_prefix(bag, 0)
            counts.append(len(bag))
    assert counts == sorted(counts) and counts[-1] == 25 and counts[0] == 0


def test_a_damaged_chunk_ends_the_readable_prefix(tmp_path):
    data = bytearray(_small_file(tmp_path, "none"))
    full = Bag(tmp_path / "s.mcap")
    second = sorted({e.chunk for e in full.entries})[1]
    first_count = sum(1 for e in full.entries if e.chunk < second)
    data[second + 60] ^= 0xFF                  # a byte inside the second chunk's messages
    end = data.rfind(b"\x89MCAP0\r\n")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data[:end - 200]))   # and no summary, as after a crash
    with Bag(bad) as bag:
        assert len(bag) == first_count
        _check_prefix(bag, first_count)


def test_not_an_mcap_file(tmp_path):
    from bvs.record import BagError
    p = tmp_path / "x.mcap"
    p.write_bytes(b"hello world")
    with pytest.raises(BagError, match="not an MCAP file"):
        Bag(p)


def test_sigkill_of_bvs_run_with_a_recorder(tmp_path):
    """The whole path: `bvs run` with a Recorder (queue, writer thread) killed mid-run."""
    rng = random.Random(5)
    conf = tmp_path / "rec.conf"
    for k in range(2):
        out = tmp_path / f"run{k}.mcap"
        conf.write_text("[bvs]\nmodules = c(Counter)\nmodules += rec(Recorder).in1(c.out)\n"
                        f"[rec]\nfile = {out}\nchunkDuration = 0.05\nqueueSize = 100000\n")
        child = subprocess.Popen([sys.executable, "-m", "bvs.cli.main", "run", str(conf),
                                  "--no-shell"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
        _sigkill_when(child, lambda f: f.exists() and f.stat().st_size > 2000, out,
                      rng.uniform(0.05, 0.5))
        with Bag(out) as bag:
            values = [r.value for r in bag]
            assert bag.topics() == ["c/out"] and not bag.info[0].complete
            assert len(values) > 0 and values == list(range(len(values)))
            seqs = [r.sequence for r in bag]
            assert seqs == list(range(1, len(values) + 1))


def test_files_without_chunks_or_message_indexes(tmp_path):
    """Other writers may write no chunks, or chunks without message indexes."""
    from mcap.writer import IndexType, Writer

    for name, kw in (("flat", {"use_chunking": False}), ("noindex", {"index_types":
                                                                     IndexType.NONE})):
        path = tmp_path / f"{name}.mcap"
        with open(path, "wb") as f:
            w = Writer(f, chunk_size=200, **kw)
            w.start()
            sid = w.register_schema("bvs.Value", "jsonschema", b"{}")
            cid = w.register_channel("x", "json", sid)
            for i in range(20):
                w.add_message(cid, log_time=i, publish_time=i, data=b'{"i": %d}' % i,
                              sequence=i)
            w.finish()
        with Bag(path) as bag:
            assert [r.value["i"] for r in bag] == list(range(20)), name
            assert [bag.read(i).value["i"] for i in (19, 3)] == [19, 3]
