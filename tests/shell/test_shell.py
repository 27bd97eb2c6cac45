"""The daemon shell of ``bvs run`` (thesis 3.2.1): the command interpreter, and the real
interactive prompt_toolkit shell driven through a pseudo-terminal."""

from __future__ import annotations

import re
import signal
import textwrap
import threading
import time

import pytest

from bvs.shell import Shell
from tests.support.framework import system
from tests.support.shell import shell_dialogue, spawn_shell

SCALER = '''
    import bvs

    class Scaler(bvs.Module):
        """Counts the rounds and prints count * factor."""
        factor = bvs.Option(int, 10, "factor")

        def setup(self):
            self.count = 0

        def execute(self):
            self.count += 1
            print(f"scaled {self.count * self.factor}", flush=True)
'''
SCALER_V2 = SCALER.replace('print(f"scaled {self.count * self.factor}"',
                           'print(f"swapped {self.count * self.factor + 1}"')


@pytest.fixture
def shell(tmp_path):
    s = system(tmp_path, "modules = s(Src)\nmodules += +r(Rec).in(s.out)\n[s]\nlimit = 0\n")
    yield Shell(s)
    s.quit()


def test_step_and_empty_line(shell):
    assert shell.execute("step") == "round 1 (1 run)"
    assert shell.execute("") == "round 2 (1 run)"
    assert shell.execute("s 3") == "round 5 (3 run)"
    assert shell.system.module("s").sent == [1, 2, 3, 4, 5]


def test_run_pause_aliases(shell):
    for run, pause in (("run", "pause"), ("r", "p"), ("continue", "p"), ("c", "pause")):
        assert shell.execute(run) == "running (pause with 'p')"
        assert shell.execute(run) == "already running"
        assert shell.execute("step") == "running; pause first"
        out = shell.execute(pause)
        assert re.fullmatch(r"paused at round \d+", out)
        assert not shell.system.running
    assert shell.execute("pause").startswith("paused at round")


def test_stats_and_modules(shell):
    shell.execute("step 2")
    stats = shell.execute("stats").splitlines()
    assert stats[0].startswith("round 2   last round ")
    assert stats[1].split() == ["module", "pool", "last", "ms", "mean", "ms", "rounds", "noinput",
                                "fail", "exc"]
    assert stats[2].split()[:2] == ["s", "main"] and stats[2].split()[4:] == ["2", "0", "0", "0"]
    assert stats[3].split()[:2] == ["r", "r"]
    assert stats[-1].startswith("pools: main ") and " r " in stats[-1]
    mods = shell.execute("modules").splitlines()
    assert mods[0].split() == ["s", "Src", "pool=main", "inputs:", "-"]
    assert mods[1].split() == ["r", "Rec", "pool=r", "inputs:", "in<-s.out"]


def test_load_unload_set_log_help(shell):
    assert shell.execute("load t(Twice).inValue(s.out)") == "loaded t"
    assert shell.execute("load + u(Twice) . inValue(t.out)") == "loaded u"  # words are joined
    shell.execute("step 2")  # u is in a pool of its own: one round late
    assert shell.system.module("u").out.value == 4  # 2 * t(round 0) = 2 * 2
    assert shell.execute("unload u") == "unloaded u"
    assert "u" not in shell.system.modules
    assert shell.execute("unload u").startswith("error: no module 'u'")
    assert shell.execute("set s.limit=9") == "set for s"
    assert shell.system.module("s").limit == 9
    assert shell.execute("set nobody.x=1") == "stored in the config (no module)"
    assert shell.execute("set s.limit=abc").startswith("error: ")
    assert shell.execute("log s 3") == "logger s at level 3"
    assert shell.execute("log s").startswith("usage: log LOGGER LEVEL")
    for h in ("help", "h"):
        text = shell.execute(h)
        for cmd in ("run | r | continue | c", "step | s", "pause | p", "hotswap | hs ID",
                    "load SPEC", "unload ID", "set SECTION.OPTION=VALUE", "stats", "modules",
                    "log LOGGER LEVEL", "help | h", "quit | q"):
            assert cmd in text


def test_errors_are_hints_not_tracebacks(shell):
    assert shell.execute("frobnicate now") == ("unknown command 'frobnicate'; type 'help' for "
                                               "the list of commands")
    assert shell.execute("load x(Nope)").startswith("error: module library 'Nope' not found")
    assert shell.execute("load x(").startswith("error: load: bad module spec")
    assert shell.execute("hs").startswith("usage: hotswap ID")
    assert shell.execute("hotswap ghost").startswith("error: no module 'ghost'")
    for bad in ("step x", "step 0", "step -1", "s 1 2"):
        assert shell.execute(bad) == "usage: step [N] (N >= 1 rounds)"
    assert shell.system.info.round == 0
    assert shell.execute("'unclosed").startswith("error: ")
    assert shell.execute("load").startswith("usage")
    assert not shell.done


