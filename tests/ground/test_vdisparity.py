"""vdisparity (Labayrade et al. 2002) on analytic scenes."""

import numpy as np
import pytest

from bvs.ground import registry
from bvs.ground.vdisparity import ground_profile, v_disparity

from .analytic import check_mask, scenes

DET = registry.get("vdisparity")
#: noise-free scenes: a 1 px tolerance (the default, 3 px, is tuned for ELAS noise and
#: would accept the 38 rows above an obstacle's foot at this ground slope)
EXACT = {"threshold": 1.0}


@pytest.mark.parametrize("scene", scenes(roll=0.03), ids=lambda s: s.name)
def test_expected_mask(scene):
    check_mask(scene, DET.mask(scene.disparity, EXACT))


def test_profile_is_the_ground_line_not_a_wall():
    s = {x.name: x for x in scenes()}["wall"]
    a, b = ground_profile(v_disparity(s.disparity))
    v = np.arange(150, 190)
    truth = s.disparity[150:190, 10]
    assert np.abs(a * v + b - truth).max() < 1.0     # within one disparity bin


def test_strong_roll_is_outside_the_model():
    # the paper's profile assumes no roll: at 0.1 rad a row spans ±1.1 px of disparity
    s = {x.name: x for x in scenes(roll=0.1)}["pitch_roll"]
    assert DET.mask(s.disparity, EXACT)[s.ground].mean() < 0.9


def test_invalid_pixels_are_not_accessible():
    s = scenes()[0]
    d = s.disparity.copy()
    d[100:110, 50:60] = -10.0
    assert not DET.mask(d)[100:110, 50:60].any()
