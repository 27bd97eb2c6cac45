"""Loader and hot swap (thesis 3.3.1): resolution order, errors, load/unload, hotswap."""

from __future__ import annotations

import logging
import os
import sys
import textwrap
import time

import pytest

import bvs
from bvs.errors import LoaderError
from bvs.loader import Loader
from tests.support.framework import system, write_libraries


def module_file(directory, name, body):
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.py"
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return path


def source_for(name, marker):
    return f'''
        import bvs

        class {name}(bvs.Module):
            out = bvs.Output(object)
            def execute(self):
                self.out.send("{marker}")
    '''


@pytest.fixture
def entry_points(tmp_path, monkeypatch):
    """A fake installed distribution with ``bvs.modules`` entry points on sys.path."""
    site = tmp_path / "site"
    pkg = site / "bvs_testcollection"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    module_file(pkg, "Shadow", source_for("Shadow", "entrypoint"))
    module_file(pkg, "Counter", source_for("Counter", "entrypoint counter"))
    module_file(pkg, "EpOnly", source_for("EpOnly", "entrypoint only"))
    dist = site / "bvs_testcollection-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: bvs-testcollection\n"
                                   "Version: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[bvs.modules]\n"
        "Shadow = bvs_testcollection.Shadow:Shadow\n"
        "Counter = bvs_testcollection.Counter:Counter\n"
        "EpOnly = bvs_testcollection.EpOnly\n")  # a Python module holding class EpOnly
    monkeypatch.syspath_prepend(str(site))
    # each test has its own copy of the package: forget the one an earlier test imported
    for name in [n for n in sys.modules if n.split(".")[0] == "bvs_testcollection"]:
        monkeypatch.delitem(sys.modules, name)
    yield site
    for name in [n for n in sys.modules if n.split(".")[0] == "bvs_testcollection"]:
        del sys.modules[name]


def test_resolution_order(tmp_path, entry_points):
    d = tmp_path / "path"
    module_file(d, "Shadow", source_for("Shadow", "file"))
    module_file(d, "Counter", source_for("Counter", "file counter"))
    module_file(d, "FileOnly", source_for("FileOnly", "file only"))
    loader = Loader([str(d)])
    assert loader.find("Counter").kind == "builtin"   # built-in beats both
    assert loader.find("Shadow").kind == "entrypoint"  # entry point beats modulePath
    assert loader.find("EpOnly").kind == "entrypoint"
    assert loader.find("FileOnly").kind == "file"
    import bvs.modules.Counter as builtin_counter

    assert loader.load_class("Counter") is builtin_counter.Counter
    for lib, marker in (("Shadow", "entrypoint"), ("EpOnly", "entrypoint only"),
                        ("FileOnly", "file only")):
        m = loader.load_class(lib)(lib)
        m.execute()
        assert m.out.value == marker
    listed = {r.name: r.kind for r in loader.available()}
    assert listed["Counter"] == "builtin" and listed["Shadow"] == "entrypoint"
    assert listed["FileOnly"] == "file" and listed["Printer"] == "builtin"


def test_not_found_lists_the_search_path(tmp_path):
    loader = Loader([str(tmp_path / "a"), str(tmp_path / "b")])
    with pytest.raises(LoaderError) as exc:
        loader.load_class("Nowhere")
    msg = str(exc.value)
    assert "'Nowhere' not found" in msg and "bvs.modules" in msg
    assert str(tmp_path / "a") in msg and str(tmp_path / "b") in msg
    assert "no modulePath set" in str(pytest.raises(LoaderError, Loader().find, "X").value)


def test_file_without_the_class_or_broken(tmp_path):
    d = tmp_path / "p"
    module_file(d, "Wrong", source_for("Other", "x"))
    module_file(d, "Broken", "import bvs\nclass Broken(bvs.Module:\n")
    module_file(d, "NotModule", "class NotModule:\n    pass\n")
    loader = Loader([str(d)])
    with pytest.raises(LoaderError, match="defines no bvs.Module subclass named 'Wrong'"):
        loader.load_class("Wrong")
    with pytest.raises(LoaderError, match="cannot import module library 'Broken'.*SyntaxError"):
        loader.load_class("Broken")
    with pytest.raises(LoaderError, match="no bvs.Module subclass"):
        loader.load_class("NotModule")


