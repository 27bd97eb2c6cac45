"""GroundDetector builds only the outputs something reads (issue 14); the connected ones
are the same as when everything is connected, and the same as the core's."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import bvs
from bvs import ground
from bvs.ground.section import GroundResult
from bvs.modules.GroundDetector import GroundDetector
from bvs.testing import feed, listen
from bvs.testing.scenes import add_box, ground_plane

OUTPUTS = ("out1", "outMask", "outScore", "outAngles")


def _disparity():
    return add_box(ground_plane(pitch=0.45), 192, 320, 150, 290)


def _run(connected, d, image=None):
    g = GroundDetector("ground", blockSize=32, minValidFraction=0.5)
    feed(g, "in").send(d, stamp=1)
    if image is not None:
        feed(g, "inImage").send(image, stamp=1)     # the disparity's frame: drawn on
    ports = {name: listen(g, name) for name in connected}
    assert g.execute() == bvs.Status.OK
    return g, {name: port.receive() for name, port in ports.items()}


def test_only_connected_outputs_are_sent():
    g, got = _run(("out1",), _disparity())
    assert g.out1.version == 1 and got["out1"] is not None
    assert g.outMask.version == g.outScore.version == g.outAngles.version == 0


def test_unconnected_outputs_are_not_computed(monkeypatch):
    """With out1 alone connected, the per-pixel score is never expanded."""
    def boom(self):
        raise AssertionError("score computed although outScore has no reader")

    monkeypatch.setattr(GroundResult, "score", property(boom))
    g, got = _run(("out1", "outMask"), _disparity())
    assert got["outMask"] is not None and g.outScore.version == 0
    with pytest.raises(AssertionError, match="no reader"):
        _run(("outScore",), _disparity())


@pytest.mark.parametrize("connected", [c for k in range(1, 5)
                                       for c in itertools.combinations(OUTPUTS, k)])
def test_connected_outputs_are_unchanged(connected):
    d = _disparity()
    image = np.full(d.shape, 80, np.uint8)
    _, every = _run(OUTPUTS, d, image)
    _, some = _run(connected, d, image)
    assert set(some) == set(connected)
    for name in connected:
        np.testing.assert_array_equal(some[name], every[name], err_msg=name)
    r = ground.detect(d, 32, np.pi / 8, 0.5)
    if "out1" in connected:
        np.testing.assert_array_equal(some["out1"], ground.render(r, d, image))
    if "outMask" in connected:
        np.testing.assert_array_equal(some["outMask"] > 0, r.mask)
    if "outScore" in connected:
        np.testing.assert_array_equal(some["outScore"], r.score.astype(np.float32))
    if "outAngles" in connected:
        np.testing.assert_array_equal(some["outAngles"], r.theta)


def _write_disparity_source(folder):
    """A module library ``Disparity`` sending the same analytic ground plane every round."""
    (folder / "Disparity.py").write_text(
        "import bvs\nimport numpy as np\nfrom bvs.testing.scenes import ground_plane\n\n"
        "class Disparity(bvs.Module):\n"
        "    out = bvs.Output(np.ndarray)\n"
        "    def execute(self):\n"
        "        self.out.send(ground_plane(pitch=0.45))\n")


def test_in_a_system_only_the_read_output_is_built(tmp_path):
    _write_disparity_source(tmp_path)
    (tmp_path / "Sink.py").write_text(
        "import bvs\nimport numpy as np\n\n"
        "class Sink(bvs.Module):\n"
        "    inValue = bvs.Input(np.ndarray)\n"
        "    def execute(self):\n"
        "        self.inValue.receive()\n")
    conf = tmp_path / "g.conf"
    conf.write_text(
        "[bvs]\nmodulePath = .\nlogStatistics = off\n"
        "modules = disp(Disparity)\n"
        "modules += ground(GroundDetector).in(disp.out)\n"
        "modules += sink(Sink).inValue(ground.outMask)\n")
    with bvs.BVS(config=str(conf), log=False) as system:
        system.step(3)
        g = system.module("ground")
        assert g.outMask.version == 3
        assert g.out1.version == g.outScore.version == g.outAngles.version == 0
        np.testing.assert_array_equal(g.outMask.value > 0,
                                      ground.accessible_section(ground_plane(pitch=0.45)))


def test_a_tap_makes_an_output_built(tmp_path):
    """An observer outside the rounds (the GUI's viewports) counts as a reader."""
    _write_disparity_source(tmp_path)
    conf = tmp_path / "g.conf"
    conf.write_text("[bvs]\nmodulePath = .\nlogStatistics = off\n"
                    "modules = disp(Disparity)\nmodules += ground(GroundDetector).in(disp.out)\n")
    with bvs.BVS(config=str(conf), log=False) as system:
        system.step(1)
        g = system.module("ground")
        assert g.outScore.version == 0 and not g.outScore.active
        with system.tap("ground", "outScore") as tap:
            system.step(2)
            sample = tap.sample()
            assert sample is not None and sample.seq == 2
            want = ground.critical_threshold(ground_plane(pitch=0.45)).astype(np.float32)
            np.testing.assert_array_equal(sample.value, want)
        system.step(1)                                      # tap closed: not built any more
        assert g.outScore.version == 2 and not g.outScore.active
