"""``bvs.check`` and what the framework warns at load: nothing the user wrote is
silently ignored ([bvs] keys, unused sections, --set on unknown sections, names with a
"did you mean", wiring errors with file:line, user modules shadowed by built-ins)."""

from __future__ import annotations

import logging
import textwrap

import pytest

import bvs
from bvs.check import Problem, check_config
from bvs.config import Config
from bvs.errors import ConfigError, ConnectError, LoaderError
from bvs.suggest import closest, did_you_mean
from tests.support.framework import system, write_conf


def library(tmp_path, name: str, body: str):
    """Write mods/<name>.py: a bvs.Module subclass ``name`` with the given class body."""
    mods = tmp_path / "mods"
    mods.mkdir(exist_ok=True)
    path = mods / f"{name}.py"
    path.write_text(f"import bvs\n\nclass {name}(bvs.Module):\n"
                    + textwrap.indent(textwrap.dedent(body), "    "), encoding="utf-8")
    return path


def messages(caplog, level=logging.WARNING):
    return [r.getMessage() for r in caplog.records if r.levelno >= level]


def test_did_you_mean():
    assert did_you_mean("module", ["modules", "modulePath"]) == "; did you mean 'modules'?"
    assert did_you_mean("PRINTER", ["Printer"]) == "; did you mean 'Printer'?"
    assert did_you_mean("zzzz", ["Printer"]) == ""
    assert did_you_mean("Printer", ["Printer"]) == ""  # the name itself is no suggestion
    assert closest("outt", ["out", "in"]) == "out"


def test_unknown_bvs_key_is_warned_with_known_keys_and_closest(tmp_path, caplog):
    # `module +=` (typo of `modules`) used to drop the module silently.
    body = "modules = src(Src)\nmodule += rec(Rec).in(src.out)\n"
    with caplog.at_level(logging.WARNING), system(tmp_path, body) as s:
        assert list(s.modules) == ["src"]
    conf = tmp_path / "sys.conf"
    [msg] = [m for m in messages(caplog) if "unknown option 'module'" in m]
    assert msg.startswith(f"{conf}:5: unknown option 'module' in section [bvs]; known: modules, "
                          "modulePath, parallelism")
    assert msg.endswith("did you mean 'modules'?")


def test_unused_section_is_warned(tmp_path, caplog):
    body = "modules = src(Src)\nmodules += rec(Rec).in(src.out)\n[scalr]\nfactor = 3\n[src]\n" \
           "limit = 2\n[logger]\nsrc = 1\n"
    with caplog.at_level(logging.WARNING), system(tmp_path, body):
        pass
    conf = tmp_path / "sys.conf"
    found = [m for m in messages(caplog) if "not used by any module" in m]
    assert found == [f"{conf}:7: section 'scalr' is not used by any module; modules read: src, "
                     "rec"]


def test_set_on_unknown_section_is_warned(tmp_path, caplog):
    with caplog.at_level(logging.WARNING), system(
            tmp_path, "modules = src(Src)\n", overrides=["scr.limit=3", "src.limit=2"]):
        pass
    found = [m for m in messages(caplog) if "not used by any module" in m]
    assert found == ["--set scr.limit=3: section 'scr' is not used by any module; modules read: "
                     "src; did you mean 'src'?"]


def test_set_on_a_module_id_names_the_section_it_reads(tmp_path, caplog):
    with caplog.at_level(logging.WARNING), system(
            tmp_path, "modules = s(Src.Feed)\n", overrides=["s.limit=3"]):
        pass
    found = [m for m in messages(caplog) if "not used by any module" in m]
    assert found == ["--set s.limit=3: section 's' is not used by any module; modules read: "
                     "Feed; module 's' reads section [Feed]"]


def test_unknown_option_gets_a_suggestion(tmp_path, caplog):
    body = "modules = src(Src)\n[src]\nlimt = 2\n"
    with caplog.at_level(logging.WARNING), system(tmp_path, body):
        pass
    [msg] = [m for m in messages(caplog) if "unknown option 'limt'" in m]
    assert msg.startswith(f"{tmp_path / 'sys.conf'}:6: unknown option 'limt' in section [src]")
    assert msg.endswith("did you mean 'limit'?")


