"""bvs.ground.visualise: the overlay is the per-pixel float32 blend (issue 14 made it a
lookup; these tests hold it to the blend's definition, pixel for pixel)."""

import cv2
import numpy as np
import pytest

from bvs.ground.visualise import colour_disparity, tint_mask


def _blend(mask, disparity=None, image=None, alpha=0.45):
    """The overlay by its definition: the image (BGR, resized to the mask with
    INTER_AREA) or the coloured disparity, tinted green by a float32 blend, truncated."""
    h, w = mask.shape
    if image is not None:
        img = np.asarray(image)
        if img.dtype != np.uint8:
            img = np.clip(img, 0, 255).astype(np.uint8)
        base = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img[..., :3].copy()
        if base.shape[:2] != (h, w):
            base = cv2.resize(base, (w, h), interpolation=cv2.INTER_AREA)
    elif disparity is not None:
        base = colour_disparity(disparity)
    else:
        base = np.zeros((h, w, 3), np.uint8)
    out = base.astype(np.float32)
    out[mask] = out[mask] * (1 - alpha) + np.array((0, 255, 0), np.float32) * alpha
    return out.astype(np.uint8)


@pytest.mark.parametrize("alpha", [0.45, 0.3, np.float64(0.3), 0.0, 1.0])
@pytest.mark.parametrize("shape", [(48, 64), (24, 32), (23, 31)])
def test_overlay_is_the_float_blend(shape, alpha):
    rng = np.random.default_rng(7)
    mask = rng.random(shape) < 0.5
    disparity = rng.random(shape).astype(np.float32) * 40 - 5
    grey = (rng.random((48, 64)) * 255).astype(np.uint8)
    images = [grey, cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR), grey.astype(np.float32) * 1.2,
              None]
    for image in images:
        got = tint_mask(mask, disparity, image, alpha)
        want = _blend(mask, disparity, image, alpha)
        assert got.dtype == np.uint8 and got.shape == shape + (3,)
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(tint_mask(mask, alpha=alpha), _blend(mask, alpha=alpha))


def test_overlay_leaves_the_image_alone():
    grey = np.full((8, 8, 3), 100, np.uint8)
    grey.flags.writeable = False          # as the framework hands it over
    out = tint_mask(np.ones((8, 8), bool), image=grey)
    assert (grey == 100).all() and (out[..., 1] > 100).all() and out is not grey