def test_module_path_relative_to_config_colon_and_comma(tmp_path, monkeypatch):
    module_file(tmp_path / "one", "A1", source_for("A1", "a"))
    module_file(tmp_path / "two", "B2", source_for("B2", "b"))
    module_file(tmp_path / "three", "C3", source_for("C3", "c"))
    conf = tmp_path / "conf" / "sys.conf"
    conf.parent.mkdir()
    conf.write_text("[bvs]\nmodulePath = ../one:../two, ../three\n"
                    "modules = a(A1), b(B2), c(C3)\n")
    monkeypatch.chdir(tmp_path / "one")
    with bvs.BVS(config=conf, log=False) as s:
        s.step()
        assert [s.module(m).out.value for m in "abc"] == ["a", "b", "c"]


def test_system_not_found_error(tmp_path):
    with pytest.raises(LoaderError, match="'Ghost' not found; searched: .*modulePath: .*mods"):
        system(tmp_path, "modules = g(Ghost)\n")


def test_runtime_load_and_unload(tmp_path):
    with system(tmp_path, "modules = s(Src)\n") as s:
        s.step(2)
        r = s.load_module("r(Rec).in(s.out)")
        assert s.module("r") is r and r.info is s.info
        s.step(2)
        assert r.seen == [(2, 3), (3, 4)]
        s.unload_module("r")
        assert "r" not in s.modules and r.torn_down == 1 and not s.module("s").out.active
        with pytest.raises(bvs.BVSError, match="no module 'r'; loaded: s"):
            s.unload_module("r")
        with pytest.raises(bvs.ConnectError):
            s.load_module("q(Rec).in(nobody.out)")
        assert "q" not in s.modules
        with pytest.raises(bvs.ConfigError, match="already loaded"):
            s.load_module("s(Src)")
        s.unload_module("s")
        s.load_module("s(Src)")
        s.load_module("r2(Rec).in(s.out)")
        s.step()
        assert s.module("r2").seen == [(4, 5)]


SWAP_V1 = '''
    import bvs

    class Swap(bvs.Module):
        inValue = bvs.Input(int)
        out = bvs.Output(object)
        factor = bvs.Option(int, 10, "factor")

        def setup(self):
            self.count = 0
            self.swaps = 0

        def execute(self):
            self.inValue.receive()
            self.count += 1
            self.out.send(self.count * self.factor)
'''
SWAP_V2 = SWAP_V1.replace("self.count * self.factor", "self.count * self.factor + 1") \
    .replace("    def setup", '''    extra = bvs.Option(str, "new", "an option new in v2")

        def on_hotswap(self):
            self.swaps += 1

        def setup''')
SWAP_SAME_SIZE = SWAP_V1.replace("self.count * self.factor", "self.count - self.factor")


def swap_files(tmp_path, conf_name, conf_text):
    """``mods/`` with the test libraries and Swap (SWAP_V1), and the config ``conf_name``
    holding ``conf_text``: (config path, Swap.py path)."""
    write_libraries(tmp_path / "mods")
    path = module_file(tmp_path / "mods", "Swap", SWAP_V1)
    conf = tmp_path / conf_name
    conf.write_text(conf_text)
    return conf, path


def refused_swap(s, path, source, caplog) -> list[str]:
    """Write ``source`` as Swap.py and hot-swap ``w``, which must fail: the messages that
    logged "hotswap w failed, keeping the old code"."""
    path.write_text(source)
    with caplog.at_level(logging.ERROR, logger="bvs.system"):
        assert s.hotswap("w") is False
    return [r.getMessage() for r in caplog.records
            if "hotswap w failed, keeping the old code" in r.getMessage()]


@pytest.fixture
def swap_system(tmp_path, monkeypatch):
    # Write bytecode caches (PYTHONDONTWRITEBYTECODE may be set): a stale .pyc must not win.
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    conf, path = swap_files(tmp_path, "swap.conf",
                            "[bvs]\nmodulePath = mods\nmodules = s(Src)\n"
                            "modules += w(Swap).inValue(s.out)\nmodules += +r(Rec).in(w.out)\n")
    with bvs.BVS(config=conf, log=False) as s:
        yield s, path


