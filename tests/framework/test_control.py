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
from bvs.control import TRANSITIONS, RunState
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


# -- the run state (one RunState instead of flags) ------------------------------------------


def _probe(s, mid, action=None):
    """Record the control's state in every execute() of module ``mid``."""
    h = s.modules[mid]
    seen = []
    inner = h.execute

    def execute():
        if action is not None:
            action(s.info.round)
        seen.append(s.control.state)
        return inner()

    h.execute = execute
    return seen


def test_state_of_a_stepped_run(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        assert s.control.state is RunState.IDLE
        seen = _probe(s, "s")
        assert s.step(2) == 2
        assert seen == [RunState.RUNNING, RunState.RUNNING]
        assert s.control.state is RunState.IDLE and s.control.ended_by == "round limit"


def test_state_through_a_shutdown_drain(tmp_path):
    with system(tmp_path, "modules = m(Status)\n[m]\nscript = OK, SHUTDOWN\n") as s:
        seen = _probe(s, "m")
        assert s.run() == 3
        assert seen == [RunState.RUNNING, RunState.RUNNING, RunState.DRAINING]
        assert s.control.state is RunState.STOPPED and s.stopped
        assert s.control.ended_by == "SHUTDOWN" and s.control.shutdown_by == "m"
        assert s.step(3) == 0 and s.control.state is RunState.STOPPED


def test_a_drain_cut_by_the_round_budget_resumes(tmp_path):
    with system(tmp_path, "modules = m(Status)\n[m]\nscript = OK, SHUTDOWN\n") as s:
        seen = _probe(s, "m")
        assert s.step(2) == 2  # SHUTDOWN in round 1; the budget ends the run first
        assert s.control.state is RunState.IDLE and not s.stopped
        assert s.step(5) == 1  # the one drain round left
        assert seen == [RunState.RUNNING, RunState.RUNNING, RunState.DRAINING]
        assert s.control.state is RunState.STOPPED


def test_pause_is_pausing_until_the_round_ends(tmp_path):
    with system(tmp_path, "modules = s(Src)\nmodules += +r(Rec).in(s.out)\n") as s:
        seen = _probe(s, "s", lambda rnd: s.control.pause() if rnd == 2 else None)
        s.run(block=False)
        assert s.wait(10)
        assert seen == [RunState.RUNNING, RunState.RUNNING, RunState.PAUSING]
        assert s.control.state is RunState.IDLE and s.control.ended_by == "paused"
        assert s.info.round == 3
        assert s.step() == 1  # a paused system runs again


def test_a_stop_request_stops_for_good(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        seen = _probe(s, "s", lambda rnd: s.request_stop("SIGTERM") if rnd == 1 else None)
        assert s.run() == 2
        assert seen == [RunState.RUNNING, RunState.PAUSING]
        assert s.control.state is RunState.STOPPED and s.control.ended_by == "SIGTERM"
        assert s.run() == 0


def test_terminate_stops_and_illegal_transitions_are_refused(tmp_path):
    s = system(tmp_path, "modules = s(Src), +r(Rec).in(s.out)\n")
    control = s.control
    with control._state_lock, pytest.raises(RuntimeError,
                                             match="run state idle cannot become pausing"):
        control._to(RunState.PAUSING)
    s.quit()
    assert control.state is RunState.STOPPED and control.stop_reason == "quit"
    with control._state_lock, pytest.raises(RuntimeError, match="stopped cannot become"):
        control._to(RunState.RUNNING)


def test_transition_table():
    assert set(TRANSITIONS) == set(RunState)
    assert TRANSITIONS[RunState.STOPPED] == frozenset()  # terminal
    assert all(RunState.STOPPED in TRANSITIONS[s] for s in RunState if s is not RunState.STOPPED)
    assert set().union(*TRANSITIONS.values()) == set(RunState)  # every state is reachable
    # a run (running, pausing, draining) can always end idle or stopped
    for st in (RunState.RUNNING, RunState.PAUSING, RunState.DRAINING):
        assert {RunState.IDLE, RunState.STOPPED} <= TRANSITIONS[st]


def test_between_rounds_is_a_sequence_of_named_steps():
    import inspect

    from bvs.control import Control

    src = inspect.getsource(Control._between_rounds)
    steps = ["_commit_cross_pool_outputs", "_notify_observers", "_close_round",
             "_unload_finished", "_apply_commands", "_drop_finished_threads",
             "_decide_next_round", "_release_next_round"]
    positions = [src.index(f"self.{name}(") for name in steps]
    assert positions == sorted(positions)
    assert len(src.splitlines()) < 30


# -- maxExecuteTime ---------------------------------------------------------------------------

SLEEPER = '''
import time
import bvs

class Sleeper(bvs.Module):
    ms = bvs.Option(float, 5.0, "sleep per execute()")

    def execute(self):
        time.sleep(self.ms / 1000.0)
'''


def _sleepers(tmp_path, body, **kw):
    (tmp_path / "mods").mkdir(exist_ok=True)
    (tmp_path / "mods" / "Sleeper.py").write_text(SLEEPER)
    return system(tmp_path, body, **kw)


def test_max_execute_time_warns_and_counts(tmp_path, caplog):
    # a sleep of 5 ms is always over a limit of 1 ms: no timing assumption
    body = "modules = a(Sleeper), b(Sleeper)\n[a]\nmaxExecuteTime = 1\n"
    with caplog.at_level(logging.WARNING), _sleepers(tmp_path, body) as s:
        assert s.module("a").maxExecuteTime == 1.0 and s.module("b").maxExecuteTime == 0.0
        s.step(3)
        assert s.info.modules["a"].overtime == 3 and s.info.modules["b"].overtime == 0
        assert "a" in s.modules  # onError = skip
        out = s.outcome()
        assert out.overtime == {"a": 3} and not out.ok
    msgs = [r.getMessage() for r in caplog.records if r.name == "bvs.a"]
    assert any("over maxExecuteTime = 1 ms (onError=skip)" in m for m in msgs)
    assert not any("unknown option" in r.getMessage() for r in caplog.records)


def test_max_execute_time_default_in_bvs_and_on_error(tmp_path):
    body = ("maxExecuteTime = 1\nmodules = a(Sleeper), b(Sleeper), c(Sleeper)\n"
            "[b]\nmaxExecuteTime = 0\n[c]\nonError = unload\n")
    with _sleepers(tmp_path, body) as s:
        assert [s.module(m).maxExecuteTime for m in "abc"] == [1.0, 0.0, 1.0]
        s.step(2)
        assert "c" not in s.modules and s.outcome().overtime == {"a": 2, "c": 1}
        s.set_option("a.maxExecuteTime=0")  # changed at runtime: no longer counted
        s.step(2)
        assert s.outcome().overtime == {"a": 2, "c": 1}


def test_max_execute_time_shutdown_policy_and_range(tmp_path):
    with _sleepers(tmp_path, "modules = a(Sleeper)\n[a]\nmaxExecuteTime = 1\n"
                             "onError = shutdown\n") as s:
        assert s.run() == 2
        out = s.outcome()
        assert s.stopped and out.shutdown_by == "a" and out.shutdown_by_error
    with pytest.raises(bvs.ConfigError, match="maxExecuteTime.*out of range"):
        _sleepers(tmp_path, "modules = a(Sleeper)\n[a]\nmaxExecuteTime = -5\n")


def test_in_execute_names_the_module_and_its_time(tmp_path):
    with _sleepers(tmp_path, "modules = s(Src), +z(Sleeper)\n[z]\nms = 400\n") as s:
        s.run(block=False)
        deadline = time.time() + 10
        while not s.in_execute(0.1) and time.time() < deadline:
            time.sleep(0.01)
        ((mid, seconds),) = s.in_execute(0.1)
        assert mid == "z" and seconds >= 0.1
        s.pause()
        assert s.in_execute() == []


def test_release_forgets_only_unconfigured_module_loggers():
    loggers = logging.Logger.manager.loggerDict
    logging.getLogger("bvs.gone")
    assert bvslog.release("gone") and "bvs.gone" not in loggers
    bvslog.set_level("kept", 3)  # configured by the user: stays for the next load
    assert not bvslog.release("kept") and "bvs.kept" in loggers
    logging.getLogger("bvs.parent")
    logging.getLogger("bvs.parent.child")
    assert not bvslog.release("parent") and "bvs.parent" in loggers  # has a child logger
    assert not bvslog.release("never-made")
