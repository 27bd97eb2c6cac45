"""Time and identity on connectors: round, capture stamp and sequence travel with
every value, through pools as the value does, and are passed on by modules that
set none."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import bvs
from bvs.connector import InputPort, Meta, OutputPort
from bvs.testing import feed, listen
from tests.support.framework import write_conf

LIBS = {
    "StampSrc": '''
        import bvs

        class StampSrc(bvs.Module):
            """Send the round number, stamped 1000 * round + 7."""
            out = bvs.Output(int)

            def execute(self):
                r = self.info.round
                self.out.send(r, stamp=1000 * r + 7)
    ''',
    "Pass": '''
        import bvs

        class Pass(bvs.Module):
            """Forward its input without a stamp (so the stamp is passed on)."""
            inValue = bvs.Input(object, name="in")
            out = bvs.Output(object)

            def execute(self):
                v = self.inValue.receive()
                if v is None:
                    return bvs.Status.NOINPUT
                self.out.send(v)
    ''',
    "MetaRec": '''
        import bvs

        class MetaRec(bvs.Module):
            """Record (round, value, meta) of every received value."""
            inValue = bvs.Input(object, name="in")

            def setup(self):
                self.seen = []

            def execute(self):
                v = self.inValue.receive()
                if v is not None:
                    self.seen.append((self.info.round, v, self.inValue.meta))
    ''',
}


def _system(tmp_path, body, parallelism="none"):
    conf = write_conf(tmp_path, f"parallelism = {parallelism}\n" + body)
    for name, src in LIBS.items():
        (tmp_path / "mods" / f"{name}.py").write_text(textwrap.dedent(src), encoding="utf-8")
    return bvs.BVS(config=conf, log=False)


CHAIN = ("modules = s(StampSrc)\nmodules += {p}p(Pass).in(s.out)\n"
         "modules += {p}r(MetaRec).in(p.out)\n")


def test_stamp_round_and_seq_travel_through_one_pool(tmp_path):
    with _system(tmp_path, CHAIN.format(p="")) as s:
        s.step(5)
        seen = s.module("r").seen
    assert [v for _, v, _ in seen] == [0, 1, 2, 3, 4]
    for rnd, v, meta in seen:
        assert rnd == v and meta == Meta(round=v, stamp=1000 * v + 7, seq=v + 1)


def test_cross_pool_reader_gets_the_metadata_of_the_value_it_gets(tmp_path):
    for _ in range(3):  # whatever the thread timing
        with _system(tmp_path, CHAIN.format(p="[x]"), parallelism="any") as s:
            s.step(3)
            s.run(rounds=20)
            seen = s.module("r").seen
        assert len(seen) == 22 and seen[0][:2] == (1, 0)
        for rnd, v, meta in seen:
            # p (pool x) got s's value of the previous round with that value's stamp,
            # never a newer one's, and passed it on in the round it sent it
            assert rnd == v + 1 and meta == (v + 1, 1000 * v + 7, v + 1)
        direct = "modules = s(StampSrc)\nmodules += [x]r(MetaRec).in(s.out)\n"
        with _system(tmp_path, direct, parallelism="any") as s:
            s.run(rounds=20)
            seen = s.module("r").seen
        assert len(seen) == 19
        for rnd, v, meta in seen:   # the committed slot: the value's own metadata
            assert rnd == v + 1 and meta == (v, 1000 * v + 7, v + 1)


def test_explicit_stamp_and_per_output_sequence():
    out = OutputPort("out")
    inp = InputPort("in")
    inp.source = out
    out.send("a", stamp=5)
    out.send("b", stamp=3)
    assert inp.receive() == "b"
    assert (inp.stamp, inp.seq, inp.round) == (3, 2, 0)
    assert inp.receive() is None and inp.stamp == 3   # metadata of the last value received
    other = OutputPort("other")
    other.send("x", stamp=1)
    assert other.meta.seq == 1                        # sequences are per output


def test_pass_on_uses_the_newest_stamp_received_this_round():
    class Join(bvs.Module):
        inA = bvs.Input(int)
        inB = bvs.Input(int)
        out = bvs.Output(int)

        def execute(self):
            a, b = self.inA.receive(), self.inB.receive()
            self.out.send((a or 0) + (b or 0))

    class Info:
        round = 0

    info = Info()
    m = Join("j", info=info)
    a, b = feed(m, "inA"), feed(m, "inB")
    sink = listen(m, "out")
    a.send(1, stamp=50)
    b.send(2, stamp=90)
    m.execute()
    assert sink.receive() == 3 and sink.stamp == 90 and sink.round == 0
    info.round = 1                  # b's value of round 0 is not "received this round"
    a.send(10, stamp=60)
    m.execute()
    assert sink.receive() == 10 and sink.stamp == 60 and sink.round == 1
    info.round = 2                  # nothing received: the time of the send
    before = __import__("time").time_ns()
    m.execute()
    assert sink.receive() == 0 and sink.stamp >= before


def test_values_stay_zero_copy_and_read_only():
    out = OutputPort("out")
    inp = InputPort("in")
    inp.source = out
    arr = np.zeros((2, 3))
    out.send(arr, stamp=1)
    got = inp.receive()
    assert got is arr and not got.flags.writeable
    with pytest.raises(ValueError):
        got[0, 0] = 1


def test_committed_slot_as_the_control_assigns_it():
    out = OutputPort("out")
    inp = InputPort("in")
    inp.source, inp.cross_pool = out, True
    out.send("v1", stamp=11)
    out.committed = (out.value, out.version)        # what the control does at the barrier
    out.send("v2", stamp=22)                        # the writer's next round, not committed
    assert inp.receive() == "v1" and inp.stamp == 11 and inp.seq == 1
    assert out.committed == ("v1", 1)
    out.commit()
    assert inp.receive() == "v2" and inp.stamp == 22
