"""normals (after 3F2N, Fan et al. 2021) on analytic scenes."""

import numpy as np
import pytest

from bvs.ground import registry
from bvs.ground.normals import surface_normals

from .analytic import CAMERA, check_mask, scenes

DET = registry.get("normals")


@pytest.mark.parametrize("scene", scenes(), ids=lambda s: s.name)
def test_expected_mask(scene):
    check_mask(scene, DET.mask(scene.disparity, camera=CAMERA))


@pytest.mark.parametrize("pitch,roll", [(0.4, 0.0), (0.3, 0.1), (0.2, -0.05)])
def test_normals_of_a_plane_are_exact(pitch, roll):
    from bvs.testing.scenes import ground_plane

    d = ground_plane((96, 128), 220.0, pitch=pitch, roll=roll)
    n, ok = surface_normals(d, type(CAMERA)(220.0, 0.12, 63.5, 47.5), window=1)
    g = np.array([np.sin(roll) * np.cos(pitch), np.cos(roll) * np.cos(pitch), np.sin(pitch)])
    inner = n[40:90, 10:-10][ok[40:90, 10:-10]]
    np.testing.assert_allclose(inner, np.broadcast_to(g, inner.shape), atol=1e-4)


def test_wall_is_perpendicular_to_the_ground():
    s = {x.name: x for x in scenes()}["wall"]
    score = DET.score(s.disparity, camera=CAMERA)
    assert np.median(score[20:90, 20:-20]) > 1.0       # about π/2 - pitch = 1.17 rad
