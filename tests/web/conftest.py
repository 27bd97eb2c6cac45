"""Shared by the GUI's browser tests: a running chain with a pool, served by the GUI."""

from __future__ import annotations

import pytest

import bvs
from bvs.web.gui import start_gui
from tests.support.framework import write_conf

SCALE = '''
import bvs

class Scale(bvs.Module):
    """out = factor * in."""
    inValue = bvs.Input(int)
    out = bvs.Output(int)
    factor = bvs.Option(int, 1, "multiplier", min=0)

    def execute(self):
        v = self.inValue.receive()
        if v is None:
            return bvs.Status.NOINPUT
        self.out.send(self.factor * v)
'''
# s in main, k in a pool of its own, r in main: k doubles s's value of the previous round
CHAIN = "modules = s(Src)\nmodules += +k(Scale).inValue(s.out)\nmodules += r(Rec).in(k.out)\n"



@pytest.fixture
def chain(tmp_path):
    conf = write_conf(tmp_path, CHAIN + "[k]\nfactor = 2\n")
    (tmp_path / "mods" / "Scale.py").write_text(SCALE)
    s = bvs.BVS(config=conf, log=False)
    srv = start_gui(s)
    yield s, srv, tmp_path
    srv.shutdown()
    s.quit()
