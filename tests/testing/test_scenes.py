"""The analytic scenes of bvs.testing.scenes."""

from __future__ import annotations

import numpy as np

from bvs.testing.scenes import INVALID, ground_plane, scene


def test_scene_generator_is_a_plane_below_the_horizon():
    d = ground_plane(pitch=0.3)
    assert (d[-1] > 0).all() and (d[0] == INVALID).all()
    rows = d[200:, 256].astype(np.float64)
    assert np.allclose(np.diff(rows, 2), 0, atol=1e-4)     # linear in the image


def test_scene_label_is_reachable_ground():
    img, d, label = scene(0)
    assert label[-1].any() and not label.all()
    # every labelled pixel is on the ground (positive disparity) below no obstacle
    assert (d[label] > 0).all()
    assert img.dtype == np.uint8 and d.dtype == np.float32
