"""Module configuration syntax (thesis figure 3.3) and the figure 4.1 pipeline."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bvs.cli.main import main
from bvs.config import Config
from bvs.errors import ConfigError
from bvs.modulespec import ModuleSpec, parse_module_list, parse_module_spec, specs_from_config

FIGURE_3_3 = [
    ("id", "id(id.id)", ModuleSpec("id", "id", "id", None, {})),
    ("id(lib)", "id(lib.id)", ModuleSpec("id", "lib", "id", None, {})),
    ("+id2(lib2)", "[id2]id2(lib2.id2)", ModuleSpec("id2", "lib2", "id2", "id2", {})),
    ("+ id3(lib2.conf).in(id2.out)", "[id3]id3(lib2.conf).in(id2.out)",
     ModuleSpec("id3", "lib2", "conf", "id3", {"in": ("id2", "out")})),
    ("[pool]id4.in(id3.out)", "[pool]id4(id4.id4).in(id3.out)",
     ModuleSpec("id4", "id4", "id4", "pool", {"in": ("id3", "out")})),
]


def fields(spec: ModuleSpec) -> tuple:
    return spec.id, spec.library, spec.config, spec.pool, spec.connections


@pytest.mark.parametrize("short, verbose, expected", FIGURE_3_3, ids=[s for s, _, _ in FIGURE_3_3])
def test_figure_3_3_pairs(short, verbose, expected):
    a, b = parse_module_spec(short), parse_module_spec(verbose)
    assert fields(a) == fields(b) == fields(expected)
    assert a.verbose() == verbose
    assert parse_module_spec(a.verbose()).verbose() == verbose


FIGURE_4_1 = """\
[bvs]
modules = cap(CaptureCV.video)
modules += calib(CalibrationCV).in1(cap.out1).in2(cap.out2)
modules += elas(StereoELAS).inL(calib.out1).inR(calib.out2)
modules += ground(GroundDetector.GroundDetector).in(elas.outL)
modules += vid(CaptureCV.video_writer).in1(ground.out1)
"""


def test_figure_4_1_pipeline():
    specs = specs_from_config(Config.from_string(FIGURE_4_1, name="fig41.conf"))
    assert [fields(s) for s in specs] == [
        ("cap", "CaptureCV", "video", None, {}),
        ("calib", "CalibrationCV", "calib", None, {"in1": ("cap", "out1"),
                                                   "in2": ("cap", "out2")}),
        ("elas", "StereoELAS", "elas", None, {"inL": ("calib", "out1"),
                                              "inR": ("calib", "out2")}),
        ("ground", "GroundDetector", "GroundDetector", None, {"in": ("elas", "outL")}),
        ("vid", "CaptureCV", "video_writer", None, {"in1": ("ground", "out1")}),
    ]


def test_modules_json(tmp_path, capsys):
    p = tmp_path / "fig41.conf"
    p.write_text(FIGURE_4_1 + "modules += +view(Viewer).in(vid.x)\n"
                 "modules += [workers]w1(W-x_1.c-2)\n")
    assert main(["config", str(p), "--modules", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [d["id"] for d in data] == ["cap", "calib", "elas", "ground", "vid", "view", "w1"]
    assert data[1] == {"id": "calib", "library": "CalibrationCV", "config": "calib",
                       "pool": None, "connections": {"in1": ["cap", "out1"],
                                                     "in2": ["cap", "out2"]}}
    assert data[5]["pool"] == "view"
    assert data[6] == {"id": "w1", "library": "W-x_1", "config": "c-2", "pool": "workers",
                       "connections": {}}
    assert main(["config", str(p), "--modules"]) == 0
    assert "[view]view(Viewer.view).in(vid.x)" in capsys.readouterr().out


def test_whitespace_is_insignificant():
    a = parse_module_spec("  [ p ] m ( Lib . cfg ) . in ( x . out ) ")
    assert fields(a) == ("m", "Lib", "cfg", "p", {"in": ("x", "out")})


def test_modules_single_line_list_and_plus_equal():
    cfg = Config.from_string("[bvs]\nmodules = a, b(B)\nmodules += +c.in(a.out)\n")
    assert [s.verbose() for s in specs_from_config(cfg)] == [
        "a(a.a)", "b(B.b)", "[c]c(c.c).in(a.out)"]
    assert specs_from_config(Config.from_string("[x]\ny=1\n")) == []


@pytest.mark.parametrize("text, pos, what", [
    ("", 0, "empty module spec"),
    ("id(", 3, "library name"),
    ("id(lib", 6, "expected ')'"),
    ("id(lib.)", 7, "config name"),
    ("id.in", 5, "expected '('"),
    ("id.in(x)", 7, "expected '.'"),
    ("id.in(x.)", 8, "source output name"),
    ("id.in(x.o", 9, "expected ')'"),
    ("[pool id", 7, "expected ']'"),  # positions count without whitespace
    ("[]id", 1, "pool name"),
    ("+[p]id", 1, "module id"),
    ("id(lib)x", 7, "expected '.'"),
    ("id$", 2, "expected '.'"),
    ("a.in(b.o).in(c.o)", 16, "connected twice"),
    ("a..in(b.o)", 2, "input name"),
])
def test_malformed_specs_name_text_and_position(text, pos, what):
    with pytest.raises(ConfigError) as exc:
        parse_module_spec(text, "sys.conf:4")
    msg = str(exc.value)
    assert msg.startswith("sys.conf:4: bad module spec")
    assert repr(text.strip()) in msg
    assert f"position {pos}" in msg
    assert what in msg


def test_malformed_spec_in_config_names_file_line(tmp_path):
    p = tmp_path / "m.conf"
    p.write_text("[bvs]\nmodules = a\nmodules += b(\n")
    with pytest.raises(ConfigError, match=r"m\.conf:3: bad module spec 'b\('"):
        specs_from_config(Config.from_file(p))
    # its own line, not the last line of the list
    p.write_text("[bvs]\nmodules = b(\nmodules += c\nmodules += d\n")
    with pytest.raises(ConfigError, match=r"m\.conf:2: bad module spec 'b\('"):
        specs_from_config(Config.from_file(p))


def test_duplicate_ids():
    with pytest.raises(ConfigError, match="duplicate module id 'a'.*first declared at f:1"):
        parse_module_list([("a(X)", "f:1"), ("b", "f:2"), ("[p]a(Y)", "f:3")])
    cfg = Config.from_string("[bvs]\nmodules = x\nmodules += +x\n")
    with pytest.raises(ConfigError, match="duplicate module id 'x'"):
        specs_from_config(cfg)


def test_cli_duplicate_id_exits_2(tmp_path, capsys):
    p = tmp_path / "d.conf"
    p.write_text("[bvs]\nmodules = a, a\n")
    assert main(["config", str(p), "--modules", "--json"]) == 2
    assert "duplicate module id" in capsys.readouterr().err


# -- properties ------------------------------------------------------------------------------

NAMES = st.from_regex(r"[-_A-Za-z0-9]{1,6}", fullmatch=True)


@st.composite
def specs(draw):
    mid = draw(NAMES)
    pool = draw(st.sampled_from(["", "+", "[p]"]))
    lib = draw(st.one_of(st.just(""), NAMES))
    cfg = draw(st.one_of(st.just(""), NAMES)) if lib else ""
    inputs = draw(st.lists(NAMES, unique=True, max_size=3))
    text = pool.replace("[p]", f"[{draw(NAMES)}]") + mid
    if lib:
        text += f"({lib}" + (f".{cfg}" if cfg else "") + ")"
    for i in inputs:
        text += f".{i}({draw(NAMES)}.{draw(NAMES)})"
    return text


@settings(max_examples=200, deadline=None)
@given(specs())
def test_verbose_form_round_trips(text):
    a = parse_module_spec(text)
    b = parse_module_spec(a.verbose())
    assert fields(a) == fields(b)
    spaced = " ".join(text)  # whitespace anywhere is insignificant
    assert fields(parse_module_spec(spaced)) == fields(a)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="ab.()[]+ -_\t,#é0", max_size=25))
def test_random_spec_text_only_raises_config_error(text):
    try:
        parse_module_spec(text)
    except ConfigError as exc:
        assert "bad module spec" in str(exc)


# -- locations: every spec names its own line ------------------------------------------------


def test_duplicate_id_names_the_line_of_the_first_declaration(tmp_path):
    p = tmp_path / "d.conf"
    p.write_text("[bvs]\nmodules = a(X)\nmodules += b\n\nmodules += [p]a(Y)\nmodules += c\n")
    with pytest.raises(ConfigError) as exc:
        specs_from_config(Config.from_file(p))
    assert str(exc.value) == f"{p}:5: duplicate module id 'a' (first declared at {p}:2)"


def test_each_spec_knows_its_file_and_line(tmp_path):
    (tmp_path / "more.conf").write_text("[bvs]\nmodules += c.in(b.out)\n")
    p = tmp_path / "w.conf"
    p.write_text("[bvs]\nmodules = a, b\nsource more.conf\n[bvs]\nmodules += d\n")
    specs = specs_from_config(Config.from_file(p))
    assert [(s.id, s.where) for s in specs] == [
        ("a", f"{p}:2"), ("b", f"{p}:2"), ("c", f"{tmp_path / 'more.conf'}:2"), ("d", f"{p}:5")]
    assert parse_module_spec("x", "f:9").where == "f:9"


def test_spec_errors_can_be_collected():
    cfg = Config.from_string("[bvs]\nmodules = a\nmodules += b(\nmodules += a\nmodules += c\n",
                             name="f")
    errors: list[ConfigError] = []
    specs = specs_from_config(cfg, errors)
    assert [s.id for s in specs] == ["a", "c"]
    assert [str(e).split(": ")[0] for e in errors] == ["f:3", "f:4"]
    assert "first declared at f:2" in str(errors[1])
