"""``bvs.Option``: declared ranges, path options resolved where they were written."""

from __future__ import annotations

import math
import os

import pytest

import bvs
from bvs.config import Config
from bvs.errors import ConfigError
from bvs.option import Option
from tests.support.framework import system


class Ranged(bvs.Module):
    count = bvs.Option(int, 1, "a count", min=0)
    ratio = bvs.Option(float, 0.5, "a fraction", min=0, max=1)
    sizes = bvs.Option(list[int], [], "sizes", min=1)
    cap = bvs.Option(int, 3, "at most 10", max=10)

    def execute(self):
        pass


class Paths(bvs.Module):
    folder = bvs.Option(str, "", "a folder", path=True)
    files = bvs.Option(list[str], [], "files", path=True)
    label = bvs.Option(str, "", "not a path")

    def execute(self):
        pass


def test_range_text_and_unbounded():
    assert Option(int, 0, min=0).range_text() == ">= 0"
    assert Option(int, 0, max=5).range_text() == "<= 5"
    assert Option(float, 0.5, min=0, max=1).range_text() == "0 .. 1"
    assert Option(int, 0).range_text() == ""
    assert Option(int, 0).convert("-7", "o") == -7


@pytest.mark.parametrize("text, tp, kw, allowed", [
    ("-5", int, {"min": 0}, ">= 0"),
    ("11", int, {"max": 10}, "<= 10"),
    ("1.5", float, {"min": 0, "max": 1}, "0 .. 1"),
    ("-0.1", float, {"min": 0, "max": 1}, "0 .. 1"),
])
def test_out_of_range_names_option_value_and_range(text, tp, kw, allowed):
    opt = Option(tp, None, **kw)
    with pytest.raises(ConfigError) as exc:
        opt.convert(text, "f.conf:3: option sec.count")
    msg = str(exc.value)
    assert msg.startswith("f.conf:3: option sec.count: ")
    assert f"is out of range (allowed: {allowed})" in msg
    assert text.lstrip("-").rstrip("0") in msg


def test_bounds_are_inclusive_and_lists_checked_per_element():
    assert Option(int, None, min=0, max=3).convert("0", "o") == 0
    assert Option(int, None, min=0, max=3).convert("3", "o") == 3
    opt = Option(list[int], [], min=1)
    assert opt.convert(["1", "2"], "o") == [1, 2]
    with pytest.raises(ConfigError, match=r"0 is out of range \(allowed: >= 1\)"):
        opt.convert(["1", "0"], "o")


def test_nan_is_out_of_any_range():
    with pytest.raises(ConfigError, match="out of range"):
        Option(float, None, min=0).convert("nan", "o")
    assert math.isnan(Option(float, None).convert("nan", "o"))


def test_a_default_outside_the_range_is_a_declaration_error():
    with pytest.raises(ConfigError, match=r"default: -1 is out of range"):
        Option(int, -1, min=0)
    with pytest.raises(ValueError, match="min 5 is above max 1"):
        Option(int, None, min=5, max=1)


def test_range_checked_from_config_keyword_and_runtime_set():
    cfg = Config.from_string("[r]\ncount = -5\n", name="r.conf")
    with pytest.raises(ConfigError) as exc:
        Ranged("r", config=cfg)
    assert "r.conf:2: option r.count of module 'r': -5 is out of range (allowed: >= 0)" \
        in str(exc.value)
    with pytest.raises(ConfigError, match=r"option ratio: 2\.0 is out of range"):
        Ranged("r", ratio=2.0)
    m = Ranged("r")
    with pytest.raises(ConfigError, match=r"set r.cap=11: option cap of module 'r': 11 is out "
                                          r"of range \(allowed: <= 10\)"):
        m.set_option("cap", "11", "set r.cap=11")
    assert m.cap == 3  # unchanged
    m.set_option("cap", "10")
    assert m.cap == 10


def test_counter_limit_and_min_round_time_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"sys\.conf:6: option counter\.limit of module "
                                          r"'counter': -5 is out of range \(allowed: >= 0\)"):
        system(tmp_path, "modules = counter(Counter)\n[counter]\nlimit = -5\n")
    with pytest.raises(ConfigError, match=r"sys\.conf:4: option bvs\.minRoundTime: -100\.0 is "
                                          r"out of range \(allowed: >= 0\)"):
        system(tmp_path, "minRoundTime = -100\n")


def test_boolean_options_refuse_other_words():
    class Flag(bvs.Module):
        on = bvs.Option(bool, False, "a flag", name="enabled")

        def execute(self):
            pass

    assert Flag("f", config=Config.from_string("[f]\nenabled = Yes\n")).on is True
    assert Flag("f", config=Config.from_string("[f]\nenabled = OFF\n")).on is False
    with pytest.raises(ConfigError) as exc:
        Flag("f", config=Config.from_string("[f]\nenabled = enabled\n", name="b.conf"))
    msg = str(exc.value)
    assert "b.conf:2: option f.enabled of module 'f': 'enabled' is not a boolean" in msg
    assert "true: 1 true True TRUE on On ON yes Yes YES" in msg
    assert "false: 0 false False FALSE off Off OFF no No NO" in msg


# -- paths ---------------------------------------------------------------------------------


def test_paths_resolve_against_the_file_they_were_written_in(tmp_path, monkeypatch):
    (tmp_path / "conf" / "inc").mkdir(parents=True)
    (tmp_path / "conf" / "inc" / "more.conf").write_text(
        "[p]\nfiles += b.png\nfolder = sub\n", encoding="utf-8")
    main = tmp_path / "conf" / "main.conf"
    main.write_text("[p]\nfiles = a.png, /abs/x.png\nlabel = rel/not/a/path\n"
                    "source inc/more.conf\nfiles += ~/home.png\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # anywhere but conf/
    m = Paths("p", config=Config.from_file(os.path.relpath(main)))
    conf = str(tmp_path / "conf")
    assert m.folder == os.path.join(conf, "inc", "sub")
    assert m.files == [os.path.join(conf, "a.png"), "/abs/x.png",
                       os.path.join(conf, "inc", "b.png"), os.path.expanduser("~/home.png")]
    assert m.label == "rel/not/a/path"


def test_set_and_keyword_paths_resolve_against_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "c").mkdir()
    conf = tmp_path / "c" / "p.conf"
    conf.write_text("[p]\nfolder = in_conf\n", encoding="utf-8")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    cfg = Config.from_file(conf)
    cfg.set("p.files=x.png,y.png")
    m = Paths("p", config=cfg)
    assert m.folder == str(tmp_path / "c" / "in_conf")
    assert m.files == [str(work / "x.png"), str(work / "y.png")]
    assert Paths("p", folder="kw").folder == "kw"  # programmatic: left to the caller
    assert Paths("p", config=Config.from_string("[p]\nfolder =\n")).folder == ""  # unset stays


def test_unknown_keyword_option_suggests():
    with pytest.raises(ConfigError, match=r"module 'r' \(Ranged\) has no option 'cout'; options: "
                                          r".*; did you mean 'count'\?"):
        Ranged("r", cout=3)
    m = Ranged("r")
    with pytest.raises(ConfigError, match=r"has no option 'ratoi'.*did you mean 'ratio'\?"):
        m.set_option("ratoi", "0.1")


def test_describe_shows_the_range(capsys):
    from bvs.cli.main import main

    assert main(["modules", "--describe", "Counter"]) == 0
    [line] = [ln for ln in capsys.readouterr().out.splitlines() if ln.split()[:1] == ["limit"]]
    assert line.endswith("number of values before SHUTDOWN (0: endless) [>= 0]")
