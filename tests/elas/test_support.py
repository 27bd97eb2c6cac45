"""bvs.elas.support: the support search's disparity range (targets with computed descriptors)."""

from __future__ import annotations

import numpy as np
import pytest

from bvs.elas import support
from bvs.elas.descriptor import BORDER

W = 40


def _rows(seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (1, W, 64), dtype=np.uint8)


@pytest.mark.parametrize("sign", [-1, 1])
def test_targets_are_the_pixels_with_computed_descriptors(sign):
    dst = _rows()
    # the last target with a computed descriptor: BORDER (left search) / W-1-BORDER (back)
    edge = BORDER if sign < 0 else W - 1 - BORDER
    for n_targets, expect in ((10, True), (9, False)):     # at least 10 disparities
        u = edge - sign * (n_targets - 1)
        d = 4
        src = np.zeros_like(dst)
        src[0, u] = dst[0, u + sign * d]                    # exact match at d: unique
        got = support._unique_match(src, dst, 0, W, u, sign, 0, 255, 0.95)
        assert (got == d) is expect, (n_targets, got)


def test_no_target_beyond_the_descriptor_border():
    dst = _rows(1)
    u, sign = 20, 1
    # an exact match just past the last computed column must not be found
    d = W - BORDER - u                                      # target W - BORDER: outside
    src = np.zeros_like(dst)
    src[0, u] = dst[0, u + d]
    assert support._unique_match(src, dst, 0, W, u, sign, 0, 255, 0.95) != d
