"""ransac_plane (Se & Brady 2002) on analytic scenes."""

import numpy as np
import pytest

from bvs.errors import ConfigError
from bvs.ground import registry
from bvs.ground.plane import fit_plane, points

from .analytic import CAMERA, check_mask, scenes

DET = registry.get("ransac_plane")


@pytest.mark.parametrize("scene", scenes(), ids=lambda s: s.name)
def test_expected_mask(scene):
    check_mask(scene, DET.mask(scene.disparity, camera=CAMERA))


def test_plane_is_the_camera_height():
    s = scenes()[0]
    n, c = fit_plane(points(s.disparity, CAMERA)[0], rng=np.random.default_rng(1))
    assert abs(abs(c) - 1.4) < 1e-3           # the camera 1.4 m above the ground
    assert abs(n[1]) > 0.9                    # pitch 0.4: normal near the y axis


def test_same_seed_same_score():
    d = scenes()[2].disparity
    a = DET.score(d, camera=CAMERA)
    b = DET.score(d, camera=CAMERA)
    np.testing.assert_array_equal(a, b)


def test_needs_the_camera():
    with pytest.raises(ConfigError, match="ransac_plane: needs the camera"):
        DET.score(scenes()[0].disparity)
