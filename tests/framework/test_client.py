"""The client API ``bvs.BVS`` (thesis 3.2.1)."""

from __future__ import annotations

import textwrap
import time

import pytest

import bvs
from bvs.config import Config
from tests.support.framework import system, write_conf

OPTS = '''
    import time
    import bvs

    class Opts(bvs.Module):
        """Reads its option twice per round, with a pause in between."""
        factor = bvs.Option(int, 1, "factor")
        fixed = bvs.Option(int, 0, "cannot change at runtime", mutable=False)

        def setup(self):
            self.seen = []
            self.changes = []

        def execute(self):
            a = self.factor
            time.sleep(0.001)
            self.seen.append((self.info.round, a, self.factor))

        def on_option_changed(self, name, old, new):
            self.changes.append((name, old, new, self.info.round))
'''


def test_build_from_nothing_load_connect_step(tmp_path):
    write_conf(tmp_path, "")
    cfg = Config()
    cfg.set(f"bvs.modulePath={tmp_path / 'mods'}")
    with bvs.BVS(config=cfg, log=False) as s:
        assert s.modules == {}
        # before the first round, loads are connected by connect_all (or the first step),
        # so a forward reference works
        s.load_module("r(Rec).in(src.out)")
        s.load_module(bvs.modulespec.parse_module_spec("src(Src)"))
        s.connect_all()
        assert s.module("r").inputs["in"].source is s.module("src").out
        s.step(2)
        assert s.module("r").seen == [(0, None), (1, 1)]
        # once running, a load connects at once
        s.load_module("r2(Rec).in(src.out)")
        assert s.module("r2").inputs["in"].connected
    with bvs.BVS(config=cfg, log=False) as s:
        assert s.step(2) == 2  # an empty system runs empty rounds


def test_config_path_and_overrides(tmp_path):
    conf = write_conf(tmp_path, "modules = s(Src)\n[s]\nlimit = 100\n")
    with bvs.BVS(config=str(conf), overrides=["s.limit=2"], log=False) as s:
        assert s.module("s").limit == 2
        assert s.run() == 2 + 1 + 1 and s.stopped


def test_run_blocking_with_rounds_and_background_with_pause(tmp_path):
    with system(tmp_path, "modules = s(Src)\nmodules += +r(Rec).in(s.out)\n") as s:
        assert s.run(rounds=5) == 5 and not s.running
        assert s.run(block=False) is None
        assert s.running
        assert s.run(block=False) is None  # a second background run is a no-op
        with pytest.raises(bvs.BVSError, match="pause it before stepping"):
            s.step()
        deadline = time.time() + 10
        while s.info.round <= 6 and time.time() < deadline:
            time.sleep(0.005)
        s.pause()
        assert not s.running
        r = s.info.round
        assert r > 6
        assert s.module("s").sent == list(range(1, r + 1))
        assert s.step(1) == 1 and s.info.round == r + 1


def test_quit_tears_down_once_and_context_manager(tmp_path):
    s = system(tmp_path, "modules = s(Src)\nmodules += +r(Rec).in(s.out)\n")
    r = s.module("r")
    s.run(block=False)
    time.sleep(0.02)
    s.quit()
    s.quit()
    assert r.torn_down == 1 and s.modules == {}
    with pytest.raises(bvs.BVSError, match="has quit"):
        s.step()
    with system(tmp_path, "modules = r(Rec)\n") as s2:
        r2 = s2.module("r")
    assert r2.torn_down == 1


def test_construction_error_tears_down_what_was_loaded(tmp_path):
    with pytest.raises(bvs.ConnectError):
        system(tmp_path, "modules = r(Rec), +q(Rec).in(r.nothing)\n")
    # the pool thread of q ended: nothing left running
    import threading

    assert not any(t.name == "bvs-pool-q" and t.is_alive() for t in threading.enumerate())


def test_info_property(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        s.step(3)
        assert s.info.round == 3 and s.info.modules["s"].rounds == 3


def test_set_between_rounds(tmp_path):
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "Opts.py").write_text(textwrap.dedent(OPTS))
    with system(tmp_path, "modules = o(Opts.cfg)\n[cfg]\nfactor = 2\n") as s:
        o = s.module("o")
        s.step(2)
        assert s.set_option("cfg.factor=3") == ["o"]
        s.step(1)
        assert o.changes == [("factor", 2, 3, 2)]
        s.run(block=False)
        for value in range(4, 30):
            s.set_option(f"cfg.factor={value}")  # while running: applied at a barrier
        time.sleep(0.02)
        s.pause()
        assert all(a == b for _, a, b in o.seen), "an option changed in the middle of a round"
        assert o.factor == 29 and s.config.get("cfg", "factor", int) == 29
        with pytest.raises(bvs.ConfigError, match="cannot change at runtime"):
            s.set_option("cfg.fixed=1")
        with pytest.raises(bvs.ConfigError, match="has no option 'nope'"):
            s.set_option("cfg.nope=1")
        with pytest.raises(bvs.ConfigError, match="cannot convert 'x' to int"):
            s.set_option("cfg.factor=x")
        assert o.factor == 29
        assert s.set_option("elsewhere.key=1") == []