def test_hotswap_keeps_state_and_connections(swap_system, caplog):
    s, path = swap_system
    s.step(3)
    w = s.module("w")
    assert w.out.value == 30
    path.write_text(textwrap.dedent(SWAP_V2), encoding="utf-8")
    assert s.hotswap("w") is True
    assert s.module("w") is w and type(w).__name__ == "Swap" and w.swaps == 1
    assert w.count == 3 and w.extra == "new" and w.factor == 10
    assert w.inputs["inValue"].source is s.module("s").out and w.out.readers
    s.step(2)
    assert w.out.value == 51  # count 5, new formula
    assert s.module("r").seen[-1] == (4, 41)  # r is in its own pool: one round late


def test_hotswap_same_size_edit_within_a_second(swap_system):
    s, path = swap_system
    s.step(1)
    assert len(SWAP_SAME_SIZE) == len(SWAP_V1)
    assert list((path.parent / "__pycache__").glob("Swap.*.pyc"))
    st = path.stat()
    path.write_text(textwrap.dedent(SWAP_SAME_SIZE), encoding="utf-8")
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))  # the editor kept the mtime
    assert s.hotswap("w")
    s.step(1)
    assert s.module("w").out.value == 2 - 10


def test_hotswap_broken_source_keeps_old_code(swap_system, caplog):
    s, path = swap_system
    s.step(2)
    failed = refused_swap(s, path, "import bvs\nclass Swap(bvs.Module)\n    pass\n", caplog)
    assert any("SyntaxError" in m for m in failed)
    path.write_text(textwrap.dedent(SWAP_V1.replace("class Swap", "class Renamed")))
    assert s.hotswap("w") is False
    s.step(1)
    assert s.module("w").out.value == 30 and s.module("w").count == 3
    path.write_text(textwrap.dedent(SWAP_V2))  # fixed again: the swap works
    assert s.hotswap("w") is True
    s.step(1)
    assert s.module("w").out.value == 41


def test_hotswap_while_running_in_background(swap_system):
    s, path = swap_system
    s.run(block=False)
    deadline = time.time() + 10
    while s.info.round < 20 and time.time() < deadline:
        time.sleep(0.005)
    path.write_text(textwrap.dedent(SWAP_V2), encoding="utf-8")
    assert s.hotswap("w") is True  # applied between two rounds while running
    assert s.running
    swapped_at = s.info.round
    while s.info.round < swapped_at + 5 and time.time() < deadline:
        time.sleep(0.005)
    s.pause()
    w = s.module("w")
    assert not s.running and w.count == s.info.round and w.swaps == 1
    assert w.out.value == w.count * 10 + 1


def test_hotswap_unknown_id(swap_system):
    s, _ = swap_system
    with pytest.raises(bvs.BVSError, match="no module 'nope'"):
        s.hotswap("nope")


def test_hotswap_rebinds_every_instance_of_the_library(tmp_path):
    conf, path = swap_files(tmp_path, "two.conf",
                            "[bvs]\nmodulePath = mods\nmodules = a(Swap), +b(Swap)\n")
    with bvs.BVS(config=conf, log=False) as s:
        s.step(1)
        path.write_text(textwrap.dedent(SWAP_V2))
        assert s.hotswap("a")
        s.step(1)
        assert s.module("a").out.value == 21 and s.module("b").out.value == 21
        assert type(s.module("a")) is type(s.module("b"))


@pytest.mark.parametrize("library", ["Shadow", "EpOnly"])
def test_hotswap_of_an_entry_point_library(tmp_path, entry_points, library):
    cfg = bvs.Config.from_string(f"[bvs]\nmodules = m({library})\n")
    with bvs.BVS(config=cfg, log=False) as s:
        s.step()
        old = s.module("m").out.value
        module_file(entry_points / "bvs_testcollection", library,
                    source_for(library, "swapped entry point"))
        assert s.hotswap("m") is True
        s.step()
        assert old != "swapped entry point"
        assert s.module("m").out.value == "swapped entry point"


def test_helper_libraries_load(tmp_path):
    with system(tmp_path, "modules = s(Src)\nmodules += r(Rec).in(s.out)\n") as s:
        s.step(2)
        assert s.module("r").seen == [(0, 1), (1, 2)]


# -- SystemExit in module code is contained (issue 9, section 3) ---------------------------


