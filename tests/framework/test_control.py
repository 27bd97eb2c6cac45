"""Control (thesis 3.3.2, 3.2.6, 3.2.5): rounds, pools, determinism, info, logging."""

from __future__ import annotations

import logging
import threading
import time

import pytest

import bvs
from bvs import log as bvslog
from bvs.barrier import BarrierAborted, DynamicBarrier
from bvs.config import Config
from tests.support.framework import system

CHAIN = ("modules = s(Src)\nmodules += {p1}t(Twice).inValue(s.out)\n"
         "modules += {p2}r(Rec).in(t.out)\n")


def test_rounds_count_from_zero(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        assert s.info.round == 0
        assert s.step() == 1 and s.step(4) == 4
        assert s.module("s").sent == [1, 2, 3, 4, 5]  # round + 1, from round 0
        assert s.info.round == 5


@pytest.mark.parametrize("parallelism, pools", [
    ("none", {"s": "main", "t": "main", "r": "main"}),
    ("any", {"s": "main", "t": "tp", "r": "r"}),
    ("force", {"s": "s", "t": "tp", "r": "r"}),
])
def test_parallelism_and_pool_threads(tmp_path, parallelism, pools):
    body = f"parallelism = {parallelism}\n" + CHAIN.format(p1="[tp]", p2="+")
    with system(tmp_path, body) as s:
        assert {m: h.pool for m, h in s.modules.items()} == pools
        s.step(3)
        threads = s.module("r").threads
        assert len(threads) == 1
        (name,) = threads
        if pools["r"] == "main":
            assert name == threading.current_thread().name
        else:
            assert name == "bvs-pool-r"
        live = {t.name for t in threading.enumerate()}
        assert {f"bvs-pool-{p}" for p in set(pools.values()) - {"main"}} <= live
    live = {t.name for t in threading.enumerate()}
    assert not any(n.startswith("bvs-pool-") for n in live), "pool threads outlive quit"


def test_bad_parallelism(tmp_path):
    with pytest.raises(bvs.ConfigError, match="parallelism must be one of none, any, force"):
        system(tmp_path, "parallelism = some\n")


def _sequence(tmp_path, parallelism, p1="", p2="", rounds=40):
    body = f"parallelism = {parallelism}\n" + CHAIN.format(p1=p1, p2=p2)
    with system(tmp_path, body) as s:
        s.step(rounds // 2)
        s.run(rounds=rounds - rounds // 2)
        return s.module("r").seen


def test_deterministic_data_flow_up_to_the_documented_delay(tmp_path):
    rounds = 40
    plain = _sequence(tmp_path, "none", rounds=rounds)
    assert plain == [(r, 2 * (r + 1)) for r in range(rounds)]  # same round within a pool
    for _ in range(3):  # whatever the thread timing: the same sequences every time
        # one pool boundary (t and r together in pool x): one round late
        one = _sequence(tmp_path, "any", "[x]", "[x]", rounds)
        assert one == [(0, None)] + [(r + 1, v) for r, v in plain[:-1]]
        # two boundaries: two rounds late
        two = _sequence(tmp_path, "force", rounds=rounds)
        assert two == [(0, None), (1, None)] + [(r + 2, v) for r, v in plain[:-2]]
        # the same pool placement by hand
        assert _sequence(tmp_path, "any", "+", "[rp]", rounds) == two


def test_pools_added_and_removed_at_runtime(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        s.step(2)
        s.load_module("+r(Rec).in(s.out)")
        assert s.control.barrier.parties == 2
        s.step(3)
        assert s.module("r").seen == [(2, 2), (3, 3), (4, 4)]  # the previous round's value
        s.unload_module("r")
        assert s.control.barrier.parties == 1 and "r" not in s.control.pools
        assert s.step(2) == 2


def test_min_round_time_caps_the_rate(tmp_path, monkeypatch):
    # The cap is checked through the sleeps the control asks for, not the wall clock.
    import bvs.control

    slept = []
    monkeypatch.setattr(bvs.control.time, "sleep", lambda s: slept.append(s))
    with system(tmp_path, "minRoundTime = 20\nmodules = s(Src)\n") as s:
        s.step(10)
    assert len(slept) == 10
    assert all(0.0 < x <= 0.020 for x in slept)
    assert sum(slept) > 10 * 0.020 * 0.5  # a no-op round leaves most of the 20 ms to sleep


def test_info(tmp_path):
    body = "modules = s(Src)\nmodules += +t(Twice).inValue(s.out)\nmodules += m(Status)\n" \
           "[m]\nscript = NOINPUT, FAIL, RAISE\n"
    with system(tmp_path, body) as s:
        assert s.module("s").info is s.info
        s.step(4)
        info = s.info
        assert info.round == 4 and info.last_round_ms > 0 and info.fps > 0
        assert set(info.pools) == {"main", "t"} and all(v >= 0 for v in info.pools.values())
        m = info.modules["m"]
        assert (m.noinput, m.fail, m.exceptions, m.rounds) == (1, 1, 1, 4)
        assert info.modules["t"].noinput == 1 and info.modules["t"].pool == "t"
        assert info.modules["s"].last_ms > 0 and info.modules["s"].library == "Src"
        d = info.as_dict()
        assert d["round"] == 4 and d["modules"]["m"]["fail"] == 1 and "t" in d["pools"]
        assert info.config is s.config


def test_log_statistics_one_line_per_round(tmp_path, caplog):
    with system(tmp_path, "logStatistics = on\nmodules = s(Src)\nmodules += +r(Rec).in(s.out)\n"
                ) as s, caplog.at_level(logging.INFO, logger="bvs.control"):
        s.step(5)
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("Stats[")]
    assert [ln.split("]")[0] for ln in lines] == [f"Stats[{i}" for i in range(5)]
    assert all("[P]main=" in ln and "[P]r=" in ln and "[M]s=" in ln and "[M]r=" in ln
               for ln in lines)


def test_barrier_dynamic_parties_and_abort():
    calls = []
    b = DynamicBarrier(2, action=lambda: calls.append(threading.current_thread().name))
    t = threading.Thread(target=b.wait, name="other")
    t.start()
    b.wait()
    t.join(5)
    assert len(calls) == 1
    b.parties = 1
    b.wait()
    assert len(calls) == 2
    b.parties = 2
    errors = []

    def waiter():
        try:
            b.wait()
        except BarrierAborted:
            errors.append("aborted")

    t = threading.Thread(target=waiter)
    t.start()
    time.sleep(0.05)
    b.abort()
    t.join(5)
    assert errors == ["aborted"]
    with pytest.raises(BarrierAborted):
        b.wait()


# -- logging -------------------------------------------------------------------


def test_level_mapping():
    assert [bvslog.to_std_level(i) for i in range(6)] == [
        logging.ERROR, logging.WARNING, logging.INFO, logging.DEBUG, 9, 8]
    assert [bvslog.to_bvs_level(bvslog.to_std_level(i)) for i in range(6)] == list(range(6))


def _configure(text, tmp_path):
    return bvslog.configure(Config.from_string(text, name=str(tmp_path / "log.conf")))


def test_log_file_levels_logger_section_and_cap(tmp_path, capsys):
    log_file = tmp_path / "out.log"
    _configure(f"[bvs]\nlogVerbosity = 3\nlogFile = {log_file}\n[logger]\nquiet = 0\n"
               "chatty = 5\n", tmp_path)
    logging.getLogger("bvs.quiet").warning("quiet warning")
    logging.getLogger("bvs.quiet").error("quiet error")
    logging.getLogger("bvs.chatty").debug("chatty debug")
    bvslog.user(logging.getLogger("bvs.chatty"), 4, "chatty user level 4")  # above the cap
    logging.getLogger("bvs.other").info("other info")
    logging.getLogger("bvs.other").debug("other debug")
    bvslog.set_level("other", 1)
    logging.getLogger("bvs.other").info("other info after log other 1")
    lines = log_file.read_text().splitlines()
    assert lines == ["[0|quiet] quiet error", "[3|chatty] chatty debug",
                     "[2|other] other info", "[3|other] other debug"]
    assert capsys.readouterr().err.splitlines() == lines  # console target: stderr


def test_log_verbosity_default_and_user_levels(tmp_path):
    log_file = tmp_path / "u.log"
    _configure(f"[bvs]\nlogFile = {log_file}\nlogConsole = off\n", tmp_path)
    logging.getLogger("bvs.x").debug("hidden at the default verbosity 2")
    logging.getLogger("bvs.x").info("shown")
    assert log_file.read_text().splitlines() == ["[2|x] shown"]
    _configure(f"[bvs]\nlogVerbosity = 5\nlogFile = {log_file}\nlogConsole = off\n", tmp_path)
    bvslog.user(logging.getLogger("bvs.x"), 5, "level five")
    bvslog.user(logging.getLogger("bvs.x"), 6, "level six, above the cap")
    assert log_file.read_text().splitlines() == ["[5|x] level five"]  # rewritten: mode w


def test_log_file_plus_appends(tmp_path):
    log_file = tmp_path / "a.log"
    log_file.write_text("[2|old] earlier run\n")
    _configure(f"[bvs]\nlogFile = +{log_file}\nlogConsole = off\n", tmp_path)
    logging.getLogger("bvs.new").info("appended")
    assert log_file.read_text().splitlines() == ["[2|old] earlier run", "[2|new] appended"]


def test_log_system_off(tmp_path, capsys):
    log_file = tmp_path / "off.log"
    _configure(f"[bvs]\nlogSystem = off\nlogFile = {log_file}\n", tmp_path)
    logging.getLogger("bvs.x").error("not shown")
    assert not log_file.exists() or log_file.read_text() == ""
    assert capsys.readouterr().err == ""
    assert not logging.getLogger("bvs.x").isEnabledFor(logging.CRITICAL)


def test_system_configures_logging_from_its_config(tmp_path):
    log_file = tmp_path / "sys.log"
    from tests.support.framework import write_conf

    conf = write_conf(tmp_path, f"logFile = {log_file}\nlogConsole = off\nlogVerbosity = 3\n"
                                "modules = t(Twice)\n")
    with bvs.BVS(config=conf) as s:
        s.step(2)
    assert "[3|t] no input in round 1" in log_file.read_text().splitlines()


def test_log_lines_never_interleave(tmp_path):
    log_file = tmp_path / "threads.log"
    _configure(f"[bvs]\nlogFile = {log_file}\nlogConsole = off\n", tmp_path)
    payload = "x" * 300

    def spam(i):
        lg = logging.getLogger(f"bvs.t{i}")
        for j in range(200):
            lg.info("%d %d %s end", i, j, payload)

    threads = [threading.Thread(target=spam, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    logging.getLogger("bvs").handlers[0].flush()
    lines = log_file.read_text().splitlines()
    assert len(lines) == 8 * 200
    for ln in lines:
        head, _, rest = ln.partition("] ")
        i, j, text, end = rest.split(" ")
        assert head == f"[2|t{i}" and text == payload and end == "end"


def test_log_colors_only_on_a_terminal():
    rec = logging.LogRecord("bvs.m", logging.WARNING, __file__, 1, "careful", (), None)
    assert bvslog.BVSFormatter(colors=True).format(rec) == "\033[33m[1|m] careful\033[0m"
    assert bvslog.BVSFormatter(colors=False).format(rec) == "[1|m] careful"


def test_pools_added_and_removed_while_running(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        s.run(block=False)
        for k in range(3):
            r = s.load_module(f"+r{k}(Rec).in(s.out)")
            time.sleep(0.02)
            s.unload_module(f"r{k}")
            assert r.torn_down == 1 and len(r.seen) > 0
            # cross-pool: the value s sent in the previous round (s sends round + 1)
            assert all(v == rnd for rnd, v in r.seen[1:]), r.seen[:5]
            assert len(r.threads) == 1 and r.threads.pop() == f"bvs-pool-r{k}"
        assert s.running and s.control.barrier.parties == 1
        s.pause()
    assert not any(t.name.startswith("bvs-pool-r") for t in threading.enumerate())
