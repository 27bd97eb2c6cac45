"""bvs.tap: BVS.tap() observers (values, rounds, waiting, closing) and that taps never
change the data flow; BVS.system_description()."""

from __future__ import annotations

import json
import textwrap
import threading
import time

import numpy as np
import pytest

import bvs
from bvs.tap import Tap
from tests.support.framework import system, write_conf

CHAIN = ("modules = s(Src)\nmodules += {p1}t(Twice).inValue(s.out)\n"
         "modules += {p2}r(Rec).in(t.out)\n")

ARRAYS = '''
import numpy as np
import bvs

class Arrays(bvs.Module):
    out = bvs.Output(np.ndarray)

    def execute(self):
        self.out.send(np.full((4, 5), self.info.round, np.float32))
'''


def test_latest_gives_round_and_value_of_the_last_committed_value(tmp_path):
    with system(tmp_path, CHAIN.format(p1="", p2="")) as s:
        ts, tt = s.tap("s", "out"), s.tap("t", "out")
        assert ts.latest() == (None, None) and ts.sample() is None and ts.seq == 0
        s.step(3)
        assert ts.latest() == (2, 3) and tt.latest() == (2, 6)
        smp = tt.sample()
        assert (smp.round, smp.value, smp.seq) == (2, 6, 3)
        assert smp.stamp == s.module("t").out.stamp
        s.step()
        assert tt.latest() == (3, 8)


def test_a_tap_made_after_some_rounds_sees_the_last_value_at_once(tmp_path):
    with system(tmp_path, CHAIN.format(p1="", p2="")) as s:
        s.step(5)
        assert s.tap("t", "out").latest() == (4, 10)


def test_no_copy_the_value_is_the_object_sent(tmp_path):
    path = write_conf(tmp_path, "modules = a(Arrays)\n")
    (tmp_path / "mods" / "Arrays.py").write_text(ARRAYS)
    with bvs.BVS(config=path, log=False) as s:
        tap = s.tap("a", "out")
        s.step(2)
        rnd, value = tap.latest()
        assert rnd == 1 and value is s.module("a").out.value
        assert not value.flags.writeable and value[0, 0] == 1


def test_cross_pool_rounds_are_the_rounds_values_were_sent_in(tmp_path):
    with system(tmp_path, "parallelism = force\n" + CHAIN.format(p1="", p2="")) as s:
        tap = s.tap("t", "out")
        s.step(4)
        # t reads s one round late: in round r it doubles s's value of round r - 1 (= r)
        assert tap.latest() == (3, 6)
        assert s.module("r").seen[-1] == (3, 4)   # r, one pool further, sees round 2's


def test_wait_next_while_running_in_the_background(tmp_path):
    with system(tmp_path, "parallelism = force\n" + CHAIN.format(p1="", p2="")) as s:
        tap = s.tap("t", "out")
        got, last = [], 0
        s.run(block=False)
        try:
            while len(got) < 20:
                smp = tap.sample_after(last, timeout=10)
                assert smp is not None, "no new value within 10 s"
                got.append((smp.round, smp.value, smp.seq))
                last = smp.seq
        finally:
            s.pause()
        assert all(v == 2 * r for r, v, _ in got)          # never a torn (round, value)
        assert [q for _, _, q in got] == sorted({q for _, _, q in got})
        assert tap.wait_next(timeout=0.05) is None          # paused: nothing new
        r = s.info.round
        s.step()
        assert tap.wait_next(timeout=0, after=got[-1][2]) is not None
        assert tap.latest()[0] == r


def test_wait_next_returns_a_newer_value_only(tmp_path):
    with system(tmp_path, CHAIN.format(p1="", p2="")) as s:
        tap = s.tap("s", "out")
        s.step(2)
        assert tap.wait_next(timeout=0.01) is None          # 2 is already committed
        assert tap.wait_next(timeout=0, after=1) == (1, 2)
        out = []
        t = threading.Thread(target=lambda: out.append(tap.wait_next(timeout=10)))
        t.start()
        while not tap._waiting:                              # the waiter is parked
            t.join(0.01)
        s.step()
        t.join(10)
        assert out == [(2, 3)]


def test_close_detaches_and_wakes_waiters(tmp_path):
    with system(tmp_path, CHAIN.format(p1="", p2="")) as s:
        a, b = s.tap("s", "out"), s.tap("t", "out")
        assert len(s.control.observers) == 2
        out = []
        t = threading.Thread(target=lambda: out.append(a.wait_next(timeout=10)))
        t.start()
        while not a._waiting:
            t.join(0.01)
        a.close()
        t.join(10)
        assert out == [None] and s.control.observers == [b._capture]
        s.step(2)
        assert a.latest() == (None, None) and b.latest() == (1, 4)
        with b:
            pass
        assert s.control.observers == [] and b.closed
        b.close()                                            # idempotent


def test_taps_attach_and_detach_between_rounds_of_a_running_system(tmp_path):
    with system(tmp_path, "parallelism = force\n" + CHAIN.format(p1="", p2="")) as s:
        s.run(block=False)
        try:
            tap = s.tap("s", "out")                           # queued, applied at a barrier
            assert tap.wait_next(timeout=10) is not None
            tap.close()
            assert s.control.observers == []
        finally:
            s.pause()


