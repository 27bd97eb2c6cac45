"""Modules and connectors (thesis 3.2.2, 3.2.3): ports, options, connection errors."""

from __future__ import annotations

import logging
import textwrap

import numpy as np
import pytest

import bvs
from bvs.connector import InputPort, OutputPort, types_compatible
from bvs.errors import ConfigError, ConnectError
from tests.support.framework import FAN, system


def wired(tp=object):
    out = OutputPort("out", tp)
    inp = InputPort("in", tp)
    inp.source = out
    out.readers.append(inp)
    return out, inp


def test_receive_peek_fresh():
    out, inp = wired()
    assert inp.receive() is None and inp.peek() is None and not inp.fresh
    out.send("a")
    assert inp.fresh
    assert inp.peek() == "a" and inp.fresh  # peek does not consume
    assert inp.receive() == "a"
    assert not inp.fresh
    assert inp.receive() is None  # nothing new since the last receive
    assert inp.peek() == "a"      # but the stale value is still there
    out.send("b")
    out.send("c")
    assert inp.receive() == "c"   # the newest value, no queue
    out.send("c")                 # the same value sent again is new data
    assert inp.receive() == "c"


def test_two_readers_have_their_own_freshness():
    out, a = wired()
    b = InputPort("b")
    b.source = out
    out.send(1)
    assert a.receive() == 1
    assert b.fresh and b.receive() == 1 and a.receive() is None


def test_unconnected_input():
    inp = InputPort("in")
    assert inp.receive() is None and inp.peek() is None
    assert not inp.fresh and not inp.connected


def test_send_is_by_reference_and_arrays_become_read_only():
    out, inp = wired(np.ndarray)
    img = np.zeros((4, 4), np.uint8)
    out.send(img)
    got = inp.receive()
    assert got is img
    assert not img.flags.writeable
    with pytest.raises(ValueError):
        got[0, 0] = 1
    lst = [1]
    out.send(lst)
    assert inp.receive() is lst


def test_active():
    out = OutputPort("out")
    assert not out.active
    _, inp = wired()
    assert inp.source.active


def test_active_in_a_system(tmp_path):
    with system(tmp_path, "modules = s(Src), t(Src)\nmodules += r(Rec).in(s.out)\n") as s:
        assert s.module("s").out.active
        assert not s.module("t").out.active


def test_standalone_module_options_and_ports():
    class M(bvs.Module):
        inValue = bvs.Input(int, name="in", doc="value")
        out = bvs.Output(int)
        blockSize = bvs.Option(int, 32, "block")
        mode = bvs.Option(str, "a", "mode", choices=("a", "b"))

        def execute(self):
            pass

    m = M("m", blockSize="16")
    assert m.blockSize == 16 and m.mode == "a" and m.onError == "skip"
    assert m.id == "m" and m.log.name == "bvs.m" and m.info is None
    assert set(m.inputs) == {"in"} and set(m.outputs) == {"out"}
    assert m.inValue is m.inputs["in"]
    assert m.options() == {"onError": "skip", "blockSize": 16, "mode": "a"}
    assert M().id == "M"
    with pytest.raises(ConfigError, match="has no option 'nope'"):
        M("m", nope=1)
    with pytest.raises(ConfigError, match="not one of"):
        M("m", mode="c")
    with pytest.raises(ConfigError, match="onError"):
        M("m", onError="explode")
    with pytest.raises(ConnectError, match="has no connector 'x'; it has: in \\(input\\), "
                                           "out \\(output\\)"):
        m.connector("x")
    dyn = m.add_output("out2", int)
    assert m.outputs["out2"] is dyn
    with pytest.raises(ConnectError, match="declared twice"):
        m.add_input("out2")


def test_options_from_config_section(tmp_path):
    with system(tmp_path, "modules = t(Typed.params)\n[params]\ngain = 2.5\n") as s:
        assert s.module("t").gain == 2.5
        assert s.module("t").frozen == 5


def test_unknown_option_key_warns(tmp_path, caplog):
    with caplog.at_level(logging.WARNING):
        s = system(tmp_path, "modules = t(Typed)\n[t]\ngain = 2\ngian = 3\n")
    s.quit()
    msgs = [r.getMessage() for r in caplog.records if r.name == "bvs.t"]
    assert any("unknown option 'gian'" in m and "sys.conf:7" in m for m in msgs), msgs


def test_unknown_option_warning_lists_the_declared_spellings(tmp_path, caplog):
    with caplog.at_level(logging.WARNING):
        s = system(tmp_path, "modules = t(Typed)\n[t]\ngian = 3\n")
    s.quit()
    [msg] = [r.getMessage() for r in caplog.records if "unknown option 'gian'" in r.getMessage()]
    assert "known: frozen, gain, onError;" in msg, msg   # not the lower-cased lookup keys


def test_option_conversion_error_names_file_line(tmp_path):
    with pytest.raises(ConfigError, match=r"sys\.conf:6: option t\.gain .*cannot convert "
                                          r"'fast' to float"):
        system(tmp_path, "modules = t(Typed)\n[t]\ngain = fast\n")


def test_forward_references(tmp_path):
    with system(tmp_path, "modules = r(Rec).in(b.out)\nmodules += b(Twice).inValue(a.out)\n"
                          "modules += a(Src)\n") as s:
        s.step(4)
        # a runs after b, b after r, all in the main pool: each hop backwards in config
        # order costs one round
        assert s.module("r").seen == [(0, None), (1, None), (2, 2), (3, 4)]


