"""bvs.web.gui_render: which values render how (images, colour maps, masks, text)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs.web.gui_render import (
    BAR_HEIGHT,
    MASK_TINT,
    checkerboard,
    encode,
    is_mask,
    render,
    turbo,
    valid_pixels,
)


def test_uint8_grey_and_bgr_images_as_they_are():
    grey = np.arange(48, dtype=np.uint8).reshape(6, 8) * 5
    r = render(grey, 64, 64)
    assert r.kind == "image" and r.image is grey and r.text == "uint8 6x8"
    bgr = np.random.default_rng(0).integers(0, 256, (6, 8, 3), dtype=np.uint8)
    assert render(bgr, 64, 64).image is bgr


def test_scaled_to_fit_keeping_the_aspect():
    r = render(np.zeros((768, 1028, 3), np.uint8), 440, 330)
    h, w = r.image.shape[:2]
    assert w <= 440 and h <= 330 and abs(w / h - 1028 / 768) < 0.01


def test_masks_bool_and_0_255_as_overlays():
    m = np.zeros((10, 12), bool)
    m[5:] = True
    for value in (m, m.astype(np.uint8) * 255, m.astype(np.uint8)):
        r = render(value, 64, 64)
        assert r.kind == "mask" and r.image.shape == (10, 12, 4)
        assert (r.image[5:] == MASK_TINT).all() and (r.image[:5] == 0).all()
    assert "50% set" in render(m, 64, 64).text
    assert not is_mask(np.array([[0, 7, 255]], np.uint8))
    assert render(np.array([[0, 7, 255]], np.uint8), 64, 64).kind == "image"


def test_float_maps_colour_mapped_over_the_valid_range_with_a_bar():
    d = np.tile(np.linspace(0, 40, 20, dtype=np.float32), (10, 1))
    d[0, 0] = np.nan
    d[1, 1] = np.inf
    d[:, -3:] = -10                                  # ELAS' invalid value
    r = render(d, 64, 64)
    assert r.kind == "colormap" and r.image.shape == (10 + BAR_HEIGHT, 20, 3)
    assert r.range == (0.0, pytest.approx(40 * 16 / 19))
    board = checkerboard(10, 20)
    for y, x in ((0, 0), (1, 1), (5, 18)):
        assert (r.image[y, x] == board[y, x]).all()  # invalid: the checkerboard
    lo, hi = r.image[5, 0], r.image[5, 16]
    assert (lo == cv2.applyColorMap(np.array([[0]], np.uint8), cv2.COLORMAP_TURBO)[0, 0]).all()
    assert (hi == cv2.applyColorMap(np.array([[255]], np.uint8), cv2.COLORMAP_TURBO)[0, 0]).all()


def test_valid_pixels_keeps_real_negative_values():
    a = np.array([[-1.5, -0.5, 2.0]], np.float32)     # negatives with different values: data
    assert valid_pixels(a).all()
    b = np.array([[-10, -10, 2.0]], np.float32)       # one shared negative value: a sentinel
    assert valid_pixels(b).tolist() == [[False, False, True]]
    assert render(np.full((4, 4), -10, np.float32), 64, 64).kind == "colormap"  # all same


def test_int_maps_and_forced_modes():
    assert render(np.arange(12, dtype=np.uint16).reshape(3, 4), 64, 64).kind == "colormap"
    assert render(np.arange(12, dtype=np.uint8).reshape(3, 4), 64, 64,
                  mode="colormap").kind == "colormap"
    d = np.array([[1.0, np.nan]], np.float32)
    r = render(d, 64, 64, mode="mask")                 # a float map's valid pixels
    assert r.kind == "mask" and r.image[0, 0, 3] > 0 and r.image[0, 1, 3] == 0


@pytest.mark.parametrize("value, text", [(42, "42"), (2.5, "2.5"), ("hello", "hello"),
                                         ({"a": 1}, "{'a': 1}"), (None, "None"),
                                         (b"\x00\x01", "b'\\x00\\x01'")])
def test_everything_else_as_text(value, text):
    r = render(value, 200, 100)
    assert r.kind == "text" and r.text == text and r.image.dtype == np.uint8


def test_long_text_is_cut_and_arrays_of_objects_are_text():
    r = render(list(range(10000)), 200, 100)
    assert r.kind == "text" and len(r.text) < 400 and r.image.shape[0] <= 14 + 20 * 8
    assert render(np.array(["a", "b"]), 64, 64).kind == "text"


def test_encode_png_keeps_alpha_and_jpeg_drops_it():
    rgba = np.zeros((4, 4, 4), np.uint8)
    rgba[..., 1] = 200
    rgba[..., 3] = 255
    png = cv2.imdecode(np.frombuffer(encode(rgba, "png"), np.uint8), cv2.IMREAD_UNCHANGED)
    assert png.shape == (4, 4, 4) and (png == rgba).all()
    jpg = cv2.imdecode(np.frombuffer(encode(rgba, "jpg"), np.uint8), cv2.IMREAD_UNCHANGED)
    assert jpg.shape == (4, 4, 3) and abs(int(jpg[..., 1].mean()) - 200) < 8


def test_turbo_lut_gives_opencvs_colours():
    ramp = np.tile(np.arange(256, dtype=np.uint8), (3, 1))
    np.testing.assert_array_equal(turbo(ramp), cv2.applyColorMap(ramp, cv2.COLORMAP_TURBO))


def test_a_downscaled_int_map_renders_as_its_float32_copy():
    a = np.arange(300 * 401, dtype=np.int32).reshape(300, 401) % 97 - 3
    i, f = render(a, 120, 90), render(a.astype(np.float32), 120, 90)
    assert i.range == f.range and i.image.shape == (90 + BAR_HEIGHT, 120, 3)
    np.testing.assert_array_equal(i.image[:90], f.image[:90])   # same pixels picked


def test_png_is_lossless():
    img = np.random.default_rng(0).integers(0, 256, (33, 47, 4), dtype=np.uint8)
    np.testing.assert_array_equal(cv2.imdecode(np.frombuffer(encode(img, "png"), np.uint8),
                                               cv2.IMREAD_UNCHANGED), img)


def _reference_colormap(a, w, h):
    """The rule written out plainly: decimate, valid pixels, turbo, checkerboard."""
    small = cv2.resize(a, (w, h), interpolation=cv2.INTER_NEAREST).astype(np.float32)
    valid = valid_pixels(small)
    lo, hi = float(small[valid].min()), float(small[valid].max())
    span = hi - lo if hi > lo else 1.0
    norm = cv2.convertScaleAbs(small, alpha=255.0 / span, beta=-lo * 255.0 / span)
    img = cv2.applyColorMap(norm, cv2.COLORMAP_TURBO)
    img[~valid] = checkerboard(h, w)[~valid]
    return img, (lo, hi)


def test_scaled_down_map_matches_the_plain_rule_and_buffers_change_nothing():
    rng = np.random.default_rng(3)
    a = (rng.random((768, 1028), np.float32) * 60).astype(np.float32)
    a[:, :90] = -10                                   # ELAS' invalid value
    a[200:260, 300:420] = np.nan
    a[500, :] = np.inf
    b = a[::-1].copy()
    want_a, range_a = _reference_colormap(a, 440, 329)
    want_b, _ = _reference_colormap(b, 440, 329)
    buffers: dict = {}
    first = render(a, 440, 330, buffers=buffers)
    np.testing.assert_array_equal(first.image[:329], want_a)
    assert first.range == pytest.approx(range_a)
    np.testing.assert_array_equal(render(a, 440, 330).image, first.image)  # no buffers: same
    second = render(b, 440, 330, buffers=buffers)     # the same buffers, another value
    np.testing.assert_array_equal(second.image[:329], want_b)
    assert len(buffers) < 20


def test_images_are_decimated_by_nearest_neighbour():
    img = np.random.default_rng(4).integers(0, 256, (768, 1028, 3), dtype=np.uint8)
    r = render(img, 440, 330, buffers={})
    np.testing.assert_array_equal(
        r.image, cv2.resize(img, (440, 329), interpolation=cv2.INTER_NEAREST))


def test_mask_detection_of_large_images():
    grey = np.random.default_rng(5).integers(0, 256, (768, 1028), dtype=np.uint8)
    grey[0, 0] = 255
    assert not is_mask(grey)
    m = np.zeros((768, 1028), np.uint8)
    m[100:300, 50:900] = 255
    assert is_mask(m)
    m[767, 1027] = 7                                  # one odd pixel the probe misses
    assert not is_mask(m)
    r = render(m > 0, 440, 330, buffers={})
    assert r.kind == "mask" and r.image.shape == (329, 440, 4)
    assert (r.image[100, 100] == MASK_TINT).all() and (r.image[0] == 0).all()
