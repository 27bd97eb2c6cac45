"""GroundDetector's method option: any registered detector, its parameters as options."""

import numpy as np
import pytest

import bvs
from bvs.calib.calibfile import StereoCalibration, save_calibration
from bvs.errors import ConfigError, ModuleConfigError
from bvs.ground import registry
from bvs.ground.method import option_name
from bvs.modules.GroundDetector import GroundDetector
from bvs.testing import feed, listen

from .analytic import CAMERA, FOCAL, H, W, scenes


def test_option_names():
    assert option_name("ransac_plane", "max_tilt") == "ransacPlaneMaxTilt"
    names = {o.name for o in GroundDetector.declared_options()}
    assert {"method", "calibration", "blockSize", "refinedCell", "refinedThreshold",
            "vdisparityMinVotes", "normalsWindow"} <= names


@pytest.mark.parametrize("method,opts", [("refined", {"refinedCell": 8}),
                                         ("vdisparity", {"vdisparityThreshold": 2.0})])
def test_method_gives_the_detectors_mask(method, opts):
    d = scenes()[2].disparity
    g = GroundDetector("g", method=method, **opts)
    feed(g, "in", d)
    for name in ("outMask", "outScore", "out1"):
        listen(g, name)
    assert g.execute() == bvs.Status.OK
    params = {k[len(method):][:1].lower() + k[len(method) + 1:]: v for k, v in opts.items()}
    det = registry.get(method)
    np.testing.assert_array_equal(g.outMask.value > 0, det.mask(d, params))
    np.testing.assert_array_equal(g.outScore.value, det.score(d, params).astype(np.float32))
    assert g.out1.value.shape == d.shape + (3,)


def test_camera_from_the_calibration_option(tmp_path):
    path = tmp_path / "calib.yml"
    save_calibration(path, StereoCalibration.identity((W, H), FOCAL, 0.12))
    d = scenes()[3].disparity
    g = GroundDetector("g", method="normals", calibration=str(path))
    g.setup()
    feed(g, "in", d)
    listen(g, "outMask")
    assert g.execute() == bvs.Status.OK
    np.testing.assert_array_equal(g.outMask.value > 0,
                                  registry.get("normals").mask(d, camera=CAMERA))


def test_bad_method_or_missing_calibration_name_the_option():
    with pytest.raises(ConfigError, match="'nope' is not one of"):
        GroundDetector("g", method="nope")
    with pytest.raises(ModuleConfigError, match="option calibration: detector ransac_plane"):
        GroundDetector("g", method="ransac_plane").setup()