def test_unknown_module_or_output(tmp_path):
    with system(tmp_path, CHAIN.format(p1="", p2="")) as s:
        with pytest.raises(bvs.BVSError, match="no module 'x'"):
            s.tap("x", "out")
        with pytest.raises(bvs.BVSError, match="module 't' has no output 'ou'; outputs: out"):
            s.tap("t", "ou")
        assert s.control.observers == []


def _run_and_record(tmp_path, parallelism, with_taps, rounds=30):
    body = f"parallelism = {parallelism}\n" + CHAIN.format(p1="", p2="")
    with system(tmp_path, body) as s:
        taps, seen = [], []
        if with_taps:
            taps = [s.tap("s", "out"), s.tap("t", "out")]
        for i in range(rounds // 3):
            s.step()
            seen.append((s.module("s").out.value, s.module("t").out.value))
            if with_taps and i == 3:
                taps.append(s.tap("t", "out"))                # attached mid-run
            if with_taps and i == 6:
                taps.pop(0).close()                           # and one removed
        s.run(rounds=rounds - rounds // 3)                    # and rounds run in one go
        seen.append((s.module("s").out.value, s.module("t").out.value))
        return s.module("r").seen, seen


@pytest.mark.parametrize("parallelism", ["none", "force"])
def test_taps_do_not_change_the_data_flow(tmp_path, parallelism):
    plain = _run_and_record(tmp_path / "a", parallelism, False)
    tapped = _run_and_record(tmp_path / "b", parallelism, True)
    assert tapped == plain
    rec, _ = plain
    if parallelism == "none":
        assert rec == [(r, 2 * (r + 1)) for r in range(30)]
    else:
        assert rec[:2] == [(0, None), (1, None)] and rec[2] == (2, 2)


def test_system_description_is_json_with_graph_pools_options_and_statistics(tmp_path):
    body = "parallelism = any\n" + textwrap.dedent("""\
        modules = s(Src)
        modules += +t(Twice).inValue(s.out)
        modules += r(Rec).in(t.out)
        [s]
        limit = 7
        """)
    with system(tmp_path, body) as s:
        s.step(2)
        d = json.loads(json.dumps(s.system_description()))
    assert d["round"] == 2 and d["state"] == "idle" and not d["running"]
    assert [m["id"] for m in d["modules"]] == ["s", "t", "r"]
    assert d["pools"] == {"main": ["s", "r"], "t": ["t"]}
    assert {(c["from"], c["output"], c["to"], c["input"], c["cross_pool"])
            for c in d["connections"]} == {("s", "out", "t", "inValue", True),
                                           ("t", "out", "r", "in", True)}
    src = d["modules"][0]
    assert src["library"] == "Src" and src["pool"] == "main" and src["section"] == "s"
    assert src["outputs"]["out"]["type"] == "int" and src["outputs"]["out"]["readers"] == [
        "t.inValue"]
    limit = {o["name"]: o for o in src["options"]}["limit"]
    assert limit["type"] == "int" and limit["value"] == 7 and limit["default"] == 0
    assert limit["doc"].startswith("values before SHUTDOWN") and limit["mutable"]
    on_error = {o["name"]: o for o in src["options"]}["onError"]
    assert on_error["choices"] == ["skip", "unload", "shutdown"]
    st = d["statistics"]
    assert st["round"] == 2 and set(st["modules"]) == {"s", "t", "r"}
    assert st["modules"]["s"]["rounds"] == 2 and "mean_ms" in st["modules"]["s"]
    assert st["slowest"] in {"s", "t", "r"} and set(st["pools"]) >= {"main", "t"}


def test_jsonable_numbers_and_objects():
    from bvs.tap import jsonable

    assert jsonable({"a": (1, np.float32(2.5)), 3: float("nan"), "o": object}) == {
        "a": [1, 2.5], "3": "nan", "o": str(object)}


STUCK = '''
import threading
import bvs

GATE = threading.Event()

class Stuck(bvs.Module):
    out = bvs.Output(int)

    def execute(self):
        GATE.wait(30)
        self.out.send(self.info.round)
'''


def test_a_tap_not_attached_in_time_is_withdrawn(tmp_path):
    import sys

    from bvs.tap import TapTimeout

    path = write_conf(tmp_path, "modules = x(Stuck)\n")
    (tmp_path / "mods" / "Stuck.py").write_text(STUCK)
    with bvs.BVS(config=path, log=False) as s:
        gate = sys.modules[type(s.module("x")).__module__].GATE
        s.run(block=False)
        try:
            while not s.in_execute():
                time.sleep(0.01)
            with pytest.raises(TapTimeout, match=r"tap x\.out: not attached within 0\.2 s; "
                                                 r"modules in execute\(\): x"):
                Tap(s, "x", "out", timeout=0.2)
        finally:
            gate.set()
            s.pause()
        s.step()
        assert s.control.observers == []                  # the withdrawn attach never ran
        assert s.tap("x", "out").latest()[1] is not None
