"""Config subsystem (thesis 3.2.4, figure 3.2): every rule, every error, the overrides."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import pytest

from bvs.cli.main import main
from bvs.config import (
    BOOL_WORDS_TEXT,
    FALSE_WORDS,
    MAX_INCLUDE_DEPTH,
    TRUE_WORDS,
    Config,
    convert,
    parse_bool,
    parse_value,
    resolve_path,
    to_bool,
)
from bvs.errors import ConfigError

# Figure 3.2, with the PDF extraction repaired: `option5` and `=value` are one line,
# and the comments that the extraction pushed onto lines of their own are back at
# the end of the line they belong to.
FIGURE_3_2 = """\
# everything after '#' is considered a comment
# must belong to a section
option = ignored
# sections and options are case insensitive
[section] # same as [SeCtIoN]
option1 = value1 # comment
Option1 = value1 # warning, redefinition
# spaces are stripped if not inside quotes
option 2 = "value 2 with spaces" # single quotes also possible
option3=value
option4 = value
option5 = value
# all of the above are valid entries
booleanOption = true
# for boolean type option-value pairs:
# '1', 'true', 'True', 'TRUE',
# 'on', 'On', 'ON',
# 'yes', 'Yes' or 'YES'
# are interpreted as TRUE, everything else as FALSE
stringList = elementOne, "element Two", 'element Three'
booleanList = true, false, True
# accessed by using getValue with std::vector<TYPE>
# the plus-equal operator can be used to expand existing options
# this turns them into a list, allowing for faster reordering
list = one
list += two
list += three
#list += four
list += five
# the result of this will be: list = one, two, three, five
# other config files can be sourced (included)
source OtherConfigFile.txt
"""


def write(path, text: str):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def figure(tmp_path):
    write(tmp_path / "OtherConfigFile.txt", "[other]\nsourced = yes\n")
    return write(tmp_path / "figure32.conf", FIGURE_3_2)


def test_figure_3_2_values(figure, caplog):
    with caplog.at_level(logging.WARNING, logger="bvs.config"):
        cfg = Config.from_file(figure)
    get = lambda key, tp=str: cfg.get("SeCtIoN", key, tp)  # noqa: E731
    assert get("option1") == "value1"
    assert get("option 2") == "value 2 with spaces"
    assert cfg.raw("section", "option2") == "value 2 with spaces"
    for key in ("option3", "option4", "option5"):
        assert get(key) == "value"
    assert get("booleanOption", bool) is True
    assert get("stringList", list[str]) == ["elementOne", "element Two", "element Three"]
    assert get("booleanList", list[bool]) == [True, False, True]
    assert get("list", list[str]) == ["one", "two", "three", "five"]
    assert cfg.get("other", "sourced", bool) is True
    # the option before any section is ignored, with a warning naming its line
    assert not any(k == "option" for _, k, _ in cfg.items())
    messages = [r.getMessage() for r in caplog.records]
    assert any(f"{figure}:3" in m and "before any section" in m for m in messages), messages
    # the redefinition warning names both locations
    assert any(f"{figure}:7" in m and f"{figure}:6" in m and "redefinition" in m
               for m in messages), messages
    # every option of the figure and nothing else
    assert sorted(cfg.as_dict()) == sorted(
        ["section.option1", "section.option2", "section.option3", "section.option4",
         "section.option5", "section.booleanoption", "section.stringlist",
         "section.booleanlist", "section.list", "other.sourced"])


def test_figure_3_2_json(figure, capsys):
    assert main(["config", str(figure), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["section.option2"] == "value 2 with spaces"
    assert data["section.list"] == ["one", "two", "three", "five"]
    assert data["section.stringlist"] == ["elementOne", "element Two", "element Three"]
    assert data["section.booleanlist"] == ["true", "false", "True"]
    assert data["section.booleanoption"] == "true"
    assert data["other.sourced"] == "yes"
    assert all(k == k.lower() for k in data)


def test_comment_inside_quotes_kept():
    cfg = Config.from_string('[a]\nx = "has # hash" # real comment\ny = \'b # c\'\nz = p # q\n')
    assert cfg.get("a", "x") == "has # hash"
    assert cfg.get("a", "y") == "b # c"
    assert cfg.get("a", "z") == "p"


def test_inner_spaces_kept_and_ends_trimmed():
    cfg = Config.from_string("[a]\nx =   a b   c   \ny = ' padded '\nz = x ' y ' z\n")
    assert cfg.get("a", "x") == "a b   c"
    assert cfg.get("a", "y") == " padded "
    assert cfg.get("a", "z") == "x  y  z"


def test_keys_lose_inner_whitespace_values_keep_case():
    cfg = Config.from_string("[My Section]\n Some Key  = MixedCase Value\n")
    assert cfg.get("mysection", "somekey") == "MixedCase Value"
    assert cfg.get("MYSECTION", "SOME KEY") == "MixedCase Value"


def test_sections_case_insensitive_and_duplicates_merge():
    cfg = Config.from_string("[Cam]\na = 1\n[other]\nq = 0\n[CAM]\nb = 2\n[cam]\nc = 3\n")
    assert cfg.section("cam").keys() == {"a", "b", "c"}
    assert cfg.sections() == ["cam", "other"]


def test_plus_equal_on_new_option_and_on_a_list():
    cfg = Config.from_string("[a]\nx += one\ny = p, q\ny += r, s\n")
    assert cfg.raw("a", "x") == ["one"]
    assert cfg.get("a", "y", list[str]) == ["p", "q", "r", "s"]


def test_single_and_double_quotes_and_quoted_commas():
    cfg = Config.from_string("""[a]\nx = "a, b", 'c, d', e\ny = 'say "hi"'\n""")
    assert cfg.get("a", "x", list[str]) == ["a, b", "c, d", "e"]
    assert cfg.get("a", "y") == 'say "hi"'


def test_key_starting_with_source_is_an_option():
    cfg = Config.from_string("[a]\nsourceDir = x\nsource_file=y\nsources = 1, 2\n")
    assert cfg.get("a", "sourcedir") == "x"
    assert cfg.get("a", "source_file") == "y"
    assert cfg.get("a", "sources", list[int]) == [1, 2]


def test_source_relative_to_including_file_from_another_cwd(tmp_path, monkeypatch):
    write(tmp_path / "conf" / "sub" / "inc.conf", "[inc]\nv = inner\nsource ../deeper.conf\n")
    write(tmp_path / "conf" / "deeper.conf", "[inc]\nw = deep\n")
    main_conf = write(tmp_path / "conf" / "main.conf", "[m]\nx = 1\nsource sub/inc.conf\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    cfg = Config.from_file(main_conf)
    assert cfg.get("inc", "v") == "inner"
    assert cfg.get("inc", "w") == "deep"
    assert cfg.entry("inc", "w").file.endswith("deeper.conf")


def test_sourced_values_are_overridden_by_later_lines(tmp_path):
    write(tmp_path / "inc.conf", "[s]\nk = from include\n")
    cfg = Config.from_file(write(tmp_path / "m.conf", "source inc.conf\n[s]\nk = later\n"))
    assert cfg.get("s", "k") == "later"


def test_source_loop_is_an_error_with_location(tmp_path):
    write(tmp_path / "a.conf", "[a]\nx = 1\nsource b.conf\n")
    write(tmp_path / "b.conf", "[b]\n\nsource a.conf\n")
    with pytest.raises(ConfigError, match=r"b\.conf:3: source loop"):
        Config.from_file(tmp_path / "a.conf")


def test_self_source_is_a_loop(tmp_path):
    with pytest.raises(ConfigError, match=r"self\.conf:1: source loop"):
        Config.from_file(write(tmp_path / "self.conf", "source self.conf\n"))


def test_unreadable_source_is_an_error_with_location(tmp_path):
    p = write(tmp_path / "m.conf", "[a]\nx = 1\nsource missing.conf\n")
    with pytest.raises(ConfigError, match=r"m\.conf:3: cannot read config file .*missing\.conf"):
        Config.from_file(p)
    (tmp_path / "bin.conf").write_bytes(b"[a]\nx = \xff\xfe\n")
    with pytest.raises(ConfigError, match="cannot read"):
        Config.from_file(tmp_path / "bin.conf")


def test_missing_file():
    with pytest.raises(ConfigError, match="cannot read config file"):
        Config.from_file("/nonexistent/dir/x.conf")


@pytest.mark.parametrize("text, line, what", [
    ("[a]\nx = 1\njust words\n", 3, "expected 'key = value'"),
    ("[a\nx = 1\n", 1, "missing ']'"),
    ("[a]\n[]\n", 2, "empty section"),
    ("[a] trailing\n", 1, "text after section header"),
    ("[a]\n = 4\n", 2, "option without a name"),
    ("[a]\nx = 'open\n", 2, "unterminated"),
    ("[a]\nsource\n", 2, "expected 'key = value'"),
])
def test_errors_name_file_and_line(tmp_path, text, line, what):
    p = write(tmp_path / "bad.conf", text)
    with pytest.raises(ConfigError) as exc:
        Config.from_file(p)
    assert f"{p}:{line}:" in str(exc.value)
    assert what in str(exc.value)


@pytest.mark.parametrize("word", sorted(TRUE_WORDS))
def test_true_words(word):
    assert to_bool(word) is True
    assert Config.from_string(f"[a]\nb = {word}\n").get("a", "b", bool) is True


@pytest.mark.parametrize("word", ["0", "false", "off", "no", "tRuE", "yEs", "oN", "2", "",
                                  "y", "t", "enabled", "True!"])
def test_everything_else_is_false(word):
    assert to_bool(word) is False


def test_typed_getters():
    cfg = Config.from_string("[t]\ni = 42\nh = 0x1f\nf = 2.5\ns = text here\nb = on\n"
                             "li = 1, 2, 3\nlf = 0.5, 1\nls = a\nempty =\n")
    assert cfg.get("t", "i", int) == 42
    assert cfg.get("t", "h", int) == 31
    assert cfg.get("t", "f", float) == 2.5
    assert cfg.get("t", "s", str) == "text here"
    assert cfg.get("t", "b", bool) is True
    assert cfg.get("t", "li", list[int]) == [1, 2, 3]
    assert cfg.get("t", "lf", list[float]) == [0.5, 1.0]
    assert cfg.get("t", "ls", list[str]) == ["a"]  # one value is a one-element list
    assert cfg.get("t", "empty", list[str]) == []
    assert cfg.get("t", "li", str) == "1, 2, 3"
    assert cfg.get("t", "absent", int, 7) == 7


@pytest.mark.parametrize("text, tp", [("abc", int), ("1.5", int), ("x2", float),
                                      ("1, zz", list[int]), ("1, 2", int)])
def test_conversion_errors_name_key_and_text(text, tp):
    cfg = Config.from_string(f"[sec]\nmyKey = {text}\n", name="file.conf")
    with pytest.raises(ConfigError) as exc:
        cfg.get("sec", "mykey", tp)
    msg = str(exc.value)
    assert "file.conf:2" in msg and "sec.mykey" in msg
    assert ("zz" if tp == list[int] else text.split(",")[0]) in msg


def test_parse_value_and_convert_examples():
    assert parse_value(" 'a' , b ") == ["a", "b"]
    assert parse_value('""') == ""
    assert convert(["1", "0"], list[bool]) == [True, False]


def test_set_beats_the_file_and_parses_lists():
    cfg = Config.from_string("[a]\nx = file\nl = 1\n")
    cfg.set("A.X=cli")
    cfg.set("a.l=1,2,3")
    cfg.set("new.key = hello world")
    assert cfg.get("a", "x") == "cli"
    assert cfg.get("a", "l", list[int]) == [1, 2, 3]
    assert cfg.get("new", "key") == "hello world"
    for bad in ("nodot=1", "a.b", ".x=1", "a.=1"):
        with pytest.raises(ConfigError, match="section.option=value"):
            cfg.set(bad)


def test_cli_overrides(tmp_path, capsys):
    p = write(tmp_path / "o.conf", "[a]\nx = file\ny = file\nz = file\n")
    assert main(["config", str(p), "--set", "a.x=set", "--set", "b.list=p,q", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["a.x"] == "set" and data["a.y"] == "file" and data["b.list"] == ["p", "q"]
    # the original's spellings, combined; --set is applied last and wins
    assert main(["config", f"--bvs.config={p}", "--bvs.options=a.y=opt:a.z=a,b",
                 "--set", "a.z=final", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data == {"a.x": "file", "a.y": "opt", "a.z": "final"}
    assert main(["config", f"--bvs.config={p}", "--bvs.options=a.y=opt:a.z=a,b", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["a.z"] == ["a", "b"]


def test_cli_config_errors_exit_2(tmp_path, capsys):
    p = write(tmp_path / "bad.conf", "[a]\nnot an option\n")
    assert main(["config", str(p), "--json"]) == 2
    err = capsys.readouterr().err
    assert f"{p}:2" in err and "Traceback" not in err
    assert main(["config", "--json"]) == 2
    assert "no config file" in capsys.readouterr().err
    assert main(["config", str(tmp_path / "o.conf"), "--set", "nodot"]) == 2


def test_cli_config_plain_listing_shows_locations(tmp_path, capsys):
    p = write(tmp_path / "l.conf", "[a]\nx = 1\n")
    assert main(["config", str(p)]) == 0
    assert f"a.x = '1'    # {p}:2" in capsys.readouterr().out


def test_from_string_source_uses_base_dir(tmp_path):
    write(tmp_path / "inc.conf", "[i]\nv = 1\n")
    cfg = Config.from_string("source inc.conf\n", base_dir=str(tmp_path))
    assert cfg.get("i", "v", int) == 1
    assert cfg.files == [os.path.join(str(tmp_path), "inc.conf")]


# -- strict booleans (one word list) ---------------------------------------------------------


@pytest.mark.parametrize("word", sorted(FALSE_WORDS))
def test_false_words(word):
    assert parse_bool(word) is False
    assert Config.from_string(f"[a]\nb = {word}\n").get("a", "b", bool) is False


def test_word_lists_are_three_spellings_of_the_same_words():
    assert {w.lower() for w in TRUE_WORDS} == {"1", "true", "on", "yes"}
    assert {w.lower() for w in FALSE_WORDS} == {"0", "false", "off", "no"}
    assert not TRUE_WORDS & FALSE_WORDS
    for words in (TRUE_WORDS, FALSE_WORDS):
        assert all(w in BOOL_WORDS_TEXT for w in words)


@pytest.mark.parametrize("word", ["tRuE", "yEs", "2", "", "y", "enabled", "True!"])
def test_typed_bool_refuses_other_words(word):
    cfg = Config.from_string(f"[sec]\nflag = {word}\n", name="b.conf")
    with pytest.raises(ConfigError) as exc:
        cfg.get("sec", "flag", bool)
    assert str(exc.value) == (f"b.conf:2: option sec.flag: {word!r} is not a boolean; "
                              f"accepted words: {BOOL_WORDS_TEXT}")
    with pytest.raises(ConfigError, match="is not a boolean"):
        convert(["true", word], list[bool])


# -- origins: every value knows its file, line and folder ------------------------------------


def test_plus_equal_keeps_the_origin_of_every_element(tmp_path):
    write(tmp_path / "sub" / "inc.conf", "[s]\nl += c\n")
    p = write(tmp_path / "m.conf", "[s]\nl = a, b\nsource sub/inc.conf\n[s]\nl += d\n")
    e = Config.from_file(p).entry("s", "l")
    assert e.value == ["a", "b", "c", "d"]
    assert [o.where for o in e.element_origins()] == [
        f"{p}:2", f"{p}:2", f"{tmp_path / 'sub' / 'inc.conf'}:2", f"{p}:5"]
    assert [o.base_dir for o in e.element_origins()] == [
        str(tmp_path), str(tmp_path), str(tmp_path / "sub"), str(tmp_path)]
    assert e.where == f"{p}:5"  # the entry itself: where it was last set


def test_plus_equal_appends_in_place_and_redefinition_resets(tmp_path):
    text = "[s]\nx = 0\n" + "".join(f"x += {i}\n" for i in range(1, 2000)) + "y += only\n"
    cfg = Config.from_string(text, name="big")
    assert cfg.get("s", "x", list[int]) == list(range(2000))
    assert len(cfg.entry("s", "x").element_origins()) == 2000
    assert cfg.entry("s", "x").element_origins()[-1].where == "big:2001"
    assert cfg.raw("s", "y") == ["only"]
    cfg2 = Config.from_string("[s]\nx = a\nx += b\nx = c\n", name="r")
    assert cfg2.raw("s", "x") == "c"
    assert [o.where for o in cfg2.entry("s", "x").element_origins()] == ["r:4"]


def test_set_entries_name_the_assignment_and_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = Config()
    cfg.set("a.x = 1")
    e = cfg.entry("a", "x")
    assert e.where == "--set a.x = 1"
    assert e.base_dir == str(tmp_path)
    cfg.set("a.y=zz", "set")
    with pytest.raises(ConfigError, match=r"^set a\.y=zz: option a\.y: cannot convert 'zz'"):
        cfg.get("a", "y", int)


def test_resolve_path():
    assert resolve_path("x/../y.png", "/c") == "/c/y.png"
    assert resolve_path("rtsp://cam/1", "/c") == "rtsp://cam/1"
    assert resolve_path("rel", None) == "rel"
    assert resolve_path("~/f", "/c") == os.path.expanduser("~/f")


# -- includes: a depth limit instead of a RecursionError -------------------------------------


def _chain(tmp_path, n):
    for i in range(n):
        nxt = f"source c{i + 1}.conf\n" if i < n - 1 else ""
        write(tmp_path / f"c{i}.conf", f"[s{i}]\nx = {i}\n{nxt}")
    return tmp_path / "c0.conf"


def test_includes_up_to_the_limit_work(tmp_path):
    cfg = Config.from_file(_chain(tmp_path, MAX_INCLUDE_DEPTH))
    assert cfg.get(f"s{MAX_INCLUDE_DEPTH - 1}", "x", int) == MAX_INCLUDE_DEPTH - 1


@pytest.mark.parametrize("n", [MAX_INCLUDE_DEPTH + 1, 500])
def test_deeper_includes_are_a_clear_error(tmp_path, n):
    with pytest.raises(ConfigError) as exc:
        Config.from_file(_chain(tmp_path, n))
    msg = str(exc.value)
    last = MAX_INCLUDE_DEPTH - 1
    assert msg.startswith(f"{tmp_path / f'c{last}.conf'}:3: includes (source) nested deeper "
                          f"than {MAX_INCLUDE_DEPTH} levels (")
    assert msg.endswith(f"c{MAX_INCLUDE_DEPTH}.conf)")
    assert MAX_INCLUDE_DEPTH == 64


def test_cli_deep_includes_exit_2_without_traceback(tmp_path, capsys):
    assert main(["config", str(_chain(tmp_path, 200)), "--json"]) == 2
    err = capsys.readouterr().err
    assert "includes (source) nested deeper than 64 levels" in err and "Traceback" not in err


# -- tolerant parsing (bvs config --check) ----------------------------------------------------


def test_tolerant_parse_collects_every_faulty_line(tmp_path):
    p = write(tmp_path / "t.conf", "[a]\nx = 1\nwords only\n[b\ny = 'open\nz = 2\n"
                                   "source missing.conf\n")
    with pytest.raises(ConfigError, match=r"t\.conf:3:"):
        Config.from_file(p)
    cfg = Config.from_file(p, tolerant=True)
    assert [str(e).split(": ")[0] for e in cfg.errors] == [f"{p}:{n}" for n in (3, 4, 5, 7)]
    assert cfg.get("a", "z", int) == 2  # the lines after a fault are read


# -- relative paths in the shipped example --------------------------------------------------


def test_ground_detection_example_runs_from_another_directory(tmp_path, monkeypatch):
    """examples/ground_detection.conf reads ../data/sample and writes ../out/demo relative
    to its own folder, whatever the working directory."""
    from bvs.framework import BVS
    from bvs.sim import generate

    root = tmp_path / "repo"
    (root / "examples").mkdir(parents=True)
    shipped = Path(__file__).resolve().parents[2] / "examples" / "ground_detection.conf"
    (root / "examples" / "ground_detection.conf").write_text(
        shipped.read_text(encoding="utf-8"), encoding="utf-8")
    generate(root / "data" / "sample", videos=["sidewalk"], frames=2, scale=0.25,
             progress=False)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    with BVS(config="../repo/examples/ground_detection.conf", log=False) as system:
        assert system.module("calib").directory == str(root / "data" / "sample")
        assert system.module("cap").imageFiles[0] == str(
            root / "data" / "sample" / "img" / "{FOLDER}" / "frame_{FRAME}.png")
        system.run(rounds=10)
        assert system.info.modules["ground"].rounds > 0
    video = root / "out" / "demo" / "ground_detection.avi"
    assert video.is_file() and video.stat().st_size > 0
    assert not (elsewhere / "out").exists()
