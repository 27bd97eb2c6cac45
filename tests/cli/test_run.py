"""The framework CLI: ``bvs run``, signals, piped commands, ``bvs modules``, ``bvs new-module``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from bvs.cli.main import main
from tests.support.cli import bvs_process, run_bvs
from tests.support.framework import FAN, write_conf

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "counter.conf"


WORKER = '''
    import bvs

    class Worker(bvs.Module):
        """Writes one line per round to `path`; teardown closes it and leaves a marker."""
        path = bvs.Option(str, "", "file to write")

        def setup(self):
            self.fh = open(self.path, "w")

        def execute(self):
            self.fh.write(f"round {self.info.round}\\n")
            self.fh.flush()
            if self.info.round == 3 and self.id == "w":
                print("worker running", flush=True)

        def teardown(self):
            self.fh.write("closed\\n")
            self.fh.close()
            with open(self.path + ".teardown", "w") as fh:
                fh.write("teardown ran")
'''


def _worker_mods(tmp_path: Path) -> Path:
    """``tmp_path/mods`` holding the Worker library."""
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "Worker.py").write_text(textwrap.dedent(WORKER))
    return mods


def _worker_conf(tmp_path: Path, conf_name: str, out_name: str) -> tuple[Path, Path]:
    """A config running one Worker ``w`` that writes to ``out_name``: (config, that file)."""
    _worker_mods(tmp_path)
    out_file = tmp_path / out_name
    conf = tmp_path / conf_name
    conf.write_text(f"[bvs]\nmodulePath = mods\nmodules = w(Worker)\n[w]\npath = {out_file}\n")
    return conf, out_file


def test_example_demo_runs_headless_to_shutdown():
    res = run_bvs("run", EXAMPLE, "--no-shell")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == [f"value: {2 * i}" for i in range(1, 11)]
    assert "stopped by SHUTDOWN" in res.stderr and "Traceback" not in res.stderr


def test_run_no_shell_rounds_in_process(capsys):
    assert main(["run", str(EXAMPLE), "--no-shell", "--rounds", "3"]) == 0
    out, err = capsys.readouterr()
    # the printer is in its own pool: it sees each value one round late
    assert out.splitlines() == ["value: 2", "value: 4"]
    assert "3 rounds run, stopped" in err


def test_run_overrides_and_original_spellings(capsys):
    assert main(["run", f"--bvs.config={EXAMPLE}", "--bvs.options=double.factor=10:counter.limit=2",
                 "--set", "print.prefix=v=", "--no-shell"]) == 0
    assert capsys.readouterr().out.splitlines() == ["v=10", "v=20"]


def test_run_user_errors_exit_2_without_traceback(tmp_path):
    bad = tmp_path / "bad.conf"
    bad.write_text("[bvs]\nmodules = a(NoSuchLibrary)\n")
    res = run_bvs("run", bad, "--no-shell")
    assert res.returncode == 2
    assert "NoSuchLibrary" in res.stderr and "not found" in res.stderr
    assert "Traceback" not in res.stderr
    res = run_bvs("run", tmp_path / "missing.conf", "--no-shell")
    assert res.returncode == 2 and "cannot read config file" in res.stderr


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_cleanly_with_teardown(tmp_path, sig):
    _worker_mods(tmp_path)
    out_file = tmp_path / "worker.txt"
    conf = tmp_path / "w.conf"
    conf.write_text(f"[bvs]\nmodulePath = mods\nminRoundTime = 5\nmodules = w(Worker)\n"
                    f"modules += +w2(Worker.w2)\n[w]\npath = {out_file}\n"
                    f"[w2]\npath = {out_file}.2\n")
    with bvs_process("run", conf, "--no-shell") as proc:
        assert proc.stdout.readline().strip() == "worker running"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert f"{signal.Signals(sig).name}: stopping after this round" in err
    assert "Traceback" not in err
    assert _summary(err).endswith(f"rounds run, stopped by {signal.Signals(sig).name}")
    for path in (out_file, Path(f"{out_file}.2")):
        lines = path.read_text().splitlines()
        assert lines[-1] == "closed" and lines[0] == "round 0"
        assert Path(f"{path}.teardown").read_text() == "teardown ran"


def test_commands_piped_on_stdin():
    res = run_bvs("run", EXAMPLE, input="step\nstep 2\n\nset double.factor=100\nstep\nstats\n"
                                         "modules\nbogus command\nquit\nstep\n")
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert "round 1 (1 run)" in out and "round 3 (2 run)" in out and "round 4 (1 run)" in out
    values = [ln for ln in out.splitlines() if ln.startswith("value: ")]
    assert values == ["value: 2", "value: 4", "value: 6", "value: 8"]
    assert "set for double" in out
    assert "round 5 (1 run)" in out  # the step after set; its value arrives a round later
    assert "counter" in out and "noinput" in out  # stats table
    assert "print          Printer          pool=print" in out
    assert "unknown command 'bogus'" in out and "Traceback" not in res.stderr
    assert out.rstrip().endswith("bye")  # the 'step' after quit is not run
    assert res.stderr.splitlines()[-1] == "bvs: 5 rounds run, quit"


def test_eof_quits_and_tears_down(tmp_path):
    conf, out_file = _worker_conf(tmp_path, "e.conf", "eof.txt")
    res = run_bvs("run", conf, input="step 2\n")
    assert res.returncode == 0, res.stderr
    assert out_file.read_text().splitlines() == ["round 0", "round 1", "closed"]


def test_modules_listing_and_describe(tmp_path, capsys):
    conf = write_conf(tmp_path, "modules = s(Src)\n")
    assert main(["modules"]) == 0
    out = capsys.readouterr().out
    for name in ("Counter", "Multiply", "Printer"):
        assert any(ln.split()[:2] == [name, "builtin"] for ln in out.splitlines()), out
    assert main(["modules", "--conf", str(conf)]) == 0
    out = capsys.readouterr().out
    assert any(ln.split()[:2] == ["Twice", "file"] for ln in out.splitlines())
    assert main(["modules", "--module-path", str(tmp_path / "mods")]) == 0
    assert "Typed" in capsys.readouterr().out
    assert main(["modules", "--describe", "Counter"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Counter: Send ")
    assert any(ln.split()[:3] == ["out", "output", "int"] for ln in out.splitlines())
    assert any(ln.split()[:3] == ["limit", "int", "default=0"] for ln in out.splitlines())
    assert any(ln.split()[:3] == ["onError", "str", "default='skip'"] for ln in out.splitlines())
    assert main(["modules", "--describe", "Printer"]) == 0
    assert any(ln.split()[:3] == ["in", "input", "any"]
               for ln in capsys.readouterr().out.splitlines())
    assert main(["modules", "--module-path", str(tmp_path / "mods"), "--describe", "Typed"]) == 0
    out = capsys.readouterr().out
    assert any(ln.split()[:3] == ["inArray", "input", "numpy.ndarray"] for ln in out.splitlines())
    assert main(["modules", "--describe", "Nope"]) == 2
    assert "searched:" in capsys.readouterr().err


def test_new_module_skeleton_loads_and_its_test_passes(tmp_path):
    target = tmp_path / "coll"
    res = run_bvs("new-module", "EdgeFinder", "--dir", target)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in target.iterdir()) == [
        "EdgeFinder.conf", "EdgeFinder.py", "test_EdgeFinder.py"]
    res = run_bvs("run", target / "EdgeFinder.conf", "--no-shell", "--rounds", "4")
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["0.0", "2.0", "4.0", "6.0"]
    res = run_bvs("modules", "--conf", target / "EdgeFinder.conf", "--describe", "EdgeFinder")
    assert res.returncode == 0 and "gain" in res.stdout
    test = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "--rootdir", str(target), str(target / "test_EdgeFinder.py")],
                          capture_output=True, text=True, timeout=120, cwd=target)
    assert test.returncode == 0, test.stdout + test.stderr
    assert "2 passed" in test.stdout


@pytest.mark.parametrize("name", ["edgeFinder", "1Edge", "Edge-Finder", "_Edge", "Edge Finder",
                                  "", "None"])
def test_new_module_refuses_invalid_names(tmp_path, capsys, name):
    assert main(["new-module", name, "--dir", str(tmp_path)]) == 2
    assert "invalid module name" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_new_module_refuses_existing_files(tmp_path, capsys):
    assert main(["new-module", "Thing", "--dir", str(tmp_path)]) == 0
    capsys.readouterr()
    (tmp_path / "Thing.py").write_text("# my edits\n")
    os.remove(tmp_path / "Thing.conf")
    assert main(["new-module", "Thing", "--dir", str(tmp_path)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert (tmp_path / "Thing.py").read_text() == "# my edits\n"
    assert not (tmp_path / "Thing.conf").exists()  # nothing written at all


def test_describe_shows_connectors_made_in_init(tmp_path, capsys):
    (tmp_path / "Fan.py").write_text(textwrap.dedent(FAN))
    assert main(["modules", "--module-path", str(tmp_path), "--describe", "Fan"]) == 0
    out = capsys.readouterr().out
    assert [ln.split()[:3] for ln in out.splitlines() if ln.strip().startswith("out")] == [
        ["out1", "output", "int"], ["out2", "output", "int"]]


def test_sigterm_with_piped_commands_tears_down(tmp_path):
    conf, out_file = _worker_conf(tmp_path, "p.conf", "piped.txt")
    with bvs_process("run", conf, stdin=subprocess.PIPE) as proc:
        proc.stdin.write("step 4\n")
        proc.stdin.flush()
        assert proc.stdout.readline().strip() == "worker running"
        assert proc.stdout.readline().strip() == "round 4 (4 run)"
        proc.send_signal(signal.SIGTERM)  # stdin stays open: the shell is waiting for input
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert out_file.read_text().splitlines()[-1] == "closed"
    assert Path(f"{out_file}.teardown").exists()


def test_log_system_off_silences_the_run(capsys):
    assert main(["run", str(EXAMPLE), "--no-shell", "--set", "bvs.logSystem=off"]) == 0
    out, err = capsys.readouterr()
    assert len(out.splitlines()) == 10
    assert "[2|control]" not in err  # the drain notice is a log line: gone
    assert main(["run", str(EXAMPLE), "--no-shell"]) == 0
    assert "[2|control] shutdown requested by counter" in capsys.readouterr().err


# -- exit codes and the summary line (issue 9, section 1) -------------------------------------

FAULTY = '''
    import time
    import bvs

    class Faulty(bvs.Module):
        """`what` = setup (raise in setup), fault (report a fault in round 1), slow (sleep
        5 ms a round), exit (sys.exit in round 1)."""
        what = bvs.Option(str, "", "what goes wrong")

        def setup(self):
            if self.what == "setup":
                raise RuntimeError("cannot open the camera")

        def execute(self):
            if self.what == "fault" and self.info.round == 1:
                self.fault("could not write frame 1")
            if self.what == "slow":
                time.sleep(0.005)
            if self.what == "exit" and self.info.round == 1:
                raise SystemExit(3)
'''


def _faulty_conf(tmp_path, body):
    conf = write_conf(tmp_path, body)
    (tmp_path / "mods" / "Faulty.py").write_text(textwrap.dedent(FAULTY))
    return conf


def _summary(err):
    lines = [ln for ln in err.splitlines() if ln.startswith("bvs: ")]
    assert lines, err
    return lines[-1]


def test_clean_stops_exit_0_with_their_summary(tmp_path, capsys):
    conf = write_conf(tmp_path, "modules = s(Src), +r(Rec).in(s.out)\n[s]\nlimit = 4\n")
    assert main(["run", str(conf), "--no-shell", "--rounds", "3"]) == 0
    assert _summary(capsys.readouterr().err) == "bvs: 3 rounds run, stopped at the round limit"
    # SHUTDOWN from a source at the end of its data: 4 values, the SHUTDOWN round, 2 drained
    assert main(["run", str(conf), "--no-shell"]) == 0
    assert _summary(capsys.readouterr().err) == "bvs: 7 rounds run, stopped by SHUTDOWN from s"


@pytest.mark.parametrize("policy, summary", [
    ("skip", "bvs: 4 rounds run, stopped at the round limit after 1 module exception (m: 1)"),
    ("unload", "bvs: 4 rounds run, stopped at the round limit after 1 module exception (m: 1)"),
    ("shutdown", "bvs: 3 rounds run, stopped by SHUTDOWN from m (onError) after 1 module "
                 "exception (m: 1)"),
])
def test_a_module_exception_exits_1_whatever_its_policy(tmp_path, capsys, policy, summary):
    conf = write_conf(tmp_path, f"modules = m(Status)\n[m]\nscript = OK, RAISE\n"
                                f"onError = {policy}\n")
    assert main(["run", str(conf), "--no-shell", "--rounds", "4"]) == 1
    assert _summary(capsys.readouterr().err) == summary


@pytest.mark.parametrize("options, rounds, logged, summary", [
    # sys.exit() in execute() is a module exception like any other
    ("what = exit", 3, "SystemExit: 3",
     "stopped at the round limit after 1 module exception (x: 1)"),
    ("what = fault", 3, "[0|x] fault: could not write frame 1",
     "stopped at the round limit after 1 reported fault (x: 1)"),
    # every execute() sleeps 5 ms, the limit is 1 ms: each round is over it
    ("what = slow\nmaxExecuteTime = 1", 2, "over maxExecuteTime = 1 ms (onError=skip)",
     "stopped at the round limit after 2 execute() calls over maxExecuteTime (x: 2)"),
])
def test_module_faults_exit_1(tmp_path, capsys, options, rounds, logged, summary):
    conf = _faulty_conf(tmp_path, f"modules = x(Faulty)\n[x]\n{options}\n")
    assert main(["run", str(conf), "--no-shell", "--rounds", str(rounds)]) == 1
    err = capsys.readouterr().err
    assert logged in err
    assert _summary(err) == f"bvs: {rounds} rounds run, {summary}"


def test_setup_failure_is_one_line_and_exits_1(tmp_path):
    conf = _faulty_conf(tmp_path, "modules = cam(Faulty)\n[cam]\nwhat = setup\n")
    res = run_bvs("run", conf, "--no-shell")
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert ("bvs run: error: module 'cam' (Faulty): setup failed: RuntimeError: cannot open "
            "the camera") in res.stderr.splitlines()
    assert _summary(res.stderr) == "bvs: 0 rounds run, not started after 1 setup failure (cam)"
    res = run_bvs("run", conf, "--no-shell", "--debug")
    assert res.returncode == 1 and "Traceback" in res.stderr and "cannot open" in res.stderr


def test_help_documents_the_exit_codes(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    assert "exit status:" in out
    for code in ("0 ", "1 ", "2 "):
        assert any(ln.strip().startswith(code) for ln in out.splitlines()), out
    assert "SIGTERM" in out and "setup()" in out and "Module.fault" in out


def test_second_sigterm_abandons_a_module_stuck_in_execute(tmp_path):
    mods = _worker_mods(tmp_path)
    (mods / "Stuck.py").write_text(
        "import time\nimport bvs\n\nclass Stuck(bvs.Module):\n"
        "    def execute(self):\n"
        "        if self.info.round == 5:\n"
        "            print('stuck now', flush=True)\n"
        "            time.sleep(3600)\n")
    out_file = tmp_path / "w.txt"
    conf = tmp_path / "s.conf"
    conf.write_text(f"[bvs]\nmodulePath = mods\nmodules = w(Worker), +st(Stuck)\n"
                    f"[w]\npath = {out_file}\n")
    with bvs_process("run", conf, "--no-shell") as proc:
        assert proc.stdout.readline().strip() == "worker running"
        assert proc.stdout.readline().strip() == "stuck now"
        proc.send_signal(signal.SIGTERM)
        for _ in range(50):  # log lines may come first
            line = proc.stderr.readline()
            if not line or "stopping after this round" in line:
                break
        assert line.strip() == "bvs: SIGTERM: stopping after this round"
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "SIGTERM again: not waiting for the round to end" in err
    assert "module st abandoned in execute() after" in _summary(err)
    assert out_file.read_text().splitlines()[-1] == "closed"  # the rest was torn down



def test_progress_lines_report_the_round_while_a_run_goes_on(tmp_path):
    """A headless run on a terminal says every few seconds that it is alive."""
    import io

    from bvs.cli.cmd_run import progress_lines
    from tests.support.framework import system

    out = io.StringIO()
    with system(tmp_path, "modules = s(Src)\n[bvs]\nminRoundTime = 20\n") as s:
        with progress_lines(s, every=0.05, stream=out):
            s.run(rounds=15)
    lines = out.getvalue().splitlines()
    assert lines and all(line.startswith("bvs: round ") for line in lines)
    rounds = [int(line.split()[2].rstrip(",")) for line in lines]
    assert rounds == sorted(rounds) and rounds[-1] > 0
