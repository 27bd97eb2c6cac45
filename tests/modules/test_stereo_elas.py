"""StereoELAS: standalone, option handling, geometry options, and through a config."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import bvs
from bvs import elas
from bvs.modules.StereoELAS import StereoELAS
from bvs.testing import feed, listen


def _pair(h=96, w=160, shift=6, seed=0):
    rng = np.random.default_rng(seed)
    right = rng.integers(0, 256, (h, w + shift)).astype(np.uint8)
    left = np.roll(right, shift, axis=1)
    return np.ascontiguousarray(left[:, shift:]), np.ascontiguousarray(right[:, shift:])




def test_standalone_matches_the_core_and_sends_outR_only_when_connected():
    left, right = _pair()
    m = StereoELAS("elas", disp_max=32)
    m.setup()
    assert m.execute() == bvs.Status.NOINPUT
    feed(m, "inL", left)
    feed(m, "inR", right)
    assert m.execute() == bvs.Status.OK
    d1, d2 = elas.match(left, right, elas.Params.thesis(), disp_max=32)
    np.testing.assert_array_equal(m.outL.value, d1)
    assert m.outL.value.dtype == np.float32
    assert m.outR.value is None                    # nothing connected: not computed
    assert m.execute() == bvs.Status.NOINPUT       # no new images

    m2 = StereoELAS("elas2", disp_max=32)
    feed(m2, "inL", left)
    feed(m2, "inR", right)
    sink = listen(m2, "outR")
    assert m2.execute() == bvs.Status.OK
    np.testing.assert_array_equal(sink.receive(), d2)


def test_colour_input_is_converted():
    left, right = _pair(seed=1)
    m = StereoELAS("elas", preset="robotics", disp_max=32)
    feed(m, "inL", np.dstack([left] * 3))
    feed(m, "inR", np.dstack([right] * 3))
    m.execute()
    np.testing.assert_array_equal(m.outL.value, elas.match(left, right, "robotics",
                                                           disp_max=32)[0])


def test_presets_and_parameter_options():
    assert StereoELAS("a").params() == elas.Params.thesis()
    assert StereoELAS("b", preset="middlebury").params() == elas.Params.middlebury()
    p = StereoELAS("c", preset="robotics", disp_max="100", filter_median="true").params()
    assert p == elas.Params.robotics().replace(disp_max=100, filter_median=True)
    m = StereoELAS("d")
    m.set_option("support_threshold", "0.8")
    assert m.params().support_threshold == 0.8
    with pytest.raises(bvs.ConfigError):
        StereoELAS("e", preset="fast")
    with pytest.raises(bvs.ConfigError):
        StereoELAS("f", gamma="x")
    with pytest.raises(bvs.BVSError, match="scalingFactor"):
        StereoELAS("g", scalingFactor=1.5).setup()


def test_discard_lines_cut_the_named_ends():
    left, right = _pair(h=120, seed=2)
    m = StereoELAS("elas", preset="robotics", disp_max=32, discardTopLines=20,
                   discardBottomLines=7)
    d1, _ = m.compute(left, right, want_right=False)
    assert d1.shape == left.shape
    assert (d1[:20] == -10).all() and (d1[-7:] == -10).all()
    core, _ = elas.match(left[20:-7], right[20:-7], "robotics", disp_max=32)
    np.testing.assert_array_equal(d1[20:-7], core)
    # the original cut the wrong end: make sure the top rows really are the top ones
    only_top = StereoELAS("t", preset="robotics", disp_max=32, discardTopLines=30)
    d, _ = only_top.compute(left, right, want_right=False)
    assert (d[:30] == -10).all() and (d[-20:] >= 0).any()


def test_scaling_factor_downscales_without_rescaling_disparities():
    left, right = _pair(h=120, w=200, shift=8, seed=3)
    m = StereoELAS("elas", preset="robotics", disp_max=32, scalingFactor=0.5)
    d1, d2 = m.compute(left, right)
    assert d1.shape == d2.shape == (60, 100)
    valid = d1 >= 0
    assert valid.mean() > 0.5
    assert abs(np.median(d1[valid]) - 4) <= 0.5          # 8 px at full size, 4 at half


def test_unequal_inputs_are_an_error():
    m = StereoELAS("elas")
    feed(m, "inL", np.zeros((40, 50), np.uint8))
    feed(m, "inR", np.zeros((40, 60), np.uint8))
    with pytest.raises(bvs.BVSError, match="differ"):
        m.execute()


SOURCE = '''
import numpy as np
import bvs

class PairSource(bvs.Module):
    outL = bvs.Output(np.ndarray)
    outR = bvs.Output(np.ndarray)
    shift = bvs.Option(int, 6, "disparity")

    def execute(self):
        rng = np.random.default_rng(0)
        right = rng.integers(0, 256, (96, 166)).astype(np.uint8)
        left = np.roll(right, self.shift, axis=1)
        self.outL.send(np.ascontiguousarray(left[:, 6:]))
        self.outR.send(np.ascontiguousarray(right[:, 6:]))
'''


def test_config_driven_pipeline(tmp_path):
    (tmp_path / "PairSource.py").write_text(SOURCE)
    conf = tmp_path / "elas.conf"
    conf.write_text(f"""
[bvs]
modulePath = "{tmp_path}"
modules = src(PairSource)
modules += elas(StereoELAS).inL(src.outL).inR(src.outR)

[elas]
preset = robotics
disp_max = 32
discardBottomLines = 10
""")
    with bvs.BVS(config=conf, log=False) as system:
        system.step(2)
        d = system.module("elas").outL.value
    assert d.shape == (96, 160) and d.dtype == np.float32
    assert (d[-10:] == -10).all()
    valid = d >= 0
    assert valid.mean() > 0.5 and np.median(d[valid]) == 6


def test_parameter_options_are_derived_from_params():
    opts = {o.name: o for o in StereoELAS.declared_options()}
    own = {"preset", "scalingFactor", "discardTopLines", "discardBottomLines", "onError"}
    fields = {f.name: f for f in dataclasses.fields(elas.Params)}
    assert set(opts) - own == set(fields)          # a new Params field is a new option
    for name, f in fields.items():
        assert opts[name].type.__name__ == f.type and opts[name].default is None
        assert opts[name].doc.startswith(f.metadata["doc"])


def test_default_preset_is_the_one_of_the_tools():
    from bvs.stereo import registry

    assert StereoELAS.preset.default == registry.get("elas").default_preset == "thesis"
    assert StereoELAS.preset.choices == tuple(elas.PRESETS)


def test_setup_logs_the_compile_line_only_when_the_cache_is_cold(monkeypatch, caplog):
    caplog.set_level("INFO", logger="bvs")
    for cold in (True, False):
        caplog.clear()
        monkeypatch.setattr(elas, "compile_pending", lambda cold=cold: cold)
        StereoELAS("elas").setup()
        assert (elas.COMPILE_MESSAGE in caplog.text) is cold