@pytest.mark.parametrize("spec, message", [
    ("r(Rec).in(ghost.out)", "unknown module 'ghost'; loaded modules: s, r"),
    ("r(Rec).in(s.nothing)", "s.nothing is no connector, not an output; connectors of s: "
                             "out (output)"),
    ("r(Rec).bogus(s.out)", "'bogus' is no connector, not an input; connectors of r: "
                            "in (input)"),
    ("t(Twice).out(s.out)", "'out' is an output, not an input; connectors of t: "
                            "inValue (input), out (output)"),
    ("t(Twice).inValue(s.out)\nmodules += u(Twice).inValue(t.inValue)",
     "t.inValue is an input, not an output; connectors of t: inValue (input), out (output)"),
])
def test_connection_errors_list_connectors(tmp_path, spec, message):
    with pytest.raises(ConnectError) as exc:
        system(tmp_path, f"modules = s(Src)\nmodules += {spec}\n")
    assert message in str(exc.value)


def test_doubly_connected_input(tmp_path):
    with pytest.raises(ConfigError, match="connected twice"):
        system(tmp_path, "modules = s(Src), t(Src)\nmodules += r(Rec).in(s.out).in(t.out)\n")
    s = system(tmp_path, "modules = s(Src), t(Src)\nmodules += r(Rec).in(s.out)\n")
    try:
        h = s.modules["r"]
        h.instance.inputs["in"].source = s.module("t").out  # connected behind the spec's back
        with pytest.raises(ConnectError, match="input 'in' is already connected to t.out"):
            s._connect_one(h, "in")
    finally:
        s.quit()


def test_type_mismatch_and_switch(tmp_path):
    body = "modules = t(Typed)\nmodules += u(Typed).inInt(t.outStr).inArray(t.outArray)\n"
    with pytest.raises(ConnectError, match=r"type mismatch: t\.outStr sends str, input "
                                           r"'inInt' expects int .*connectorTypeMatching"):
        system(tmp_path, body)
    with system(tmp_path, body + "[bvs]\nconnectorTypeMatching = off\n") as s:
        assert s.module("u").inputs["inInt"].source is s.module("t").outputs["outStr"]


def test_types_compatible():
    assert types_compatible(bool, int) and not types_compatible(int, bool)
    assert types_compatible(object, np.ndarray) and types_compatible(np.ndarray, object)
    assert types_compatible(int, (int, float)) and not types_compatible((int, str), int)


def test_status_values_and_none_is_ok():
    assert [s.name for s in bvs.Status] == ["OK", "NOINPUT", "FAIL", "WAIT", "DONE", "SHUTDOWN"]

    class N(bvs.Module):
        def execute(self):
            return None

    assert N().execute() is None
    with pytest.raises(NotImplementedError):
        bvs.Module("x").execute()


def test_dynamic_connectors_connect_through_the_config(tmp_path):
    fan = tmp_path / "mods" / "Fan.py"
    fan.parent.mkdir(parents=True)
    fan.write_text(textwrap.dedent(FAN))
    body = "modules = f(Fan)\nmodules += r(Rec).in(f.out3)\n"
    with system(tmp_path, body + "[f]\nnumNodes = 3\n") as s:
        assert set(s.module("f").outputs) == {"out1", "out2", "out3"}
        s.step(2)
        assert s.module("r").seen == [(0, 300), (1, 301)]
    with pytest.raises(ConnectError, match="f.out3 is no connector.*out1 \\(output\\), "
                                           "out2 \\(output\\)"):
        system(tmp_path, "modules = f(Fan)\nmodules += r(Rec).in(f.out3)\n")


def test_option_config_name_differs_from_attribute():
    class M(bvs.Module):
        n = bvs.Option(int, 1, "nodes", name="numNodes")

        def execute(self):
            pass

    cfg = bvs.Config.from_string("[m]\nNUMNODES = 3\n")
    assert M("m", config=cfg).n == 3
    assert M("m", numNodes=4).n == 4 and M("m", n=5).n == 5
    assert M("m", config=cfg, section="other").n == 1  # another section: the default
    assert [o.name for o in M.declared_options()] == ["onError", "numNodes"]


# -- hot swap rebinding (Module.rebind) and fault() --------------------------------------------


def test_rebind_initialises_new_options_like_init_without_sharing_defaults():
    class V1(bvs.Module):
        out = bvs.Output(int)

        def execute(self):
            pass

    class V2(bvs.Module):
        out = bvs.Output(int)
        tags = bvs.Option(list[str], ["x"], "a mutable default")
        gain = bvs.Option(float, 1.0, "read from the config on rebind")

        def execute(self):
            pass

    cfg = bvs.Config.from_string("[a]\ngain = 2.5\n")
    a, b = V1("a", config=cfg), V1("b", config=cfg)
    a.state = "kept"
    for m in (a, b):
        assert m.rebind_problems(V2) == []
        m.rebind(V2)
    assert type(a) is V2 and a.state == "kept" and a.out is a.outputs["out"]
    assert a.gain == 2.5 and b.gain == 1.0
    a.tags.append("y")
    assert b.tags == ["x"] and V2.tags.default == ["x"]  # no default shared or changed


def test_fault_is_logged_and_counted(caplog):
    from bvs.info import SystemInfo

    class Rec(bvs.Module):
        def execute(self):
            self.fault("could not write frame 3")

    info = SystemInfo()
    m = Rec("rec", info=info)
    with caplog.at_level(logging.ERROR, logger="bvs.rec"):
        m.execute()
        Rec("alone").execute()  # without a system: logged only
    assert [r.getMessage() for r in caplog.records] == ["fault: could not write frame 3"] * 2
    assert info.tally.faults == {"rec": 1} and bool(info.tally)
