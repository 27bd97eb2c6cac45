"""The refined detector: window gradients, magnitude check, noise-adaptive threshold."""

import numpy as np
import pytest

from bvs import ground
from bvs.ground import registry
from bvs.ground.refined import cell_moments, cell_size, window_gradients
from bvs.testing.scenes import ground_plane

from .analytic import BORDER, MARGIN, scenes

DET = registry.get("refined")


def _reachable_core(scene):
    """The thesis' accessible section away from the obstacles' feet and the border."""
    core = scene.reachable.copy()
    core[:, :BORDER] = core[:, -BORDER:] = False
    blocked = ~scene.reachable & (scene.disparity > 0)
    # the windows reach (radius + 1) cells around: a margin below and beside the obstacles
    reach = 3 * cell_size(scene.disparity.shape[1])
    near = np.zeros_like(core)
    for dy in range(0, reach + 1, 2):
        for dx in range(-reach, reach + 1, 2):
            near[dy:] |= np.roll(blocked, dx, axis=1)[: blocked.shape[0] - dy]
    return core & ~near


@pytest.mark.parametrize("scene", scenes(), ids=lambda s: s.name)
def test_expected_mask(scene):
    mask = DET.mask(scene.disparity)
    core = _reachable_core(scene)
    assert mask[core].mean() >= 0.95
    if scene.obstacle.any():
        assert mask[scene.obstacle].mean() <= 0.02
        assert not (mask & ~scene.reachable & (scene.disparity > 0))[MARGIN:].mean() > 0.01


def test_window_gradient_is_the_plane_with_holes():
    y, x = np.mgrid[0:128, 0:160].astype(np.float32)
    d = 5 + 0.03 * x + 0.2 * y
    d[np.random.default_rng(0).random(d.shape) < 0.3] = -10.0        # ELAS-like holes
    d[40:60, 20:28] = -10.0                                           # and a big one
    gx, gy, frac = window_gradients(cell_moments(d, 16), 16, 1)
    np.testing.assert_allclose(gx, 0.03, atol=2e-3)
    np.testing.assert_allclose(gy, 0.2, atol=2e-3)
    assert 0.6 < frac.mean() < 0.72


def test_noisy_ground_stays_accessible_walls_do_not():
    rng = np.random.default_rng(3)
    flat = ground_plane((192, 256), 220.0, pitch=0.4)
    noisy = flat + rng.normal(0, 1.0, flat.shape).astype(np.float32)
    thesis = ground.accessible_section(noisy, block_size=16)
    refined = DET.mask(noisy)
    assert refined[flat > 0].mean() > 0.95 > thesis[flat > 0].mean()
    wall = {s.name: s for s in scenes()}["wall"]
    d = wall.disparity + rng.normal(0, 1.0, flat.shape).astype(np.float32)
    assert DET.mask(d)[wall.obstacle].mean() <= 0.02


def test_cell_follows_the_image_width():
    assert cell_size(514) == 16 and cell_size(1028) == 32 and cell_size(256) == 8
    out = DET.run(np.zeros((768, 1028), np.float32) - 10)
    assert out.blocks.block_size == 32 and np.isinf(out.blocks.values).all()


def test_parameters():
    d = scenes()[2].disparity
    assert DET.run(d, {"cell": 16}).blocks.block_size == 16
    with pytest.raises(ValueError, match="score must be"):
        DET.run(d, {"score": "nope"})
    strict = DET.mask(d, {"threshold": 0.1})
    assert strict.sum() < DET.mask(d).sum()


@pytest.mark.parametrize("sigma", [0.0, 0.5, 1.0, 3.0])
def test_a_wall_filling_the_view_is_not_accessible(sigma):
    # the noise-adaptive threshold must not normalise a wall away: no ground at the bottom
    d = np.full((192, 256), 20.0, np.float32)
    d += np.random.default_rng(1).normal(0, sigma, d.shape).astype(np.float32)
    assert DET.mask(d).mean() == 0.0
