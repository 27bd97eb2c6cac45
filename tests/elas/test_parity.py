"""Parity of bvs.elas with the reference libelas outputs in ../shared/data/elas (both sets).

Limits (issues 3 and 14): agreement (share of the pixels valid in both maps within 1 px of
the reference) >= 99.5 % for ROBOTICS and the thesis preset (ROBOTICS with 4 changes);
>= 99.0 % and >= 99.5 % within 3 px for MIDDLEBURY; density within 0.25 percentage
points; valid/invalid agreement >= 99.5 % of all pixels. D2 is checked only where the
reference post-processes it (postprocess_only_left = 0). Each pair and configuration is
computed once per test session (about 60 matches; the numba kernels are cached on disk).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs import elas
from bvs.elas.compare import parity

SET1 = ("aloe", "cones", "urban1", "urban2")
SET2 = ("aloe_half", "cones_half") + tuple(
    f"sim_{v}_{f}" for v in ("sidewalk", "street", "corridor", "alley", "ramp", "flower_box")
    for f in (30, 39))
CONFIGS = {
    "robotics_pol1": lambda: elas.Params.robotics(),
    "robotics_pol0": lambda: elas.Params.robotics().replace(postprocess_only_left=False),
    "middlebury_pol0": lambda: elas.Params.middlebury(),
    "thesis_pol0": lambda: elas.Params.thesis(),
}
SET_CONFIGS = {"set1": ("robotics_pol1", "robotics_pol0", "middlebury_pol0"),
               "set2": ("robotics_pol0", "middlebury_pol0", "thesis_pol0")}
CASES = [(s, pair, cfg, key) for s, pairs in (("set1", SET1), ("set2", SET2))
         for pair in pairs for cfg in SET_CONFIGS[s]
         for key in (("D1",) if cfg.endswith("pol1") else ("D1", "D2"))]

#: measured misses (benchmarks/RESULTS-elas.md); xfail, not skip, so that a fix shows up.
#: None since the support search's target range (docs/elas.md, fourth pass).
KNOWN_MISSES: dict[tuple[str, str, str], str] = {}

_cache: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}


def _root(shared, which):
    return shared("data", "elas") if which == "set1" else shared("data", "elas", "set2")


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
        if case[1:] in KNOWN_MISSES:
            marks.append(pytest.mark.xfail(reason=KNOWN_MISSES[case[1:]], strict=True))
        out.append(pytest.param(*case, marks=marks, id="-".join(case)))
    return out


def within_limits(cfg: str, r: dict[str, float]) -> bool:
    """The issue's limits for configuration ``cfg`` on the figures ``r`` of compare.parity."""
    if cfg.startswith("middlebury"):
        ok = r["agree1"] >= 99.0 and r["agree3"] >= 99.5
    else:
        ok = r["agree1"] >= 99.5
    return ok and abs(r["density"] - r["density_ref"]) <= 0.25 and r["valid_agree"] >= 99.5


@pytest.mark.parametrize("which,pair,cfg,key", _case_params())
def test_parity_with_libelas(shared, which, pair, cfg, key):
    root = _root(shared, which)
    d1, d2 = _ours(root, pair, cfg)
    with np.load(root / "reference" / f"{pair}_{cfg}.npz") as z:
        ref = z[key]
    ours = d1 if key == "D1" else d2
    assert ours.shape == ref.shape and ours.dtype == np.float32
    r = parity(ours, ref)
    figures = ", ".join(f"{k}={v:.3f}" for k, v in r.items())
    assert within_limits(cfg, r), figures


@pytest.mark.parametrize("which", ["set1", "set2"])
def test_reference_files_are_complete(shared, which):
    root = _root(shared, which)
    for pair in SET1 if which == "set1" else SET2:
        assert (root / "images" / f"{pair}_left.png").exists()
        for cfg in SET_CONFIGS[which]:
            with np.load(root / "reference" / f"{pair}_{cfg}.npz") as z:
                assert set(z.files) >= {"D1", "D2"}
