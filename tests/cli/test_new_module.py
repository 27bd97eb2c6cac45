"""``bvs new-module``: names of built-in module libraries are refused unless --force."""

from __future__ import annotations

import pytest

from bvs.cli.cmd_new_module import builtin_libraries, create
from bvs.cli.main import main
from bvs.errors import BVSError


def test_builtin_libraries_are_the_shipped_modules():
    names = builtin_libraries()
    assert {"Counter", "Printer", "CaptureCV", "StereoELAS", "GroundDetector"} <= set(names)
    assert not any(n.startswith("_") for n in names)


@pytest.mark.parametrize("name", ["Counter", "CaptureCV", "COUNTER", "Printer"])
def test_refuses_a_builtin_name(tmp_path, capsys, name):
    assert main(["new-module", name, "--dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    builtin = next(b for b in builtin_libraries() if b.lower() == name.lower())
    assert err.strip() == (f"bvs new-module: error: module name {name!r} is the built-in module "
                           f"library {builtin!r}: configs would load the built-in one, never "
                           "this module; pick another name (or pass --force)")
    assert list(tmp_path.iterdir()) == []


def test_force_writes_it_anyway(tmp_path, capsys):
    assert main(["new-module", "Counter", "--dir", str(tmp_path), "--force"]) == 0
    assert (tmp_path / "Counter.py").is_file()
    assert "wrote" in capsys.readouterr().out


def test_create_api(tmp_path):
    with pytest.raises(BVSError, match="built-in module library 'Printer'"):
        create("Printer", str(tmp_path))
    assert sorted(p.rsplit("/", 1)[-1] for p in create("Tally", str(tmp_path))) == [
        "Tally.conf", "Tally.py", "test_Tally.py"]


def test_the_hint_runs_from_where_the_user_is(tmp_path, capsys, monkeypatch):
    """The printed `bvs run DIR/NAME.conf` works as typed, from the current directory."""
    monkeypatch.chdir(tmp_path)
    assert main(["new-module", "EdgeDetector", "--dir", "mymodules"]) == 0
    hint = capsys.readouterr().out.strip().splitlines()[-1]
    assert hint == ("try it: bvs run mymodules/EdgeDetector.conf; test it: "
                    "python -m pytest mymodules/test_EdgeDetector.py")
    assert main(["run", "mymodules/EdgeDetector.conf", "--no-shell", "--rounds", "2"]) == 0