def test_unknown_library_names_the_spec_line_and_suggests(tmp_path):
    with pytest.raises(LoaderError) as exc:
        system(tmp_path, "modules = src(Src)\nmodules += rec(Recc).in(src.out)\n")
    msg = str(exc.value)
    assert msg.startswith(f"{tmp_path / 'sys.conf'}:5: module library 'Recc' not found")
    assert msg.endswith("did you mean 'Rec'?")


@pytest.mark.parametrize("spec, fault", [
    ("rec(Rec).inn(src.out)", "'inn' is no connector, not an input; connectors of rec: "
                              "in (input); did you mean 'in'?"),
    ("rec(Rec).in(srcc.out)", "input 'in' names unknown module 'srcc'; loaded modules: src, rec; "
                              "did you mean 'src'?"),
    ("rec(Rec).in(src.outt)", "src.outt is no connector, not an output; connectors of src: "
                              "out (output); did you mean 'out'?"),
])
def test_wiring_errors_name_the_spec_line_and_suggest(tmp_path, spec, fault):
    with pytest.raises(ConnectError) as exc:
        system(tmp_path, f"modules = src(Src)\nmodules += {spec}\n")
    assert str(exc.value) == f"{tmp_path / 'sys.conf'}:5: module 'rec' ({spec}): {fault}"


def test_unknown_module_id_in_the_client_api_suggests(tmp_path):
    with system(tmp_path, "modules = src(Src)\n") as s, pytest.raises(
            bvs.BVSError, match=r"no module 'scr'; loaded: src; did you mean 'src'\?"):
        s.module("scr")


def test_user_module_shadowed_by_a_builtin_is_warned(tmp_path, caplog):
    shadowed = library(tmp_path, "Counter", """
        out = bvs.Output(int)
        def execute(self):
            self.out.send(-1)
        """)
    with caplog.at_level(logging.WARNING), system(tmp_path, "modules = c(Counter)\n") as s:
        assert type(s.module("c")).__module__ == "bvs.modules.Counter"
    found = [m for m in messages(caplog) if "shadow" in m]
    assert found == [f"{shadowed} shadow(s) the built-in module library 'Counter', "
                     "which is the one loaded; rename the user module"]


# -- check_config ----------------------------------------------------------------------------


def test_check_config_reports_every_problem(tmp_path):
    conf = write_conf(tmp_path, """\
        modules = src(Src)
        modules += twice(Twice).inValue(src.outt)
        module += rec(Rec).in(src.out)
        modules += r2(Recc)
        modules += src(Rec)
        minRoundTime = -1
        [src]
        limit = -x
        [twice]
        factorr = 2
        [scalr]
        x = 1
        [broken
        """)
    found = check_config(conf, ["nosuch.key=1"])
    assert all(isinstance(p, Problem) for p in found)
    text = [str(p) for p in found]
    c = str(conf)
    expected = [
        f"error: {c}:16: missing ']' in section header '[broken'",
        f"warning: {c}:6: unknown option 'module' in section [bvs]",
        f"error: {c}:9: option bvs.minRoundTime: -1.0 is out of range (allowed: >= 0)",
        f"error: {c}:8: duplicate module id 'src' (first declared at {c}:4)",
        f"error: {c}:11: option src.limit of module 'src': cannot convert '-x' to int",
        f"warning: {c}:13: unknown option 'factorr' in section [twice] for module twice (Twice)",
        f"error: {c}:7: module 'r2': module library 'Recc' not found",
        # src's bad value does not hide its other problems: it is built with the default
        f"error: {c}:5: module 'twice' (twice(Twice).inValue(src.outt)): src.outt is no "
        "connector",
        f"warning: {c}:15: section 'scalr' is not used by any module",
        "warning: --set nosuch.key=1: section 'nosuch' is not used by any module",
    ]
    assert len(text) == len(expected), text
    for got, want in zip(text, expected, strict=True):
        assert got.startswith(want), (got, want)