def test_sys_exit_at_import_is_a_load_error(tmp_path):
    module_file(tmp_path / "mods", "Quitter", "import sys\nsys.exit(4)\n")
    with pytest.raises(LoaderError, match=r"cannot import module library 'Quitter' from .*"
                                          r"Quitter.py: the module called sys.exit\(4\)"):
        system(tmp_path, "modules = q(Quitter)\n")
    with system(tmp_path, "modules = s(Src)\n") as s:  # at runtime: the system goes on
        with pytest.raises(LoaderError, match=r"sys.exit\(4\)"):
            s.load_module("q(Quitter)")
        assert s.step(2) == 2 and list(s.modules) == ["s"]


EXIT_IN = '''
    import sys
    import bvs

    class ExitIn(bvs.Module):
        where = bvs.Option(str, "", "init or setup")

        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            if self.where == "init":
                sys.exit("no camera")

        def setup(self):
            if self.where == "setup":
                raise SystemExit(5)

        def execute(self):
            pass
'''


@pytest.mark.parametrize("where, message", [
    ("init", "module 'x' (ExitIn): constructor failed: the module called sys.exit('no camera')"),
    ("setup", "module 'x' (ExitIn): setup failed: the module called sys.exit(5)"),
])
def test_sys_exit_in_constructor_or_setup_is_a_setup_error(tmp_path, where, message):
    from bvs.errors import SetupError

    module_file(tmp_path / "mods", "ExitIn", EXIT_IN)
    with pytest.raises(SetupError) as exc:
        system(tmp_path, f"modules = x(ExitIn)\n[x]\nwhere = {where}\n")
    assert str(exc.value) == message


def test_sys_exit_at_hotswap_keeps_the_old_code(swap_system, caplog):
    s, path = swap_system
    s.step(2)
    failed = refused_swap(s, path, "import sys\nsys.exit(7)\n", caplog)
    assert any("sys.exit(7)" in m for m in failed)
    s.step(1)
    assert s.module("w").out.value == 30  # the old code: count 3 * factor 10


def test_sys_exit_in_on_hotswap_is_logged(swap_system, caplog):
    s, path = swap_system
    s.step(1)
    path.write_text(textwrap.dedent(SWAP_V2.replace("self.swaps += 1", "raise SystemExit(2)")))
    with caplog.at_level(logging.ERROR):
        assert s.hotswap("w") is True
    assert any(r.name == "bvs.w" and "on_hotswap() failed" in r.getMessage()
               for r in caplog.records)
    s.step(1)
    assert s.module("w").out.value == 21


# -- hot swap re-checks the connections of the new class ------------------------------------

SWAP_NO_OUT = SWAP_V1.replace("out = bvs.Output(object)", "result = bvs.Output(object)") \
    .replace("self.out.send", "self.result.send")
SWAP_STR_IN = SWAP_V1.replace("inValue = bvs.Input(int)", "inValue = bvs.Input(str)")


def test_hotswap_refuses_to_drop_a_connected_output(swap_system, caplog):
    s, path = swap_system
    s.step(2)
    failed = refused_swap(s, path, textwrap.dedent(SWAP_NO_OUT), caplog)
    assert s.hotswap_error.startswith("module 'w': output 'out' is connected to r.in but the "
                                      "new Swap has no output 'out'")
    assert failed
    w = s.module("w")
    s.step(1)
    assert w.out.value == 30 and "result" not in w.outputs  # old code, old connectors
    # with the reader unloaded first, the same swap goes through
    s.unload_module("r")
    assert s.hotswap("w") is True
    assert "out" not in w.outputs and not hasattr(w, "out") and "result" in w.outputs
    s.step(1)
    assert w.result.value == 40


def test_hotswap_refuses_a_connector_type_that_no_longer_fits(swap_system):
    s, path = swap_system
    path.write_text(textwrap.dedent(SWAP_STR_IN))
    assert s.hotswap("w") is False
    assert s.hotswap_error.startswith("module 'w': input 'inValue' now expects str, which does "
                                      "not fit s.out (int)")
    assert s.module("w").inputs["inValue"].type is int


def test_hotswap_type_change_allowed_without_type_matching(tmp_path):
    conf, path = swap_files(tmp_path, "nt.conf",
                            "[bvs]\nmodulePath = mods\nconnectorTypeMatching = off\n"
                            "modules = s(Src)\nmodules += w(Swap).inValue(s.out)\n")
    with bvs.BVS(config=conf, log=False) as s:
        path.write_text(textwrap.dedent(SWAP_STR_IN))
        assert s.hotswap("w") is True
        assert s.module("w").inputs["inValue"].type is str
        assert s.module("w").inputs["inValue"].source is s.module("s").out
