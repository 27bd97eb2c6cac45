"""Shell commands of modules (``commands``, bvs.shell.module_commands): the Player's seek,
skip, back, rewind and rate on a Recorder-made file, in the dispatcher and in the real
interactive shell (pexpect)."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import bvs
from bvs.shell import Shell
from bvs.shell.module_commands import declared_commands
from tests.support.framework import system
from tests.support.shell import shell_dialogue

T0 = 1_700_000_000_000_000_000

STAMPED = '''
    import numpy as np
    import bvs

    class Stamped(bvs.Module):
        """Send i and the array [i, i*i] stamped T0 + i * 100 ms; SHUTDOWN after 10."""
        out = bvs.Output(int)
        outA = bvs.Output(np.ndarray)

        def execute(self):
            i = self.info.round
            if i >= 10:
                return bvs.Status.SHUTDOWN
            stamp = 1_700_000_000_000_000_000 + i * 100_000_000
            self.out.send(i, stamp=stamp)
            self.outA.send(np.array([i, i * i], dtype=np.float32), stamp=stamp)
'''

BUMPER = '''
    import bvs

    class Bumper(bvs.Module):
        """A module with shell commands of its own."""
        commands = {"bump": "add BY (1) to the count", "name": "say NAME", "nomethod": "-"}

        def setup(self):
            self.count = 0

        def bump(self, by: int = 1) -> None:
            self.count += by

        def name(self, who: str, times: int) -> str:
            return " ".join([who] * times)

        def command_status(self):
            return f"count {self.count}"

        def execute(self):
            pass
'''


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """A Recorder-made file: 10 rounds of Stamped (int and array, 100 ms apart)."""
    d = tmp_path_factory.mktemp("walk")
    (d / "Stamped.py").write_text(textwrap.dedent(STAMPED), encoding="utf-8")
    conf = d / "rec.conf"
    conf.write_text(f"[bvs]\nmodulePath = {d}\nmodules = cam(Stamped)\n"
                    "modules += rec(Recorder).in1(cam.out).in2(cam.outA)\n"
                    f"[rec]\nnumNodes = 2\nfile = {d / 'walk.mcap'}\n", encoding="utf-8")
    with bvs.BVS(config=conf, log=False) as s:
        s.run()
    return d / "walk.mcap"


def _replay(tmp_path, walk, players=("player",)):
    body = ""
    for i, pid in enumerate(players):
        body += (f"modules += {pid}(Player)\nmodules += r{i}(Rec).in({pid}.out1)\n"
                 f"[{pid}]\nfile = {walk}\nchannels = cam/out\n[bvs]\n")
    return Shell(system(tmp_path, body))


def _got(shell, rec="r0"):
    return [v for _, v in shell.system.module(rec).seen]


def test_seek_skip_back_rewind_rate(tmp_path, walk):
    sh = _replay(tmp_path, walk)
    try:
        assert sh.execute("step 3") == "round 3 (3 run)"
        assert _got(sh) == [0, 1, 2]
        assert sh.execute("back") == "player: next frame 1 of 10 (at 0.100 s), mode round, rate 1"
        sh.execute("step 2")
        assert _got(sh)[3:] == [1, 2]                 # the frame before the last, exactly
        assert sh.execute("seek 0.5").startswith("player: next frame 5 of 10 (at 0.500 s)")
        assert sh.execute("seek 0.55").startswith("player: next frame 6 of 10 (at 0.600 s)")
        sh.execute("step")
        assert sh.execute("skip 2").startswith("player: next frame 9 of 10")
        sh.execute("step")
        assert sh.execute("skip 5").startswith("player: next frame 10 of 10 (at the end)")
        assert sh.execute("rewind").startswith("player: next frame 0 of 10 (at 0.000 s)")
        sh.execute("step")
        assert sh.execute("back 3").startswith("player: next frame 0 of 10")
        sh.execute("step")
        assert _got(sh)[5:] == [6, 9, 0, 0]
        assert sh.execute("rate 2").endswith("mode round, rate 2")
        assert sh.system.module("player").rateFactor == 2.0
    finally:
        sh.system.quit()


def test_stepping_back_re_emits_the_arrays_exactly(tmp_path, walk):
    s = system(tmp_path, f"modules = player(Player), r(Rec).in(player.out2)\n"
                         f"[player]\nfile = {walk}\n")
    sh = Shell(s)
    try:
        sh.execute("step 4")
        first = [v for _, v in s.module("r").seen]
        sh.execute("back 2")                           # the frame 2 before the last (3)
        sh.execute("step 3")
        again = [v for _, v in s.module("r").seen][4:]
        assert [a.tolist() for a in again] == [[1, 1], [2, 4], [3, 9]]
        for a, b in zip(again, first[1:], strict=True):
            assert a.dtype == b.dtype == np.float32 and a.shape == b.shape
            assert a.tobytes() == b.tobytes()
    finally:
        s.quit()


def test_usage_errors(tmp_path, walk):
    sh = _replay(tmp_path, walk)
    try:
        assert sh.execute("seek") == "usage: seek SECONDS (seek takes 1 argument)"
        assert sh.execute("seek x") == "usage: seek SECONDS (SECONDS must be a number, not 'x')"
        assert sh.execute("skip 1.5") == "usage: skip [N] (N must be an integer, not '1.5')"
        assert sh.execute("skip 1 2") == "usage: skip [N] (skip takes at most 1 argument)"
        assert sh.execute("rewind now") == "usage: rewind (rewind takes no arguments)"
        assert sh.execute("rate 0") == "error: module 'player', option rate: 0.0 must be > 0"
        assert sh.execute("seekk 1").startswith("unknown command 'seekk'")
        assert sh.system.module("player").position == 0
    finally:
        sh.system.quit()


def test_several_players_need_an_id(tmp_path, walk):
    sh = _replay(tmp_path, walk, players=("player1", "player2"))
    try:
        assert sh.execute("seek 0.3") == ("several modules have 'seek' (player1, player2); "
                                          "say which: seek ID SECONDS")
        assert sh.execute("seek player2 0.3").startswith("player2: next frame 3 of 10")
        assert sh.execute("skip player1").startswith("player1: next frame 1 of 10")
        sh.execute("step")
        assert _got(sh, "r0") == [1] and _got(sh, "r1") == [3]
        assert sh.execute("rewind player3") == ("several modules have 'rewind' (player1, "
                                                "player2); say which: rewind ID")
        text = sh.execute("help")
        assert "commands of the loaded modules:" in text
        assert "  seek [ID] SECONDS           player1, player2: continue at SECONDS" in text
    finally:
        sh.system.quit()


def test_help_and_completion_offer_the_module_commands(tmp_path, walk):
    from prompt_toolkit.document import Document

    from bvs.shell.repl import _completer

    sh = _replay(tmp_path, walk)
    try:
        text = sh.execute("help")
        assert "  NAME [ID] [ARGS]" in text
        for line in ("  back [N]                    player: step back N frames",
                     "  rate FACTOR                 player: paced mode's speed factor",
                     "  rewind                      player: back to the first frame",
                     "  seek SECONDS                player: continue at SECONDS",
                     "  skip [N]                    player: leave out the next N frames"):
            assert line in text, text
        comp = _completer(sh)

        def complete(t):
            return sorted(c.text for c in comp.get_completions(Document(t), None))

        assert complete("se") == ["seek", "set"]
        assert complete("re") == ["rewind"]
        assert complete("seek ") == ["player"] and complete("back pl") == ["player"]
        assert complete("seek player ") == []
    finally:
        sh.system.quit()


def test_any_module_can_declare_commands(tmp_path):
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "Bumper.py").write_text(textwrap.dedent(BUMPER), encoding="utf-8")
    sh = Shell(system(tmp_path, "modules = b(Bumper)\n"))
    try:
        assert sorted(declared_commands(sh.system.module("b"))) == ["bump", "name"]
        by_class = declared_commands(type(sh.system.module("b")))  # bvs modules --describe
        assert [c.usage for c in by_class.values()] == ["[BY]", "WHO TIMES"]
        assert sh.execute("bump") == "b: count 1"            # command_status() after it
        assert sh.execute("bump b 5") == "b: count 6"
        assert sh.execute("name bo 2") == "b: bo bo"         # a string result is the reply
        assert sh.execute("name bo") == "usage: name WHO TIMES (name takes 2 arguments)"
        assert sh.execute("nomethod").startswith("unknown command")
        assert "bump" in sh.command_names and "step" in sh.command_names
    finally:
        sh.system.quit()


def test_interactive_replay_in_a_pty(tmp_path, walk):
    pexpect = pytest.importorskip("pexpect")
    conf = tmp_path / "replay.conf"
    conf.write_text(f"[bvs]\nmodules = player(Player), pr(Printer).in(player.out2)\n"
                    f"[player]\nfile = {walk}\n[pr]\nprefix = \"value \"\n", encoding="utf-8")
    with shell_dialogue(pexpect, conf, tmp_path) as p:
        p.expect_exact("bvs>")
        p.sendline("step 3")
        for i in range(3):
            p.expect_exact(f"value [{i}. {i * i}.]")
        p.expect_exact("round 3 (3 run)")
        p.sendline("back 1")
        p.expect_exact("player: next frame 1 of 10 (at 0.100 s)")
        p.sendline("step")
        p.expect_exact("value [1. 1.]")
        p.expect_exact("round 4 (1 run)")
        p.sendline("seek 0.5")
        p.expect_exact("player: next frame 5 of 10 (at 0.500 s)")
        p.sendline("step")
        p.expect_exact("value [ 5. 25.]")
        p.sendline("skip 2")
        p.expect_exact("player: next frame 8 of 10 (at 0.800 s)")
        p.sendline("step")
        p.expect_exact("value [ 8. 64.]")
        p.sendline("rewind")
        p.expect_exact("player: next frame 0 of 10 (at 0.000 s)")
        p.sendline("")
        p.expect_exact("value [0. 0.]")
        p.expect_exact("round 7 (1 run)")
        p.sendline("rate 4")
        p.expect_exact("mode round, rate 4")


def test_the_gui_command_line_reaches_the_player(tmp_path, walk):
    pytest.importorskip("starlette")
    from bvs.web.gui import GuiApp

    s = system(tmp_path, f"modules = player(Player), r(Rec).in(player.out1)\n"
                         f"[player]\nfile = {walk}\nchannels = cam/out\n")
    try:
        gui = GuiApp(s)
        assert gui.command("step 3")["message"] == "round 3 (3 run)"
        reply = gui.command("back 2")
        assert reply["message"].startswith("player: next frame 0 of 10") and not reply["quit"]
        gui.command("step")
        assert [v for _, v in s.module("r").seen] == [0, 1, 2, 0]
    finally:
        s.quit()