def test_quit(shell):
    assert shell.execute("q") == "bye" and shell.done


def test_stopped_system(tmp_path):
    s = system(tmp_path, "modules = s(Src)\n[s]\nlimit = 1\n")
    sh = Shell(s)
    sh.execute("step 10")
    assert s.stopped
    assert "stopped (SHUTDOWN)" in sh.execute("step")
    assert "stopped (SHUTDOWN)" in sh.execute("run")
    s.quit()


def test_completion_of_commands_and_ids(shell):
    from prompt_toolkit.document import Document

    from bvs.shell.repl import _completer

    comp = _completer(shell)

    def complete(text):
        return sorted(c.text for c in comp.get_completions(Document(text), None))

    assert complete("hot") == ["hotswap"]
    assert complete("s") == ["s", "set", "stats", "step"]
    assert complete("hs ") == ["r", "s"]
    assert complete("unload r") == ["r"]
    assert "s.limit=" in complete("set s.")


# -- the real interactive shell --------------------------------------------------------------


def test_interactive_shell_in_a_pty(tmp_path):
    pexpect = pytest.importorskip("pexpect")
    mods = tmp_path / "mods"
    mods.mkdir()
    src = mods / "Scaler.py"
    src.write_text(textwrap.dedent(SCALER))
    conf = tmp_path / "shell.conf"
    conf.write_text("[bvs]\nmodulePath = mods\nminRoundTime = 10\nmodules = sc(Scaler)\n")
    with shell_dialogue(pexpect, conf, tmp_path) as p:
        p.expect_exact("bvs>")
        p.sendline("step")
        p.expect_exact("scaled 10")
        p.expect_exact("round 1 (1 run)")
        p.expect_exact("bvs>")
        p.sendline("")  # an empty line steps too
        p.expect_exact("scaled 20")
        p.expect_exact("round 2 (1 run)")
        p.sendline("run")
        p.expect_exact("running (pause with 'p')")
        p.expect_exact("scaled 80")  # rounds keep coming while the prompt waits
        p.sendline("pause")
        p.expect(r"paused at round (\d+)")
        paused = int(p.match.group(1))
        assert paused >= 8
        p.expect_exact("bvs>")
        p.sendline("c")
        p.expect_exact("running (pause with 'p')")
        p.sendintr()  # Ctrl-C at the prompt pauses a running system
        p.expect(r"paused at round (\d+)")
        paused = int(p.match.group(1))
        p.expect_exact("bvs>")
        p.sendline("stats")
        p.expect(r"sc\s+main\s+[\d.]+\s+[\d.]+\s+" + str(paused) + r"\s+0\s+0\s+0")
        p.sendline("frobnicate")
        p.expect_exact("unknown command 'frobnicate'; type 'help'")
        src.write_text(textwrap.dedent(SCALER_V2))
        p.sendline("hs sc")
        p.expect_exact("hot swapped sc")
        p.sendline("step")
        # state kept (count continues), new behaviour visible
        p.expect_exact(f"swapped {(paused + 1) * 10 + 1}")
        p.expect_exact(f"round {paused + 1} (1 run)")
    assert (tmp_path / ".bvs_history").read_text().count("+step") >= 2  # history kept


@pytest.mark.parametrize("how", ["ctrl-d", "sigterm"])
def test_interactive_shell_ctrl_d_or_sigterm_quits(tmp_path, how):
    pexpect = pytest.importorskip("pexpect")
    conf = tmp_path / "eof.conf"
    conf.write_text("[bvs]\nmodules = c(Counter)\n")
    p = spawn_shell(pexpect, conf, tmp_path, cwd=None, dimensions=None)
    try:
        p.expect_exact("bvs>")
        p.sendline("s 3")
        p.expect_exact("round 3 (3 run)")
        p.expect_exact("bvs>")
        if how == "ctrl-d":
            p.sendeof()
        else:
            p.sendline("run")
            p.expect_exact("running")
            p.kill(signal.SIGTERM)
        p.expect(pexpect.EOF)
    finally:
        p.close(force=True)
    assert p.exitstatus == 0 and p.signalstatus is None
    assert "Traceback" not in p.before


# -- a module stuck in execute() does not freeze the shell (issue 9, section 3) --------------

BLOCKER = '''
    import pathlib
    import threading
    import time
    import bvs

    class Blocker(bvs.Module):
        """Blocks in execute() of round `at` until `gate` is set or file `release` exists."""
        at = bvs.Option(int, 2, "round that blocks")
        release = bvs.Option(str, "", "a file whose existence ends the block")

        def setup(self):
            self.gate = threading.Event()
            self.calls = 0
            self.torn_down = False

        def execute(self):
            self.calls += 1
            if self.info.round == self.at:
                print("blocking now", flush=True)
                while not self.gate.wait(0.01):
                    if self.release and pathlib.Path(self.release).exists():
                        break

        def teardown(self):
            self.torn_down = True
'''


