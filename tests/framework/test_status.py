"""Status semantics (thesis 3.2.2): NOINPUT, FAIL, WAIT, DONE, SHUTDOWN, exceptions, onError."""

from __future__ import annotations

import logging

import pytest

import bvs
from tests.support.framework import system


def stats(s, mid):
    return s.info.modules[mid]


def test_noinput_counted_and_logged_at_debug(tmp_path, caplog):
    with system(tmp_path, "modules = t(Twice)\n") as s, caplog.at_level(logging.DEBUG):
        s.step(3)
        assert stats(s, "t").noinput == 3 and stats(s, "t").rounds == 3
    recs = [r for r in caplog.records if r.name == "bvs.t"]
    assert len(recs) == 3 and all(r.levelno == logging.DEBUG for r in recs)
    assert "no input in round 2" in recs[-1].getMessage()


def test_fail_logged_with_message_and_counted(tmp_path, caplog):
    body = "modules = m(Status)\n[m]\nscript = OK, FAILMSG, FAIL, WAIT, BOGUS\n"
    with system(tmp_path, body) as s, caplog.at_level(logging.WARNING):
        s.step(5)
        st = stats(s, "m")
        assert (st.fail, st.wait, st.noinput, st.exceptions) == (3, 1, 0, 0)
    msgs = [r.getMessage() for r in caplog.records if r.name == "bvs.m"]
    assert "FAIL in round 1: no pattern found in call 1" in msgs
    assert "FAIL in round 2: (no message)" in msgs  # not the message of round 1 again
    assert any("returned 42, not a bvs.Status" in m for m in msgs)


def test_done_unloads_and_tears_down(tmp_path):
    body = "modules = m(Status)\nmodules += r(Rec).in(m.out)\n[m]\nscript = OK, OK, DONE\n"
    with system(tmp_path, body) as s:
        m = s.module("m")
        s.step(5)
        assert "m" not in s.modules and m.calls == 3 and m.torn_down == 1
        assert s.module("r").seen == [(0, 0), (1, 1), (2, 2), (3, None), (4, None)]
        assert not s.module("r").inputs["in"].connected
    assert m.torn_down == 1  # quit does not tear it down a second time


def test_exception_caught_logged_with_traceback_and_skipped(tmp_path, caplog):
    body = "modules = m(Status)\nmodules += r(Rec).in(m.out)\n[m]\nscript = OK, RAISE, OK\n"
    with system(tmp_path, body) as s, caplog.at_level(logging.ERROR):
        s.step(4)
        assert stats(s, "m").exceptions == 1 and "m" in s.modules
        assert s.module("m").calls == 4
        assert [v for _, v in s.module("r").seen] == [0, 1, 2, 3]
    rec = [r for r in caplog.records if r.name == "bvs.m"]
    assert len(rec) == 1
    text = rec[0].getMessage()
    assert "Traceback (most recent call last)" in text and "RuntimeError: boom in call 1" in text
    assert "onError=skip" in text and "round 1" in text


def test_on_error_unload(tmp_path):
    body = "modules = m(Status)\n[m]\nscript = OK, RAISE\nonError = unload\n"
    with system(tmp_path, body) as s:
        m = s.module("m")
        s.step(4)
        assert "m" not in s.modules and m.calls == 2 and m.torn_down == 1
        assert s.info.round == 4


def test_on_error_shutdown(tmp_path):
    body = "modules = m(Status)\n[m]\nscript = OK, RAISE\nonError = shutdown\n"
    with system(tmp_path, body) as s:
        assert s.run() == 3  # round 1 raises; one further round for the one pool
        assert s.stopped and s.step(5) == 0 and s.run() == 0


def test_shutdown_single_pool_runs_one_further_round(tmp_path):
    body = "modules = m(Status)\n[m]\nscript = OK, OK, SHUTDOWN\n"
    with system(tmp_path, body) as s:
        assert s.run() == 4
        assert s.module("m").calls == 4 and s.stopped