def test_check_config_wiring_problems(tmp_path):
    conf = write_conf(tmp_path, """\
        modules = src(Src)
        modules += twice(Twice).inValue(src.outt)
        modules += typed(Typed).inArray(src.out)
        """)
    text = [str(p) for p in check_config(conf)]
    c = str(conf)
    assert text == [
        f"error: {c}:5: module 'twice' (twice(Twice).inValue(src.outt)): src.outt is no "
        "connector, not an output; connectors of src: out (output); did you mean 'out'?",
        f"error: {c}:6: module 'typed' (typed(Typed).inArray(src.out)): type mismatch: src.out "
        "sends int, input 'inArray' expects numpy.ndarray (disable with [bvs] "
        "connectorTypeMatching = off)",
    ]


def test_check_config_runs_no_setup_and_is_clean_for_a_good_config(tmp_path):
    library(tmp_path, "Loud", """
        out = bvs.Output(int)
        def setup(self):
            raise RuntimeError("setup must not run in a check")
        def execute(self):
            pass
        """)
    conf = write_conf(tmp_path, "modules = l(Loud)\nmodules += rec(Rec).in(l.out)\n")
    assert check_config(conf) == []
    assert check_config(Config.from_file(conf)) == []


def test_check_config_connectors_made_in_setup_are_a_warning(tmp_path):
    library(tmp_path, "Late", """
        def setup(self):
            self.add_output("out1", int)
        def execute(self):
            pass
        """)
    conf = write_conf(tmp_path, "modules = l(Late)\nmodules += rec(Rec).in(l.out1)\n")
    [p] = check_config(conf)
    assert p.severity == "warning"
    assert "l.out1 is no connector" in p.message
    assert p.message.endswith("(connectors created in setup() are not seen by the check)")
    with system(tmp_path, "modules = l(Late)\nmodules += rec(Rec).in(l.out1)\n") as s:
        assert s.module("rec").inputs["in"].source is s.module("l").outputs["out1"]


def test_check_config_unreadable_file():
    [p] = check_config("/nonexistent/x.conf")
    assert p.severity == "error" and "cannot read config file" in p.message


def test_bad_bvs_value_stops_the_system_before_loading(tmp_path):
    with pytest.raises(ConfigError, match=r"sys\.conf:4: option bvs\.logStatistics: 'maybe' is "
                                          "not a boolean; accepted words: true:"):
        system(tmp_path, "logStatistics = maybe\nmodules = src(Src)\n")


def test_logger_keys_naming_nothing_are_warned(tmp_path, caplog):
    body = "modules = src(Src)\n[logger]\nsrc = 1\ncontrol = 3\nbvs = 2\nscr = 3\n"
    with caplog.at_level(logging.WARNING), system(tmp_path, body):
        pass
    found = [m for m in messages(caplog) if "[logger]" in m]
    assert found == [f"{tmp_path / 'sys.conf'}:9: [logger] 'scr' names no module and no bvs "
                     "logger; module ids: src; did you mean 'src'?"]


def test_runtime_set_on_an_unknown_section_suggests(tmp_path, caplog):
    with system(tmp_path, "modules = src(Src)\n") as s, caplog.at_level(logging.WARNING):
        assert s.set_option("scr.limit=3") == []
    assert ("set scr.limit=3: no loaded module uses section [scr]; stored in the config; did "
            "you mean 'src'?") in messages(caplog)


def test_a_bad_value_does_not_hide_the_modules_other_problems():
    """One bad option value used to stop the check of that module: its unknown options
    and its connections were not looked at."""
    cfg = Config.from_string(textwrap.dedent("""
        [bvs]
        modules = c(Counter)
        modules += m(Multiply).inValu(c.out)
        [c]
        limit = -5
        strat = 3
        """), name="cascade.conf")
    text = "\n".join(str(p) for p in check_config(cfg))
    assert "limit" in text                  # the bad value
    assert "strat" in text                  # the unknown option of the same module
    assert "inValu" in text                 # the wiring of a module connected to it
    assert cfg.get("c", "limit", int) == -5     # the config is left as it was
