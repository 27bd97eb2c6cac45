"""Recorder: one channel per input named after the connected output, stamps as log
times, sequences kept, drops counted and reported."""

from __future__ import annotations

import logging
import textwrap

import numpy as np
import pytest

import bvs
from bvs.errors import ModuleConfigError
from bvs.modules.Recorder import Recorder
from bvs.record import Bag, QueuedWriter
from bvs.testing import feed

SRC = '''
    import numpy as np
    import bvs

    class Pair(bvs.Module):
        """uint8 stereo pair + float32 map + a dict per round, stamped 10 Hz."""
        outL = bvs.Output(np.ndarray)
        outR = bvs.Output(np.ndarray)
        outD = bvs.Output(np.ndarray)
        outInfo = bvs.Output(object)

        def execute(self):
            r = self.info.round
            t = 5_000_000_000 + r * 100_000_000
            self.outL.send(np.full((4, 6), r, np.uint8), stamp=t)
            self.outR.send(np.full((4, 6, 3), r, np.uint8), stamp=t)
            self.outD.send(np.full((4, 6), r / 4, np.float32))        # stamp passed on? no
            if r % 2 == 0:
                self.outInfo.send({"round": r}, stamp=t + 1)
'''


def _run(tmp_path, rec_opts="", rounds=5):
    mods = tmp_path / "mods"
    mods.mkdir(exist_ok=True)
    (mods / "Pair.py").write_text(textwrap.dedent(SRC), encoding="utf-8")
    out = tmp_path / "rec.mcap"
    conf = tmp_path / "r.conf"
    conf.write_text(textwrap.dedent(f"""\
        [bvs]
        modulePath = {mods}
        modules = cam(Pair)
        modules += rec(Recorder).in1(cam.outL).in2(cam.outR).in3(cam.outD).in4(cam.outInfo)
        [rec]
        numNodes = 4
        file = {out}
        """) + textwrap.dedent(rec_opts), encoding="utf-8")
    with bvs.BVS(config=conf, log=False) as s:
        s.step(rounds)
    return out


def test_channels_types_stamps_and_sequences(tmp_path):
    bag = Bag(_run(tmp_path))
    assert bag.topics() == ["cam/outL", "cam/outR", "cam/outD", "cam/outInfo"]
    kinds = {c.topic: c.schema_name for c in bag.channels}
    assert kinds == {"cam/outL": "foxglove.RawImage", "cam/outR": "foxglove.RawImage",
                     "cam/outD": "bvs.NDArray", "cam/outInfo": "bvs.Value"}
    by = {}
    for r in bag:
        by.setdefault(r.topic, []).append(r)
    for t in ("cam/outL", "cam/outR"):
        assert [r.log_time for r in by[t]] == [5_000_000_000 + i * 100_000_000 for i in range(5)]
        assert [r.sequence for r in by[t]] == [1, 2, 3, 4, 5]
        assert [int(r.value.flat[0]) for r in by[t]] == [0, 1, 2, 3, 4]
    # a source that sets no stamp gets its send time: after the explicit ones, increasing
    d_times = [r.log_time for r in by["cam/outD"]]
    assert d_times == sorted(d_times) and d_times[0] > 5_000_000_000 + 10**18 // 10**9
    assert [r.value for r in by["cam/outInfo"]] == [{"round": 0}, {"round": 2}, {"round": 4}]
    assert [r.sequence for r in by["cam/outInfo"]] == [1, 2, 3]
    assert by["cam/outD"][3].value.dtype == np.float32 and by["cam/outD"][3].value[0, 0] == 0.75


@pytest.mark.parametrize("opts", ["compression = zstd\nimageEncoding = png\n",
                                  "compression = none\n"])
def test_options_reach_the_file(tmp_path, opts):
    bag = Bag(_run(tmp_path, opts))
    comp = "zstd" if "zstd" in opts else "none"
    assert bag.info[0].compression == {comp}
    if "png" in opts:
        assert {c.schema_name for c in bag.channels if c.topic == "cam/outL"} == {
            "foxglove.CompressedImage"}
        assert np.array_equal(bag.read(0).value, np.zeros((4, 6), np.uint8))


def test_split_option(tmp_path):
    out = _run(tmp_path, "splitDuration = 0.2\n", rounds=5)
    assert not out.exists() and (tmp_path / "rec_0.mcap").exists()
    assert (tmp_path / "rec_1.mcap").exists() and len(Bag(out)) == 18
    assert all(i.complete for i in Bag(out).info)


def test_empty_file_option_is_refused():
    with pytest.raises(ModuleConfigError, match="module 'rec', option file: empty"):
        Recorder("rec").setup()


def test_dropped_values_are_counted_and_reported(tmp_path, caplog):
    import threading

    class Stalled:
        path = tmp_path / "stalled.mcap"
        chunk_seconds = 1.0
        stats = None

        def __init__(self):
            self.release = threading.Event()

        def write(self, *a):
            self.release.wait(10)

        def tick(self):
            pass

        def close(self):
            pass

    rec = Recorder("rec", file=str(tmp_path / "x.mcap"), queueSize=2)
    rec.setup()
    rec.queue.close()
    stalled = Stalled()
    rec.queue = QueuedWriter(stalled, maxsize=2)
    src = feed(rec, "in1")
    with caplog.at_level(logging.WARNING, logger="bvs.rec"):
        for i in range(8):
            src.send(i, stamp=i)
            assert rec.execute() == bvs.Status.OK
    assert rec.dropped >= 5 and "dropped so far" in caplog.text
    stalled.release.set()
    rec.queue.close = lambda: type("S", (), {"messages": 3, "files": ["x"], "rejected": 0})()
    with caplog.at_level(logging.WARNING, logger="bvs.rec"):
        rec.teardown()
    assert "were dropped" in caplog.text


def test_no_input_this_round_is_noinput(tmp_path):
    rec = Recorder("rec", file=str(tmp_path / "y.mcap"))
    rec.setup()
    feed(rec, "in1")
    assert rec.execute() == bvs.Status.NOINPUT
    rec.teardown()


def test_a_write_error_fails_the_next_round(tmp_path):
    from bvs.record import RecordError

    class Full:
        path = tmp_path / "full.mcap"
        chunk_seconds = 1.0

        def write(self, *a):
            raise OSError(28, "No space left on device")

        def tick(self):
            pass

        def close(self):
            pass

    rec = Recorder("rec", file=str(tmp_path / "z.mcap"))
    rec.setup()
    rec.queue.close()
    rec.queue = QueuedWriter(Full())
    src = feed(rec, "in1")
    src.send(1, stamp=1)
    rec.execute()
    rec.queue._thread.join(5)
    src.send(2, stamp=2)
    with pytest.raises(RecordError, match="No space left"):
        rec.execute()


def test_run_ends_non_zero_when_the_recorder_cannot_write(tmp_path, capsys):
    from bvs.cli.main import main

    (tmp_path / "afile").write_text("x")
    conf = tmp_path / "bad.conf"
    conf.write_text("[bvs]\nmodules = c(Counter)\nmodules += rec(Recorder).in1(c.out)\n"
                    f"[rec]\nfile = {tmp_path / 'afile' / 'x.mcap'}\n[c]\nlimit = 3\n")
    assert main(["run", str(conf), "--no-shell"]) != 0
    err = capsys.readouterr().err
    assert "cannot write" in err and "rec" in err
