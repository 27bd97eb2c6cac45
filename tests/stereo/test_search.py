"""The quick estimate of the disparities a pair needs (the numDisparities warning)."""

from __future__ import annotations

import numpy as np
import pytest

from bvs.stereo import search


def _pair(shift, w=600, h=120, seed=0):
    rng = np.random.default_rng(seed)
    right = rng.integers(0, 256, (h, w + shift)).astype(np.uint8)
    left = np.roll(right, shift, axis=1)
    return np.ascontiguousarray(left[:, shift:]), np.ascontiguousarray(right[:, shift:])


@pytest.mark.parametrize("shift", [10, 40, 120])
def test_estimate_finds_the_largest_disparity(shift):
    left, right = _pair(shift)
    est = search.estimate_max_disparity(left, right)
    assert shift - 2 <= est <= shift + 6


def test_warning_only_when_the_range_stops_short():
    left, right = _pair(120)
    msg = search.search_range_warning(left, right, 0, 64)
    assert msg and "0..63" in msg and "sgbm.numDisparities=128" in msg
    assert search.search_range_warning(left, right, 0, 128) is None
    assert search.search_range_warning(left, right, 64, 64) is None     # 64..127


def test_textureless_pair_gives_no_estimate():
    flat = np.full((80, 200), 90, np.uint8)
    assert search.estimate_max_disparity(flat, flat) is None
    assert search.search_range_warning(flat, flat, 0, 16) is None


def test_stereocv_warns_once_per_setting(caplog):
    from bvs.modules.StereoCV import StereoCV
    from bvs.testing import feed

    left, right = _pair(120, w=400)
    caplog.set_level("WARNING", logger="bvs")
    m = StereoCV("cv", numDisparities=64)
    m.setup()
    src_l, src_r = feed(m, "inL", left), feed(m, "inR", right)
    m.execute()
    assert "cv.numDisparities=128" in caplog.text
    caplog.clear()
    src_l.send(left)
    src_r.send(right)
    m.execute()
    assert "numDisparities" not in caplog.text          # once, not every round
    m.set_option("numDisparities", "128")
    src_l.send(left)
    src_r.send(right)
    m.execute()
    assert "numDisparities" not in caplog.text          # enough now