def test_describe(tmp_path):
    with system(tmp_path, "modules = s(Src)\nmodules += +r(Rec).in(s.out)\n") as s:
        assert s.describe() == [
            {"id": "s", "library": "Src", "config": "s", "pool": "main", "inputs": {},
             "outputs": {"out": 1}},
            {"id": "r", "library": "Rec", "config": "r", "pool": "r",
             "inputs": {"in": "s.out"}, "outputs": {}},
        ]


def test_doctest_style_example_with_builtin_modules():
    text = ("[bvs]\nmodules = counter(Counter)\nmodules += double(Multiply).inValue(counter.out)\n"
            "modules += +print(Printer).in(double.out)\n[double]\nfactor = 2\n[counter]\n"
            "limit = 3\n")
    with bvs.BVS(config=Config.from_string(text), log=False) as s:
        s.run()
        assert s.module("print").received == [0, 2, 4]


def test_command_submitted_as_a_run_ends_is_not_lost(tmp_path):
    """A command that arrives after the last barrier of a run, while the run is still
    unwinding, must still be applied (it used to wait forever)."""
    import threading

    with system(tmp_path, "modules = s(Src)\n[s]\nlimit = 3\n") as s:
        control = s.control
        original = control._between_rounds
        appended = threading.Event()
        results = []

        def late_submit():
            results.append(control.submit(lambda: "applied"))
            appended.set()

        def between_rounds():
            original()
            if not control._continue:  # the last barrier of this run: submit now
                threading.Thread(target=late_submit).start()
                appended.wait(0.5)

        control._between_rounds = between_rounds
        control.barrier.action = between_rounds
        s.run(block=False)
        assert s.wait(10) and s.stopped
        assert appended.wait(5)
        assert results[0].result(timeout=5) == "applied"


def test_concurrent_commands_on_an_idle_system(tmp_path):
    import threading

    with system(tmp_path, "modules = s(Src)\n") as s:
        done = []

        def slow(tag):
            time.sleep(0.05)
            done.append(tag)
            return tag

        futures = []
        threads = [threading.Thread(target=lambda i=i: futures.append(
            s.control.submit(lambda: slow(i)))) for i in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(5)
        assert sorted(f.result(timeout=5) for f in futures) == [0, 1, 2]


def test_step_zero_or_negative_runs_nothing(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        assert s.step(0) == 0 and s.step(-2) == 0 and s.run(rounds=0) == 0
        assert s.info.round == 0 and s.module("s").sent == []


# -- the outcome of a run (BVS.outcome, RunSummary) ----------------------------------------


def test_outcome_of_a_clean_run(tmp_path):
    with system(tmp_path, "modules = s(Src)\n[s]\nlimit = 2\n") as s:
        assert s.outcome().ended_by == "not run" and s.outcome().ok
        s.run()
        out = s.outcome()
        assert (out.rounds, out.ended_by, out.shutdown_by, out.shutdown_by_error) == (
            4, "SHUTDOWN", "s", False)
        assert out.ok and out.exit_code == 0 and out.problems() == []
        assert out.line() == "bvs: 4 rounds run, stopped by SHUTDOWN from s"


def test_outcome_keeps_faults_of_unloaded_modules(tmp_path):
    body = "modules = m(Status), s(Src)\n[m]\nscript = OK, RAISE\nonError = unload\n"
    with system(tmp_path, body) as s:
        s.step(3)
        assert "m" not in s.modules
        out = s.outcome()
        assert out.exceptions == {"m": 1} and not out.ok and out.exit_code == 1
        assert out.line() == ("bvs: 3 rounds run, stopped at the round limit after 1 module "
                              "exception (m: 1)")


BROKEN_SETUP = """
import bvs

class BadCam(bvs.Module):
    def setup(self):
        raise OSError("camera 3 does not open")

    def execute(self):
        pass

    def teardown(self):
        pass
"""

BAD_TEARDOWN = """
import bvs

class BadClose(bvs.Module):
    def execute(self):
        pass

    def teardown(self):
        raise OSError("disk full: the video file is not finalised")
"""


def test_outcome_counts_setup_and_teardown_failures(tmp_path):
    from bvs.errors import SetupError

    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "BadCam.py").write_text(BROKEN_SETUP)
    (tmp_path / "mods" / "BadClose.py").write_text(BAD_TEARDOWN)
    s = system(tmp_path, "modules = s(Src), w(BadClose)\n")
    with pytest.raises(SetupError, match="module 'cam' \\(BadCam\\): setup failed: OSError: "
                                         "camera 3 does not open"):
        s.load_module("cam(BadCam)")
    assert s.step(2) == 2 and "cam" not in s.modules
    s.quit()
    out = s.outcome()
    assert list(out.setup_failures) == ["cam"] and out.faults == {"w": 1}
    assert out.line().endswith("after 1 reported fault (w: 1), 1 setup failure (cam)")


def test_run_summary_line_and_ok():
    from bvs.info import RunSummary

    summary = RunSummary(rounds=120, ended_by="SHUTDOWN", shutdown_by="calib",
                         shutdown_by_error=True, exceptions={"calib": 2})
    assert summary.line() == ("bvs: 120 rounds run, stopped by SHUTDOWN from calib (onError) "
                              "after 2 module exceptions (calib: 2)")
    assert not summary.ok
    assert RunSummary(1, "SIGTERM").line() == "bvs: 1 round run, stopped by SIGTERM"
    assert RunSummary(1, "SIGTERM").ok
    assert not RunSummary(5, "paused", internal_errors=1).ok
