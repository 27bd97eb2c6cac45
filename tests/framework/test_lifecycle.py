"""Regression tests for defects found in review: each failed before its fix."""

from __future__ import annotations

import logging
import textwrap

import numpy as np
import pytest

import bvs
from bvs.cli.main import main
from bvs.shell import Shell
from bvs.stereo import to_gray
from tests.support.framework import system


def test_a_module_that_cannot_connect_is_unloaded_not_left_half_wired(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        s.load_module("x(Twice).inValue(nope.out)")  # deferred: nothing has run yet
        with pytest.raises(bvs.ConnectError, match="nope"):
            s.step(1)
        assert "x" not in s.modules and "x" not in s.info.modules
        assert s.step(2) == 2


def test_setup_failure_still_calls_teardown(tmp_path):
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "Fragile.py").write_text(textwrap.dedent(f'''
        import bvs
        class Fragile(bvs.Module):
            def setup(self):
                raise RuntimeError("no device")
            def teardown(self):
                open({str(tmp_path / "torn")!r}, "w").close()
            def execute(self):
                pass
    '''))
    conf = tmp_path / "f.conf"
    conf.write_text("[bvs]\nmodulePath = mods\nmodules = f(Fragile)\n")
    with pytest.raises(bvs.BVSError, match="setup failed: RuntimeError: no device"):
        bvs.BVS(config=conf, log=False)
    assert (tmp_path / "torn").exists()


def test_list_option_defaults_are_not_shared_between_instances():
    class Lister(bvs.Module):
        names = bvs.Option(list[str], [], "names")

    a, b = Lister("a"), Lister("b")
    a.names.append("x")
    assert b.names == [] and Lister.names.default == []


def test_unusable_log_file_is_a_config_error_with_its_location(tmp_path):
    conf = tmp_path / "l.conf"
    conf.write_text(f"[bvs]\nlogFile = {tmp_path / 'missing' / 'x.log'}\n")
    with pytest.raises(bvs.ConfigError, match=r"l\.conf:2: logFile"):
        bvs.BVS(config=conf)


def test_log_system_off_leaves_the_host_programs_logging_alone(tmp_path, caplog):
    conf = tmp_path / "o.conf"
    conf.write_text("[bvs]\nlogSystem = off\n")
    with bvs.BVS(config=conf):
        with caplog.at_level(logging.WARNING, logger="host"):
            logging.getLogger("host").warning("still here")
    assert "still here" in caplog.text
    assert not logging.getLogger("bvs.anything").isEnabledFor(logging.CRITICAL)


def test_os_errors_in_commands_are_one_line_errors(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    rc = main(["new-module", "Thing", "--dir", str(blocker / "sub")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("bvs new-module: error:") and "Traceback" not in err


def test_shell_set_keeps_quoted_text_exactly(tmp_path):
    conf = tmp_path / "p.conf"
    conf.write_text("[bvs]\nmodules = print(Printer)\n")
    with bvs.BVS(config=conf, log=False) as s:
        out = Shell(s).execute('set print.prefix="a,  b "')
        assert "print" in out
        assert s.module("print").prefix == "a,  b "


def test_unloaded_modules_and_pools_leave_the_statistics(tmp_path):
    with system(tmp_path, "modules = s(Src)\nmodules += +r(Rec).in(s.out)\n") as s:
        s.step(2)
        assert "r" in s.info.pools
        s.unload_module("r")
        assert "r" not in s.info.modules and "r" not in s.info.pools


def test_to_gray_keeps_the_top_bits_of_16_bit_images():
    img = np.array([[0, 256, 65535]], np.uint16)
    assert to_gray(img).tolist() == [[0, 1, 255]]
    with pytest.raises(bvs.BVSError, match="left: expected a grey or colour image"):
        to_gray(np.zeros((2, 2, 2, 2), np.uint8), "left")


def test_a_stop_requested_before_the_run_starts_is_kept(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        s.request_stop()  # e.g. SIGTERM right after start-up
        assert s.run(rounds=5) == 0
        assert s.step(3) == 0



def test_blocking_run_while_running_in_the_background_is_refused(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        s.run(block=False)
        try:
            with pytest.raises(bvs.BVSError, match="already running"):
                s.run(rounds=1)
        finally:
            s.pause()


def test_load_unload_cycles_in_own_pools_do_not_grow_memory(tmp_path):
    """5 000 load/unload cycles of a module in a pool of its own, each with a new id:
    pool threads are joined and dropped between rounds and the per-module loggers go,
    so the memory still allocated afterwards (tracemalloc) stays small."""
    import gc
    import logging
    import threading
    import tracemalloc

    with system(tmp_path, "modules = c(Counter)\n") as s:  # Counter keeps no history
        def cycle(i):
            s.load_module(f"+m{i}(Multiply).inValue(c.out)")
            s.step()
            s.unload_module(f"m{i}")

        for i in range(100):  # warm-up: imports, caches, first allocations
            cycle(i)
        s.step()
        gc.collect()
        tracemalloc.start()
        try:
            base, _ = tracemalloc.get_traced_memory()
            for i in range(100, 5100):
                cycle(i)
            s.step()  # the last pool thread is dropped at this barrier
            gc.collect()
            grown = tracemalloc.get_traced_memory()[0] - base
        finally:
            tracemalloc.stop()
        # A removed pool's thread ends on its own after its last barrier; how many are
        # still ending at this moment depends on the scheduler. Each must end, and the
        # next round must drop every one that has.
        assert len(s.control._retired) < 50  # 5 000 if they were never dropped
        for t in list(s.control._retired):
            t.join(10)
            assert not t.is_alive(), f"{t.name} did not end"
        s.step()
        assert s.control._retired == []
        assert not any(t.name.startswith("bvs-pool-m") for t in threading.enumerate())
        loggers = logging.Logger.manager.loggerDict
        assert not any(f"bvs.m{i}" in loggers for i in range(5100))
    # measured: ~35 kB; keeping the threads or the loggers: 11 MB or 2 MB
    assert grown < 500_000, f"{grown} bytes more after 5000 cycles"
