"""bad-2.0 of bvs.elas on scikit-image's bundled Middlebury motorcycle pair.

Reference figures (../shared/data/elas/README.md, libelas, disp_max 255): bad-2.0 over the
ground-truth pixels, a pixel without output counting as an error, 0.186 for ROBOTICS and
0.095 for MIDDLEBURY. We must be within 0.01.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs import elas

skdata = pytest.importorskip("skimage.data")


@pytest.fixture(scope="module")
def motorcycle():
    try:
        left, right, gt = skdata.stereo_motorcycle()
    except Exception as exc:  # pragma: no cover - depends on the skimage install
        pytest.skip(f"skimage.data.stereo_motorcycle() unavailable: {exc}")
    return (cv2.cvtColor(left, cv2.COLOR_RGB2GRAY), cv2.cvtColor(right, cv2.COLOR_RGB2GRAY),
            gt)


def bad(disp: np.ndarray, gt: np.ndarray, threshold: float = 2.0) -> float:
    """Share of ground-truth pixels (finite gt) whose error exceeds ``threshold``;
    pixels without output (negative) count as errors."""
    have = np.isfinite(gt)
    err = np.where(disp >= 0, np.abs(disp - np.where(have, gt, 0)), np.inf)
    return float((err[have] > threshold).mean())


@pytest.mark.parametrize("preset,expected", [("robotics", 0.186), ("middlebury", 0.095)])
def test_motorcycle_bad2(motorcycle, preset, expected):
    left, right, gt = motorcycle
    assert left.shape == gt.shape == (500, 741)
    d1, _ = elas.match(left, right, preset, disp_max=255)
    assert abs(bad(d1, gt) - expected) <= 0.01, bad(d1, gt)


def test_bad_counts_missing_output_as_error():
    gt = np.array([[1.0, 2.0, np.inf, 4.0]])
    assert bad(np.array([[1.0, 5.0, 3.0, -10.0]]), gt) == pytest.approx(2 / 3)