@pytest.fixture
def stuck(tmp_path):
    """A shell whose pool `bp` holds b(Blocker), then r(Rec); b blocks in round 2."""
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "Blocker.py").write_text(textwrap.dedent(BLOCKER))
    s = system(tmp_path, "modules = s(Src), [bp]b(Blocker), [bp]r(Rec).in(s.out)\n")
    sh = Shell(s)
    s.command_patience = 0.5
    sh.execute("run")
    deadline = time.time() + 20
    while not s.in_execute(0.6) and time.time() < deadline:
        time.sleep(0.01)
    assert s.in_execute(0.6), "the blocker never blocked"
    yield sh
    s.module("b").gate.set() if "b" in s.modules else None
    s.quit()


def test_stuck_module_shell_answers(stuck):
    sh, s = stuck, stuck.system
    stats = sh.execute("stats")
    assert re.search(r"^in execute: b for \d+\.\d s$", stats, re.M), stats
    assert re.fullmatch(r"pausing; waiting for module b \(in execute for \d+\.\d s\)",
                        sh.execute("pause"))
    assert sh.execute("step") == "running; pause first"
    assert re.fullmatch(r"error: set b\.at=9: not applied, waiting for module b \(in execute "
                        r"for \d+\.\d s\)", sh.execute("set b.at=9"))
    assert s.module("b").at == 2  # the withdrawn command was not applied later either
    s.module("b").gate.set()
    assert s.wait(10) and sh.execute("pause").startswith("paused at round 3")
    assert s.module("b").at == 2 and s.module("r").seen[-1][0] == 2


def test_quit_waits_then_completes_when_the_module_returns(stuck):
    sh, s = stuck, stuck.system
    out = sh.execute("quit")
    assert re.fullmatch(r"waiting for module b \(in execute for \d+\.\d s\); quit again to "
                        r"abandon it", out)
    assert not sh.done and sh.quit_pending
    s.module("b").gate.set()
    deadline = time.time() + 10
    while not sh.done and time.time() < deadline:
        time.sleep(0.01)
    assert sh.done and not s.running


def test_second_quit_abandons_the_stuck_module_and_tears_down_the_rest(stuck):
    sh, s = stuck, stuck.system
    b, r = s.module("b"), s.module("r")
    assert sh.execute("quit").startswith("waiting for module b")
    assert sh.execute("quit") == "abandoned module b in execute(); bye"
    assert sh.done and r.torn_down == 1 and not b.torn_down
    out = s.outcome()
    assert list(out.abandoned) == ["b"] and not out.ok
    assert "module b abandoned in execute() after" in out.line()
    seen = len(r.seen)
    (thread,) = [t for t in threading.enumerate() if t.name == "bvs-pool-bp"]
    b.gate.set()  # the abandoned thread ends; no further module code runs
    thread.join(10)
    assert not thread.is_alive() and len(r.seen) == seen and b.calls == 3


@pytest.mark.parametrize("second", ["quit", "ctrl-c"])
def test_interactive_shell_with_a_stuck_module(tmp_path, second):
    pexpect = pytest.importorskip("pexpect")
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "Blocker.py").write_text(textwrap.dedent(BLOCKER))
    conf = tmp_path / "stuck.conf"
    conf.write_text("[bvs]\nmodulePath = mods\nmodules = c(Counter), +b(Blocker)\n"
                    f"[b]\nrelease = {tmp_path / 'never'}\n")
    p = spawn_shell(pexpect, conf, tmp_path)
    try:
        p.expect_exact("bvs>")
        p.sendline("run")
        p.expect_exact("blocking now")
        time.sleep(0.7)  # stats names a module once it has been in execute() 0.5 s
        p.sendline("stats")
        p.expect(r"in execute: b for \d+\.\d s")
        p.sendline("pause")
        p.expect(r"pausing; waiting for module b \(in execute for \d+\.\d s\)")
        p.sendline("quit")
        p.expect(r"waiting for module b \(in execute for \d+\.\d s\); quit again to abandon it")
        if second == "quit":
            p.sendline("quit")
        else:
            p.sendintr()
        p.expect_exact("abandoned module b in execute(); bye")
        p.expect(r"bvs: \d+ rounds run, quit after module b abandoned in execute\(\) after")
        p.expect(pexpect.EOF)
    finally:
        p.close(force=True)
    assert p.exitstatus == 1, p.before  # a module that had to be abandoned is a fault
    assert "Traceback" not in (p.before or "")
