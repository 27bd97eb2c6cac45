"""The ground-detector registry."""

import numpy as np
import pytest

from bvs import ground
from bvs.errors import ConfigError
from bvs.ground import registry
from bvs.parameters import Param, ParamSet

from .analytic import CAMERA, scenes


def test_builtin_names_thesis_first():
    assert registry.names()[0] == "thesis"
    assert set(registry.names()) >= {"thesis", "vdisparity", "ransac_plane", "normals",
                                      "refined"}


def test_unknown_name_suggests():
    with pytest.raises(ConfigError, match="unknown ground detector 'refind'.*refined"):
        registry.get("refind")


def test_thesis_entry_is_the_thesis_detector():
    det = registry.get("thesis")
    assert det.params is ground.PARAMETERS
    assert det.default_threshold == pytest.approx(np.pi / 8)
    d = scenes()[2].disparity
    out = det.run(d)
    assert out.blocks is not None and out.blocks.block_size == 32     # the block fast path
    np.testing.assert_array_equal(out.score, ground.critical_threshold(d))
    np.testing.assert_array_equal(det.mask(d), ground.accessible_section(d))
    np.testing.assert_array_equal(det.mask(d, {"max_deviation_degrees": 10.0}),
                                  ground.accessible_section(d, np.radians(10.0)))


@pytest.mark.parametrize("name", ["thesis", "vdisparity", "ransac_plane", "normals",
                                  "refined"])
def test_every_detector_gives_a_score_map(name):
    det = registry.get(name)
    d = scenes()[2].disparity
    s = det.score(d, camera=CAMERA)
    assert s.shape == d.shape and not np.isnan(s).any()
    for p in det.params:
        assert p.doc and det.resolve()[p.name] == p.default
    assert det.threshold_param in det.params.names()
    np.testing.assert_array_equal(det.mask(d, camera=CAMERA), s <= det.default_threshold)


def test_parameters_are_checked():
    det = registry.get("refined")
    assert det.resolve({"cell": 8})["cell"] == 8
    with pytest.raises(ConfigError, match="unknown refined parameter 'cel'"):
        det.resolve({"cel": 8})
    with pytest.raises(TypeError, match="ground.refined.cell: expected an int"):
        det.resolve({"cell": "8"})


def test_register_a_new_detector(monkeypatch):
    def fn(d, p, *, image=None, camera=None, state=None):
        count = (state or 0) + 1
        return registry.Output(pixels=np.full(d.shape, p["level"]), state=count)

    det = registry.Detector("const", ParamSet("const parameter", (
        Param("level", float, 0.5, "the score"), Param("threshold", float, 1.0, "t"))),
        fn, "threshold")
    monkeypatch.setitem(registry._REGISTRY, "const", det)
    assert registry.get("const") is det
    out = det.run(np.zeros((4, 4)), {"level": 2.0}, state=3)
    assert out.state == 4 and not det.mask(np.zeros((4, 4)), {"level": 2.0}).any()
    assert registry.Path(__file__).name in [p.name for p in det.sources()]   # cache key
