"""Disparity pictures: the valid range, the colour map and the colour bar."""

from __future__ import annotations

import numpy as np

from bvs.stereo import colour


def test_valid_range_ignores_invalid_pixels():
    d = np.array([[-10.0, 2.0, np.nan], [9.0, np.inf, 4.0]], np.float32)
    assert colour.valid_range(d) == (2.0, 9.0)
    assert colour.valid_range(np.full((2, 2), -10.0)) == (0.0, 1.0)


def test_colour_map_spans_lo_to_hi_and_blacks_out_invalid():
    d = np.array([[2.0, 9.0, -10.0, 20.0]], np.float32)
    img = colour.colour_map(d, 2.0, 9.0)
    assert img[0, 0, 0] > 100 and img[0, 0, 2] < 50          # lo: blue
    assert img[0, 1, 2] > 100 and img[0, 1, 0] < 50          # hi: red
    assert (img[0, 2] == 0).all()                            # invalid: black
    np.testing.assert_array_equal(img[0, 3], img[0, 1])       # above hi: clipped


def test_picture_adds_a_bar_under_the_map():
    d = np.linspace(0, 50, 200 * 60, dtype=np.float32).reshape(60, 200)
    img, rng = colour.picture(d)
    assert rng == (0.0, 50.0) and img.shape == (60 + colour.BAR_HEIGHT, 200, 3)
    np.testing.assert_array_equal(img[:60], colour.colour_map(d, 0, 50))
    bar = img[60:]
    assert (bar[16:] > 128).any()                            # the labels are written
    img2, rng2 = colour.picture(d, (10.0, 20.0))
    assert rng2 == (10.0, 20.0)
    np.testing.assert_array_equal(img2[:60], colour.colour_map(d, 10, 20))
