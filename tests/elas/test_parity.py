"""Parity of bvs.elas with the reference libelas outputs in ../shared/data/elas.

Limits (issue 3): agreement (share of pixels valid in both maps within 1 px of the
reference) >= 99.5 % for ROBOTICS, >= 99.0 % (and >= 99.5 % within 3 px) for MIDDLEBURY;
density within 0.25 percentage points; valid/invalid agreement >= 99.5 % of all pixels.
D2 is checked only where the reference post-processes it (postprocess_only_left = 0).
Each pair and configuration is computed once per test session.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs import elas
from bvs.elas.compare import parity

PAIRS = ("aloe", "cones", "urban1", "urban2")
CONFIGS = {
    "robotics_pol1": lambda: elas.Params.robotics(),
    "robotics_pol0": lambda: elas.Params.robotics().replace(postprocess_only_left=False),
    "middlebury_pol0": lambda: elas.Params.middlebury(),
}
CASES = [(pair, cfg, key) for pair in PAIRS for cfg in CONFIGS
         for key in (("D1",) if cfg.endswith("pol1") else ("D1", "D2"))]

#: measured misses (see benchmarks/RESULTS-elas.md); xfail, not skip, so a fix shows up
KNOWN_MISSES: dict[tuple[str, str, str], str] = {}

_cache: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}


def _ours(root, pair, cfg):
    if (pair, cfg) not in _cache:
        left = cv2.imread(str(root / "images" / f"{pair}_left.png"), cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(str(root / "images" / f"{pair}_right.png"), cv2.IMREAD_GRAYSCALE)
        _cache[(pair, cfg)] = elas.match(left, right, CONFIGS[cfg]())
    return _cache[(pair, cfg)]


def _case_params():
    out = []
    for case in CASES:
        marks = []
        if case in KNOWN_MISSES:
            marks.append(pytest.mark.xfail(reason=KNOWN_MISSES[case], strict=True))
        out.append(pytest.param(*case, marks=marks, id="-".join(case)))
    return out


@pytest.mark.parametrize("pair,cfg,key", _case_params())
def test_parity_with_libelas(shared, pair, cfg, key):
    root = shared("data", "elas")
    d1, d2 = _ours(root, pair, cfg)
    ref = np.load(root / "reference" / f"{pair}_{cfg}.npz")[key]
    ours = d1 if key == "D1" else d2
    assert ours.shape == ref.shape and ours.dtype == np.float32
    r = parity(ours, ref)
    figures = ", ".join(f"{k}={v:.3f}" for k, v in r.items())
    if cfg.startswith("robotics"):
        assert r["agree1"] >= 99.5, figures
    else:
        assert r["agree1"] >= 99.0, figures
        assert r["agree3"] >= 99.5, figures
    assert abs(r["density"] - r["density_ref"]) <= 0.25, figures
    assert r["valid_agree"] >= 99.5, figures


def test_reference_files_are_complete(shared):
    root = shared("data", "elas")
    for pair in PAIRS:
        assert (root / "images" / f"{pair}_left.png").exists()
        for cfg in CONFIGS:
            with np.load(root / "reference" / f"{pair}_{cfg}.npz") as z:
                assert set(z.files) >= {"D1", "D2"}
