"""`--json` of `bvs modules`, `bvs dataset check` and `bvs eval`: one valid JSON document
on stdout and nothing else; progress and logs on stderr."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from bvs.cli.main import main
from bvs.dataset import layout
from bvs.eval.metrics import METRIC_KEYS
from bvs.testing.scenes import make_dataset

PRINTING_MODULE = textwrap.dedent('''
    import bvs

    print("hello from a user module at import")


    class Chatty(bvs.Module):
        """Prints when built."""

        out1 = bvs.Output(int, doc="a number")
        level = bvs.Option(int, 3, "a level", min=0)

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            print("hello from __init__")

        def execute(self):
            self.out1.send(1)
''')


def _bvs(*args, cwd=None):
    """Run the CLI in a fresh process: real file descriptors, as a script sees them."""
    return subprocess.run([sys.executable, "-m", "bvs.cli.main", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("json") / "ds")


def test_modules_json(tmp_path):
    (tmp_path / "Chatty.py").write_text(PRINTING_MODULE)
    proc = _bvs("modules", "--json", "--module-path", tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)                      # nothing but the JSON on stdout
    names = {d["name"]: d for d in data}
    assert names["GroundDetector"]["kind"] == "builtin"
    assert names["Chatty"] == {"name": "Chatty", "kind": "file",
                               "origin": str(tmp_path / "Chatty.py")}
    proc = _bvs("modules", "--json", "--module-path", tmp_path, "--describe", "Chatty")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert "hello from a user module" in proc.stderr   # its prints went to stderr
    assert data["name"] == "Chatty" and data["doc"] == "Prints when built."
    assert data["connectors"] == [{"name": "out1", "direction": "output", "type": "int",
                                   "doc": "a number"}]
    opt = next(o for o in data["options"] if o["name"] == "level")
    assert opt["type"] == "int" and opt["default"] == 3 and opt["min"] == 0


def test_modules_describe_json_in_process(capsys):
    assert main(["modules", "--describe", "GroundDetector", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["name"] == "GroundDetector"
    assert {c["name"] for c in data["connectors"]} >= {"in", "out1"}
    assert all({"name", "type", "default", "doc"} <= set(o) for o in data["options"])


def test_dataset_check_json(dataset, tmp_path):
    proc = _bvs("dataset", "check", dataset, "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["ok"] is True and data["dataset"] == str(dataset)
    assert [v["name"] for v in data["videos"]] == ["walk", "alley"]
    assert data["labelled"] == 6
    empty = tmp_path / "empty"
    (empty / "img").mkdir(parents=True)
    proc = _bvs("dataset", "check", empty, "--json")
    assert proc.returncode == 1
    data = json.loads(proc.stdout)
    assert data["ok"] is False and data["problems"] and data["videos"] == []


def test_eval_json(dataset, tmp_path):
    out = tmp_path / "out"
    proc = _bvs("eval", dataset, "--stereo", "gt", "--workers", "1", "--no-plots", "--json",
                "--out", out)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert "bvs eval" in proc.stderr                    # the progress bar went to stderr
    assert data["stereo"] == "gt" and data["frames"] == 6
    assert list(data["videos"]) == ["walk", "alley"]
    assert set(data["overall"]["mean"]) == set(METRIC_KEYS)
    results = json.loads((out / "results.json").read_text())
    assert data["overall"] == results["overall"]
    assert data["columns"]["acc_best"] != data["columns"]["acc_fixed"]
    assert data["files"]["results"] == str(out / "results.json")
    assert "roc_pr_grid" not in data["files"]           # --no-plots


def test_eval_json_is_strict_json_with_undefined_figures(dataset, tmp_path, capsys):
    """A video whose labels hold no accessible pixel has no ROC: null, not NaN."""
    import shutil

    import numpy as np

    ds = tmp_path / "ds"
    shutil.copytree(dataset, ds)
    for f in (30, 35, 40):
        layout.write_label(layout.label_path(ds, "walk", f), np.zeros((192, 256), bool))
    assert main(["eval", str(ds), "--stereo", "gt", "--workers", "1", "--quiet", "--no-plots",
                 "--json", "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text
    data = json.loads(text)
    assert data["videos"]["walk"]["mean"]["auc_roc"] is None


def test_errors_leave_stdout_empty(tmp_path):
    proc = _bvs("dataset", "check", tmp_path / "none", "--json")
    assert proc.returncode == 1
    assert json.loads(proc.stdout)["ok"] is False
    proc = _bvs("eval", tmp_path / "none", "--stereo", "gt", "--json", "--out", tmp_path / "o")
    assert proc.returncode == 2 and proc.stdout == ""
    assert "error" in proc.stderr and "Traceback" not in proc.stderr
