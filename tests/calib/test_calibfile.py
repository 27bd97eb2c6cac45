"""bvs.calib.calibfile: identity rectification maps (issue 14: rectify only what needs it)."""

import cv2
import numpy as np
import pytest

from bvs.calib import StereoCalibration, is_identity_map, rectify_maps


def _grid(h, w):
    return np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_maps_within_the_tolerance_leave_integer_images_unchanged(dtype):
    """The property is_identity_map promises, checked against OpenCV's remap itself:
    entries within its tolerance give the input back, bit for bit, also on noise."""
    h, w = 48, 64
    rng = np.random.default_rng(3)
    mx, my = _grid(h, w)
    top = np.iinfo(dtype).max
    # inside the tolerance of 0.2 grey levels (16 bit: less, so that float32 map entries
    # near x = 64 still round inside it)
    e = (0.19 if dtype == np.uint8 else 0.1) / top
    jx = mx + rng.choice([-e, e], mx.shape).astype(np.float32)
    jy = my + rng.choice([-e, e], my.shape).astype(np.float32)
    img = np.zeros((h, w, 3), dtype)  # the worst case: a full step between neighbours
    img[::2, ::2] = top
    img[1::2, 1::2] = top
    assert is_identity_map(jx, jy, dtype)
    out = cv2.remap(img, jx, jy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    np.testing.assert_array_equal(out, img)
    img = (rng.random((h, w, 3)) * top).astype(dtype)
    out = cv2.remap(img, jx, jy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    np.testing.assert_array_equal(out, img)


def test_maps_a_bit_further_off_are_not_the_identity():
    h, w = 48, 64
    mx, my = _grid(h, w)
    img = (np.random.default_rng(4).random((h, w)) * 255).astype(np.uint8)
    for sx, sy in ((0.003, 0.0), (0.0, -0.003), (1.0, 0.0)):
        ox, oy = mx + np.float32(sx), my + np.float32(sy)
        assert not is_identity_map(ox, oy)
        out = cv2.remap(img, ox, oy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        assert not np.array_equal(out, img)
    one = mx.copy()
    one[5, 7] += 0.003                # a single entry off is enough
    assert not is_identity_map(one, my)
    assert not is_identity_map(mx, my[:-1])          # shapes differ
    assert not is_identity_map(mx[0], my[0])         # not 2-D
    assert not is_identity_map(mx, my, np.float32)   # float images are always remapped


def test_identity_calibration_has_identity_maps_and_a_real_rig_has_not():
    m = rectify_maps(StereoCalibration.identity((80, 60), fx=70.0))
    assert is_identity_map(m[0], m[1]) and is_identity_map(m[2], m[3])
    c = StereoCalibration.identity((80, 60), fx=70.0)
    c.dist_coeffs_1 = np.array([[-0.2, 0.05, 0.0, 0.0, 0.0]])
    m = rectify_maps(c)
    assert not is_identity_map(m[0], m[1]) and is_identity_map(m[2], m[3])
