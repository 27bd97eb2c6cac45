"""The advice drawn on a frame."""

from __future__ import annotations

import numpy as np

from bvs.guide import advise
from bvs.guide.draw import draw_advice
from bvs.testing import guide_scenes as gs


def test_corridor_is_tinted_green_when_free_and_red_when_blocked():
    for scene, channel in ((gs.flat(pitch_deg=20.0), 1), (gs.wall(1.2, pitch_deg=35.0), 2)):
        r = gs.render_scene(scene)
        a = advise(r.disparity, r.accessible, r.camera)
        grey = np.full(r.disparity.shape, 100, np.uint8)
        img = draw_advice(a, r.camera, grey)
        assert img.shape == r.disparity.shape + (3,) and img.dtype == np.uint8
        # the bottom centre lies in the straight-ahead corridor
        px = img[-5, img.shape[1] // 2 + 40].astype(int)      # beside the arrow
        assert px[channel] > 120 and px[channel] > max(np.delete(px, channel)) + 30
        # the edges of the bottom row are outside the corridor
        assert tuple(img[-5, 3]) == (100, 100, 100)


def test_without_an_image_or_a_plane():
    r = gs.render_scene(gs.flat(shape=(96, 128), focal=100.0))
    a = advise(np.full(r.disparity.shape, -10.0, np.float32), r.accessible, r.camera)
    img = draw_advice(a, r.camera, None, shape=(96, 128))
    assert img.shape == (96, 128, 3) and img[..., 2].max() > 200     # the red STOP text
