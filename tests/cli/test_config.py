"""``bvs config CONF --check`` and the same check in ``bvs run`` before round 0."""

from __future__ import annotations

import json

import pytest

from bvs.cli.main import main
from tests.support.framework import write_conf

BAD = """\
    modules = src(Src)
    modules += rec(Rec).in(src.outt)
    module += t(Twice).inValue(src.out)
    modules += r2(Recc)
    logColors = maybe
    [rec]
    onError = never
    [scalr]
    x = 1
    """


def test_check_prints_every_problem_with_file_line_and_exits_1(tmp_path, capsys):
    conf = write_conf(tmp_path, BAD)
    assert main(["config", str(conf), "--check", "--set", "nosuch.k=1"]) == 1
    out = capsys.readouterr().out.splitlines()
    c = str(conf)
    assert out[0].startswith(
        f"warning: {c}:6: unknown option 'module' in section [bvs]; known: modules, modulePath, "
        "parallelism, connectorTypeMatching, minRoundTime, logStatistics, logSystem, "
        "logVerbosity, logConsole, logFile, logColors")
    assert out[0].endswith("; did you mean 'modules'?")
    assert out[1:-1] == [
        f"error: {c}:8: option bvs.logColors: 'maybe' is not a boolean; accepted words: true: 1 "
        "true True TRUE on On ON yes Yes YES; false: 0 false False FALSE off Off OFF no No NO",
        f"error: {c}:10: option rec.onError of module 'rec': 'never' is not one of ['skip', "
        "'unload', 'shutdown']",
        f"error: {c}:7: module 'r2': module library 'Recc' not found; searched: built-in package "
        "bvs.modules; entry points of group 'bvs.modules'; modulePath: "
        f"{tmp_path / 'mods'}; did you mean 'Rec'?",
        # rec's bad onError does not hide its wiring: it is checked with the default
        f"error: {c}:5: module 'rec' (rec(Rec).in(src.outt)): src.outt is no connector, not "
        "an output; connectors of src: out (output); did you mean 'out'?",
        f"warning: {c}:12: section 'scalr' is not used by any module; modules read: src, rec, r2",
        "warning: --set nosuch.k=1: section 'nosuch' is not used by any module; modules read: "
        "src, rec, r2",
    ]
    assert out[-1] == f"{c}: 4 error(s), 3 warning(s)"
    # with the option fixed, the wiring of rec is still reported
    assert main(["config", str(conf), "--check", "--set", "rec.onError=skip"]) == 1
    out = capsys.readouterr().out
    assert (f"error: {c}:5: module 'rec' (rec(Rec).in(src.outt)): src.outt is no connector, not "
            "an output; connectors of src: out (output); did you mean 'out'?") in out


def test_check_of_a_clean_config_exits_0(tmp_path, capsys):
    conf = write_conf(tmp_path, "modules = src(Src)\nmodules += rec(Rec).in(src.out)\n"
                                "[src]\nlimit = 3\n")
    assert main(["config", str(conf), "--check"]) == 0
    assert capsys.readouterr().out == f"{conf}: ok\n"


def test_check_json(tmp_path, capsys):
    conf = write_conf(tmp_path, "modules = src(Src)\n[src]\nlimit = on\n")
    assert main(["config", str(conf), "--check", "--json"]) == 1
    [p] = json.loads(capsys.readouterr().out)
    assert p["severity"] == "error"
    assert p["message"] == (f"{conf}:6: option src.limit of module 'src': cannot convert 'on' "
                            "to int")


def test_check_reports_parse_faults_of_every_line(tmp_path, capsys):
    conf = tmp_path / "p.conf"
    conf.write_text("[a]\nno equals\n[b\nx = 'open\n", encoding="utf-8")
    assert main(["config", str(conf), "--check"]) == 1
    out = capsys.readouterr().out
    for line in (2, 3, 4):
        assert f"error: {conf}:{line}: " in out
    assert main(["config", str(tmp_path / "missing.conf"), "--check"]) == 1
    assert "cannot read config file" in capsys.readouterr().out
    assert main(["config", "--check"]) == 2


def test_check_the_shipped_examples(capsys):
    from pathlib import Path

    examples = Path(__file__).resolve().parents[2] / "examples"
    for conf in ("counter.conf", "ground_detection.conf"):
        assert main(["config", str(examples / conf), "--check"]) == 0, capsys.readouterr().out


def test_run_refuses_a_config_with_errors_before_round_0(tmp_path, capsys):
    marker = tmp_path / "ran"
    conf = write_conf(tmp_path, f"""\
        modules = src(Src)
        modules += rec(Recc).in(src.out)
        [src]
        limit = -3
        [unused]
        path = {marker}
        """)
    assert main(["run", str(conf), "--no-shell", "--rounds", "3"]) == 2
    err = capsys.readouterr().err
    assert f"bvs run: error: {conf}:5: module 'rec': module library 'Recc' not found" in err
    assert "bvs run: warning:" in err and "section 'unused' is not used" in err
    assert "nothing was started" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("argv, what", [
    (["--rounds", "-1"], "argument --rounds: '-1' is not a whole number >= 0"),
    (["--rounds", "x"], "argument --rounds: 'x' is not a whole number"),
])
def test_run_refuses_negative_rounds(tmp_path, capsys, argv, what):
    conf = write_conf(tmp_path, "modules = src(Src)\n")
    with pytest.raises(SystemExit) as exc:
        main(["run", str(conf), "--no-shell", *argv])
    assert exc.value.code == 2
    assert what in capsys.readouterr().err


def test_eval_refuses_negative_workers(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["eval", str(tmp_path), "--workers", "-3"])
    assert exc.value.code == 2
    assert "argument --workers: '-3' is not a whole number >= 1" in capsys.readouterr().err


@pytest.mark.parametrize("argv, what", [
    (["label", "DATA", "--step", "0"], "argument --step: '0' is not a whole number >= 1"),
    (["label", "DATA", "--start", "-5"], "argument --start: '-5' is not a whole number >= 0"),
    (["sim", "OUT", "--supersample", "-1"],
     "argument --supersample: '-1' is not a whole number >= 1"),
])
def test_other_commands_refuse_negative_counts(capsys, argv, what):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert what in capsys.readouterr().err


def test_run_refuses_set_on_an_unknown_option_and_a_system_without_modules(tmp_path, capsys):
    conf = write_conf(tmp_path, "modules = src(Src)\n[src]\nlimit = 2\n")
    assert main(["run", str(conf), "--no-shell", "--set", "src.limmit=3"]) == 2
    err = capsys.readouterr().err
    assert ("bvs run: error: --set src.limmit=3: unknown option 'limmit' in section [src] for "
            "module src (Src)") in err
    assert err.splitlines()[0].endswith("did you mean 'limit'?")
    empty = tmp_path / "e.conf"
    empty.write_text("[bvs]\nlogStatistics = off\n", encoding="utf-8")
    assert main(["run", str(empty), "--no-shell"]) == 2
    assert (f"bvs run: error: {empty}: [bvs] modules declares no modules: nothing to run"
            in capsys.readouterr().err)
    # in a file, an unknown option stays a warning
    assert main(["config", str(write_conf(tmp_path, "modules = src(Src)\n[src]\nlimmit = 3\n")),
                 "--check"]) == 1
    assert capsys.readouterr().out.startswith(f"warning: {tmp_path / 'sys.conf'}:6: unknown "
                                              "option 'limmit'")
