"""Rasterisation and bottom-border rule of bvs.label.mask (no browser)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bvs.label import connected_to_bottom, label_mask, rasterize_polygons
from bvs.label.mask import LabelError, normalize_polygons


def rect(x0, y0, x1, y1, mode="include"):
    return {"mode": mode, "points": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]}


def test_rectangle_fill_includes_boundary_pixels():
    m = rasterize_polygons((10, 12), [rect(2, 3, 6, 9)])
    want = np.zeros((10, 12), np.uint8)
    want[3:10, 2:7] = 255
    np.testing.assert_array_equal(m, want)
    assert m.dtype == np.uint8


def test_include_minus_exclude_is_order_independent():
    polys = [rect(1, 1, 8, 8, "exclude"), rect(0, 0, 9, 9), rect(3, 3, 5, 5, "exclude")]
    want = np.zeros((10, 10), np.uint8)
    want[0:10, 0:10] = 255
    want[1:9, 1:9] = 0
    np.testing.assert_array_equal(rasterize_polygons((10, 10), polys), want)
    np.testing.assert_array_equal(rasterize_polygons((10, 10), polys[::-1]), want)


def test_vertices_rounded_and_clipped():
    a = rasterize_polygons((8, 8), [rect(-5.2, 2.4, 20, 30)])
    want = np.zeros((8, 8), np.uint8)
    want[2:, :] = 255
    np.testing.assert_array_equal(a, want)


def test_triangle_matches_cv2_fillpoly():
    import cv2
    pts = [[1, 18], [15, 2], [19, 18]]
    want = np.zeros((20, 20), np.uint8)
    cv2.fillPoly(want, [np.array(pts, np.int32).reshape(-1, 1, 2)], 255, lineType=cv2.LINE_8)
    np.testing.assert_array_equal(rasterize_polygons((20, 20), [{"points": pts}]), want)


def test_connected_to_bottom_uses_4_connectivity():
    m = np.zeros((6, 6), np.uint8)
    m[5, 0:2] = 1          # touches bottom
    m[4, 2] = 1            # only diagonal to the bottom blob -> dropped
    m[0:5, 4] = 1          # column touching bottom through m[5, 4]
    m[5, 4] = 1
    m[1, 0] = 1            # isolated
    out = connected_to_bottom(m)
    want = np.zeros_like(m)
    want[5, 0:2] = 255
    want[0:6, 4] = 255
    np.testing.assert_array_equal(out, want)


def test_connected_to_bottom_keeps_u_shaped_detours():
    # region reachable only by going up around an obstacle and down again is kept
    m = np.zeros((6, 7), np.uint8)
    m[5, 0] = 1
    m[0:6, 0] = 1
    m[0, 0:7] = 1
    m[0:4, 6] = 1          # hangs down on the right, not touching bottom itself
    out = connected_to_bottom(m)
    np.testing.assert_array_equal(out, m * 255)


def test_label_mask_drops_cut_off_region():
    # a full-width exclude band cuts the include rectangle in two: the top part goes
    polys = [rect(2, 2, 17, 19), rect(0, 8, 19, 10, "exclude")]
    out = label_mask((20, 20), polys)
    want = np.zeros((20, 20), np.uint8)
    want[11:20, 2:18] = 255
    np.testing.assert_array_equal(out, want)


def test_empty_label_is_all_zero():
    assert not label_mask((4, 5), []).any()
    assert label_mask((4, 5), []).shape == (4, 5)


@pytest.mark.parametrize("bad, msg", [
    ("x", "must be a list"),
    ([{"mode": "maybe", "points": [[0, 0], [1, 0], [1, 1]]}], "mode must be"),
    ([{"points": [[0, 0], [1, 0]]}], "at least 3"),
    ([{"points": [[0, 0], [1, 0], [1, float("nan")]]}], "finite"),
    ([{"points": [[0, 0], [1, 0], ["a", 1]]}], "finite"),
    ([{"points": [[0, 0], [1, 0], [True, 1]]}], "finite"),
    ([[0, 1]], "must be an object"),
])
def test_normalize_rejects(bad, msg):
    with pytest.raises(LabelError, match=msg):
        normalize_polygons(bad)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.booleans(), min_size=7, max_size=7), min_size=1, max_size=7))
def test_connected_to_bottom_properties(rows):
    m = np.array(rows, np.uint8)
    out = connected_to_bottom(m) > 0
    assert not (out & (m == 0)).any()                       # subset of the mask
    np.testing.assert_array_equal(out[-1], m[-1] > 0)       # bottom row is always kept
    np.testing.assert_array_equal(connected_to_bottom(out) > 0, out)   # idempotent
    # every kept pixel has a kept 4-neighbour below/left/right/above unless on the bottom row
    ys, xs = np.nonzero(out[:-1])
    for y, x in zip(ys, xs):
        nb = [out[y + 1, x], out[y - 1, x] if y else False,
              out[y, x - 1] if x else False, out[y, x + 1] if x + 1 < m.shape[1] else False]
        assert any(nb)
