"""`bvs eval --detector A,B`: several detectors on the same frames and disparities."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bvs import eval as beval
from bvs.calib.calibfile import StereoCalibration, save_calibration
from bvs.cli.main import main
from bvs.dataset import DatasetError, layout
from bvs.errors import ConfigError
from bvs.eval.compare import compare
from bvs.eval.metrics import METRIC_KEYS
from bvs.testing.scenes import make_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = make_dataset(tmp_path_factory.mktemp("cmp") / "ds")
    save_calibration(layout.calib_path(root), StereoCalibration.identity((256, 192), 220.0,
                                                                         0.12))
    return root


def _figures(res):
    return {v: res["videos"][v]["mean"] for v in res["videos"]} | {"x": res["overall"]["mean"]}


def test_two_detectors_give_the_figures_of_each_alone(dataset, tmp_path):
    both = compare(dataset, tmp_path / "both", ["thesis", "normals"], stereo="precomputed",
                   progress=False, plots=False)
    for name in ("thesis", "normals"):
        alone = beval.evaluate(dataset, tmp_path / name, stereo="precomputed", detector=name,
                               progress=False, plots=False)
        assert _figures(both["detectors"][name]) == _figures(alone)
    thesis = both["comparison"]["thesis"]
    assert thesis["threshold"] == pytest.approx(np.pi / 8)
    assert set(thesis["mean"]) == set(METRIC_KEYS) and set(thesis["std"]) == set(METRIC_KEYS)
    # the thesis entry is the thesis evaluation of today
    plain = beval.evaluate(dataset, None, stereo="precomputed", progress=False)
    assert _figures(both["detectors"]["thesis"]) == _figures(plain)


def test_cli_writes_per_detector_tables_comparison_and_curves(dataset, tmp_path):
    out = tmp_path / "out"
    rc = main(["eval", str(dataset), "--stereo", "gt", "--quiet", "--workers", "1",
               "--detector", "thesis,vdisparity", "--set", "ground.vdisparity.threshold=2",
               "--out", str(out)])
    assert rc == 0
    for name in ("thesis", "vdisparity"):
        assert (out / name / "table.md").is_file() and (out / name / "results.json").is_file()
    assert (out / "plots" / "roc_pr_comparison.png").stat().st_size > 1000
    comp = json.loads((out / "comparison.json").read_text())
    assert comp["vdisparity"]["threshold"] == 2.0
    md = (out / "comparison.md").read_text()
    assert "| thesis |" in md and "| vdisparity |" in md and "±" in md
    assert (out / "comparison.csv").read_text().startswith("detector,threshold,auc_roc_mean")
    # examples of a pixel-score detector come from its fixed-threshold mask
    assert list((out / "vdisparity" / "examples").glob("*_classes.png"))


def test_parameters_change_the_result_and_the_cache_key(dataset, tmp_path):
    a = beval.evaluate(dataset, tmp_path / "o", stereo="gt", detector="refined",
                       progress=False, plots=False, return_frames=True)
    b = beval.evaluate(dataset, tmp_path / "o", stereo="gt", detector="refined",
                       detector_params={"cell": 8}, progress=False, plots=False,
                       return_frames=True)
    assert not any(r.cached for r in b["frames"])
    assert a["config"]["detector_params"]["cell"] == 0        # auto: the image width / 32
    assert b["config"]["detector_params"]["cell"] == 8
    again = beval.evaluate(dataset, tmp_path / "o", stereo="gt", detector="refined",
                           progress=False, plots=False, return_frames=True)
    assert all(r.cached for r in again["frames"])
    assert _figures(again) == _figures(a)


def test_set_grammar_for_detectors():
    kw = beval.parse_settings(["ground.refined.cell=8", "ground.blockSize=16",
                               "ground.thesis.max_deviation=0.3"], "gt")
    assert kw == {"block_size": 16, "max_deviation": 0.3,
                  "detector_params": {"refined": {"cell": 8}}}
    with pytest.raises(ConfigError, match="unknown ground parameter 'refined.cel'"):
        beval.parse_settings(["ground.refined.cel=8"], "gt")


def test_unknown_or_repeated_detector(dataset, tmp_path):
    with pytest.raises(ConfigError, match="unknown ground detector 'nope'"):
        compare(dataset, None, ["thesis", "nope"], stereo="gt", progress=False)
    with pytest.raises(DatasetError, match="named twice"):
        compare(dataset, None, ["thesis", "thesis"], stereo="gt", progress=False)


def test_camera_detector_without_calibration_names_the_file(tmp_path):
    root = make_dataset(tmp_path / "nocalib")
    with pytest.raises(DatasetError, match="calib.yml: detector normals needs the camera"):
        beval.evaluate(root, None, stereo="gt", detector="normals", progress=False)


def test_cache_key_follows_the_detectors_source(monkeypatch):
    import dataclasses

    from bvs.eval.detectors import detector_fingerprint
    from bvs.ground import registry
    from bvs.ground.vdisparity import VDISPARITY

    fp = detector_fingerprint.__wrapped__                      # uncached
    base = fp("vdisparity")
    assert fp("vdisparity") == base != fp("thesis")
    moved = dataclasses.replace(VDISPARITY, fn=_other_score)   # its code lives elsewhere
    monkeypatch.setitem(registry._REGISTRY, "vdisparity", moved)
    assert fp("vdisparity") != base


def _other_score(d, p, *, image=None, camera=None, state=None):
    from bvs.ground.registry import Output

    return Output(pixels=np.zeros(d.shape))