@pytest.mark.parametrize("parallelism", ["none", "any", "force"])
def test_shutdown_drains_data_in_flight_to_the_last_module(tmp_path, parallelism):
    # Src sends 1..5, then returns SHUTDOWN; with force every module has its own pool,
    # so the last value needs two rounds to reach r.
    body = (f"parallelism = {parallelism}\nmodules = s(Src)\nmodules += t(Twice).inValue(s.out)\n"
            "modules += r(Rec).in(t.out)\n[s]\nlimit = 5\n")
    with system(tmp_path, body) as s:
        n = s.run()
        pools = {h.pool for h in s.modules.values()}
        assert s.stopped
        assert [v for _, v in s.module("r").seen if v is not None] == [2, 4, 6, 8, 10]
        # SHUTDOWN is returned in round 5; then one further round per pool with modules
        assert n == 6 + len(pools)


def test_shutdown_while_running_in_background(tmp_path):
    body = "modules = s(Src)\nmodules += +r(Rec).in(s.out)\n[s]\nlimit = 50\n"
    with system(tmp_path, body) as s:
        s.run(block=False)
        assert s.wait(timeout=20)
        assert s.stopped and s.info.round == 50 + 1 + 2
        assert [v for _, v in s.module("r").seen if v is not None] == list(range(1, 51))


BROKEN = """
import bvs

class Broken(bvs.Module):
    where = bvs.Option(str, "setup", "setup, teardown or init")

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        if self.where == "init":
            raise ValueError("bad constructor")

    def setup(self):
        if self.where == "setup":
            raise RuntimeError("cannot open the camera")

    def execute(self):
        pass

    def teardown(self):
        if self.where == "teardown":
            raise OSError("disk gone")
"""


@pytest.mark.parametrize("where, message", [
    ("setup", "module 'b' (Broken): setup failed: RuntimeError: cannot open the camera"),
    ("init", "module 'b' (Broken): constructor failed: ValueError: bad constructor"),
])
def test_setup_and_constructor_errors(tmp_path, where, message):
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "Broken.py").write_text(BROKEN)
    with pytest.raises(bvs.BVSError) as exc:
        system(tmp_path, f"modules = r(Rec), +b(Broken)\n[b]\nwhere = {where}\n")
    assert str(exc.value) == message


def test_teardown_errors_are_logged_not_raised(tmp_path, caplog):
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "Broken.py").write_text(BROKEN)
    s = system(tmp_path, "modules = b(Broken), r(Rec)\n[b]\nwhere = teardown\n")
    r = s.module("r")
    s.step()
    with caplog.at_level(logging.ERROR):
        s.quit()
    assert r.torn_down == 1
    assert any(rec.name == "bvs.b" and "teardown failed" in rec.getMessage() and rec.exc_info
               for rec in caplog.records)


EXITER = """
import sys
import bvs

class Exiter(bvs.Module):
    def setup(self):
        self.calls = 0

    def execute(self):
        self.calls += 1
        if self.calls == 2:
            sys.exit(3)
"""


@pytest.mark.parametrize("pool", ["", "+"])
def test_sys_exit_in_a_module_is_an_exception_not_a_hang(tmp_path, pool):
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "Exiter.py").write_text(EXITER)
    with system(tmp_path, f"modules = {pool}x(Exiter)\n") as s:
        assert s.step(4) == 4
        assert s.module("x").calls == 4 and s.info.modules["x"].exceptions == 1


@pytest.mark.parametrize("pool", ["", "+"])
def test_a_returned_array_is_a_fail_not_a_hang(tmp_path, pool, caplog):
    with system(tmp_path, f"modules = {pool}m(Status)\n[m]\nscript = ARRAY, OK\n") as s, \
            caplog.at_level(logging.ERROR):
        assert s.step(3) == 3
        assert s.info.modules["m"].fail == 1 and s.module("m").calls == 3
    assert any("returned ndarray, not a bvs.Status" in r.getMessage() for r in caplog.records)
