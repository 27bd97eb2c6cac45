"""DepthToDisparity: d = f * B / Z, invalid where there is no depth."""

from __future__ import annotations

import numpy as np
import pytest

import bvs
from bvs.errors import ModuleConfigError
from bvs.modules.DepthToDisparity import DepthToDisparity, depth_to_disparity
from bvs.testing import feed, listen
from bvs.testing.scenes import ground_plane


def test_formula_and_invalid_pixels():
    z = np.array([[1.0, 2.0], [0.0, np.inf]], np.float32)
    d = depth_to_disparity(z, focal_length=400.0, baseline=0.12, invalid=-1.0)
    assert d.dtype == np.float32
    np.testing.assert_allclose(d, [[48.0, 24.0], [-1.0, -1.0]])


def test_inverse_of_a_ground_plane_scene():
    disp = ground_plane((48, 64), focal=400.0, baseline=0.12)
    disp = np.asarray(disp, np.float32)
    valid = disp > 0
    z = np.where(valid, 400.0 * 0.12 / np.where(valid, disp, 1), 0).astype(np.float32)
    back = depth_to_disparity(z, 400.0, 0.12)
    np.testing.assert_allclose(back[valid], disp[valid], rtol=1e-5)
    assert (back[~valid] == -10).all()


def test_module_sends_disparity_with_the_depth_stamp():
    m = DepthToDisparity("d2d", focalLength=500.0, baseline=0.1)
    m.setup()
    src = feed(m, "in")
    out = listen(m, "out")
    src.send(np.full((2, 2), 5.0, np.float32), stamp=1234)
    assert m.execute() == bvs.Status.OK
    assert out.receive().tolist() == [[10.0, 10.0], [10.0, 10.0]] and out.stamp == 1234
    assert m.execute() == bvs.Status.NOINPUT


def test_focal_length_is_required():
    with pytest.raises(ModuleConfigError, match="option focalLength: must be > 0"):
        DepthToDisparity("d2d").setup()
