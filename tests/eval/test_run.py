"""`bvs eval` end to end on a small dataset written by the test."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from bvs import eval as beval
from bvs.cli.main import main
from bvs.dataset import DatasetError, layout
from bvs.eval.metrics import METRIC_KEYS
from bvs.testing.scenes import make_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("eval") / "ds")


@pytest.fixture(scope="module")
def evaluated(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval_out") / "out"
    rc = main(["eval", str(dataset), "--stereo", "gt", "--workers", "1", "--quiet",
               "--out", str(out)])
    assert rc == 0
    return out


def _check_stats(d):
    assert set(d) == set(METRIC_KEYS)
    for v in d.values():
        assert v is None or 0.0 <= v <= 1.0


def test_results_json_schema_and_values(evaluated):
    res = json.loads((evaluated / "results.json").read_text())
    assert set(res) == {"videos", "overall", "config"}
    assert list(res["videos"]) == ["walk", "alley"]            # videos.txt order
    for v in res["videos"].values():
        assert set(v) == {"frames", "mean", "std"}
        assert v["frames"] == 3                                  # unlabelled frame 41 ignored
        _check_stats(v["mean"])
        _check_stats(v["std"])
    assert set(res["overall"]) == {"mean", "std", "frame_weighted_mean"}
    for v in res["overall"].values():
        _check_stats(v)
    m = res["overall"]["mean"]
    # ground-truth disparity of plane + boxes: a good but block-coarse detection
    assert m["auc_roc"] > 0.75 and m["auc_pr"] > 0.85
    assert m["f05_fixed"] > 0.8 and m["acc_fixed"] > 0.75
    for k in ("f05", "f1", "acc"):
        assert m[f"{k}_best"] >= m[f"{k}_fixed"] - 1e-12
    cfg = res["config"]
    assert cfg["stereo"] == "gt" and cfg["block_size"] == 32
    assert cfg["max_deviation"] == pytest.approx(np.pi / 8)
    assert cfg["frames"] == 6


def test_output_files(evaluated):
    for name in ("table.md", "table.csv", "frames.csv", "plots/roc_pr_grid.png",
                 "examples/best.png", "examples/worst.png"):
        assert (evaluated / name).is_file(), name
    assert cv2.imread(str(evaluated / "plots/roc_pr_grid.png")) is not None
    classes = sorted((evaluated / "examples").glob("*_classes.png"))
    assert len(classes) == 6                                   # 3 best + 3 worst
    img = cv2.imread(str(classes[0]))
    colours = {tuple(int(c) for c in px) for px in img.reshape(-1, 3)}
    assert colours <= {(0, 255, 0), (0, 255, 255), (0, 0, 255), (255, 0, 0)}
    rows = (evaluated / "frames.csv").read_text().splitlines()
    assert rows[0].split(",")[:3] == ["video", "frame", "auc_roc"] and len(rows) == 7
    md = (evaluated / "table.md").read_text()
    assert md.count("| Name") == 2 and "| walk" in md and "| alley" in md


def test_cache_reuses_frames_and_gives_the_same_results(dataset, evaluated):
    res = beval.evaluate(dataset, evaluated, stereo="gt", progress=False, plots=False,
                         return_frames=True)
    assert all(r.cached for r in res["frames"])
    first = json.loads((evaluated / "results.json").read_text())
    assert beval.json_safe(res["overall"]) == first["overall"]
    # other settings → another cache entry, recomputed
    res2 = beval.evaluate(dataset, evaluated, stereo="gt", block_size=16, progress=False,
                          plots=False, return_frames=True)
    assert not any(r.cached for r in res2["frames"])
    # a changed input file invalidates its frame
    p = layout.label_path(dataset, "walk", 30)
    lab = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    cv2.imwrite(str(p), lab)
    import os
    os.utime(p, ns=(os.stat(p).st_atime_ns, os.stat(p).st_mtime_ns + 10**9))
    res3 = beval.evaluate(dataset, evaluated, stereo="gt", progress=False, plots=False,
                          return_frames=True)
    assert [r.cached for r in res3["frames"]].count(False) == 1


def test_cache_is_not_reused_after_the_code_changed(dataset, evaluated, monkeypatch):
    import bvs.eval.frame as frame_mod

    monkeypatch.setattr(frame_mod, "code_fingerprint", lambda stereo: "another version")
    res = beval.evaluate(dataset, evaluated, stereo="gt", progress=False, plots=False,
                         return_frames=True)
    assert not any(r.cached for r in res["frames"])


def test_workers_give_the_same_results(dataset, tmp_path):
    one = beval.evaluate(dataset, None, stereo="precomputed", progress=False)
    two = beval.evaluate(dataset, tmp_path / "o", stereo="precomputed", workers=2,
                         progress=False, plots=False)
    assert one["videos"] == two["videos"]


def test_mask_at_fixed_threshold_is_the_core_result(dataset):
    res = beval.evaluate(dataset, None, stereo="gt", progress=False, return_frames=True)
    from bvs import ground
    from bvs.dataset import Dataset

    ds = Dataset(dataset)
    r = res["frames"][0]
    d = ds.gt_disparity(r.video, r.frame)
    assert np.array_equal(r.prediction(np.pi / 8, 32), ground.accessible_section(d))


def test_set_options_reach_the_detector(dataset, tmp_path):
    rc = main(["eval", str(dataset), "--stereo", "gt", "--quiet", "--no-plots", "--workers",
               "1", "--set", "ground.blockSize=16", "--set", "ground.maxDeviationDegrees=30",
               "--out", str(tmp_path)])
    assert rc == 0
    cfg = json.loads((tmp_path / "results.json").read_text())["config"]
    assert cfg["block_size"] == 16 and cfg["max_deviation"] == pytest.approx(np.pi / 6)


def test_sgbm_source_runs(dataset, tmp_path):
    res = beval.evaluate(dataset, None, stereo="sgbm", videos=["walk"], progress=False,
                         stereo_params={"numDisparities": 32, "blockSize": 5})
    assert res["videos"]["walk"]["frames"] == 3


def test_elas_source_uses_the_thesis_preset(dataset, monkeypatch):
    import bvs.elas

    seen = {}

    def fake_match(left, right, params=None, **overrides):
        seen["params"], seen["overrides"] = params, overrides
        seen["shape"] = left.shape
        d = np.full(left.shape, 5.0, np.float32)
        return d, d

    monkeypatch.setattr(bvs.elas, "match", fake_match)
    res = beval.evaluate(dataset, None, stereo="elas", videos=["walk"], progress=False,
                         stereo_params={"disp_max": 64})
    assert seen["params"] == bvs.elas.Params.thesis()
    assert seen["overrides"] == {"disp_max": 64}
    assert res["videos"]["walk"]["frames"] == 3
    # a constant disparity is a wall: nothing accessible, F at the fixed threshold = 0
    assert res["videos"]["walk"]["mean"]["f1_fixed"] == 0.0


def test_bad_dataset_fails_fast_with_check_messages(dataset, tmp_path, capsys):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(dataset, bad)
    p = layout.label_path(bad, "alley", 35)
    lab = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    lab[0, 0] = 7
    cv2.imwrite(str(p), lab)
    layout.gt_disparity_path(bad, "walk", 40).unlink()
    rc = main(["eval", str(bad), "--stereo", "gt", "--quiet", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "not binary" in err and "frame_00035.png" in err
    assert "missing ground-truth disparity" in err
    with pytest.raises(DatasetError, match="no img/ folder"):
        beval.evaluate(tmp_path, None, stereo="gt")
    assert main(["eval", str(dataset), "--stereo", "gt", "--set", "ground.bogus=1",
                 "--out", str(tmp_path / "o")]) == 2
    # a file that check cannot see is broken: the frame is named
    broken = tmp_path / "broken"
    shutil.copytree(dataset, broken)
    layout.disparity_path(broken, "walk", 35).write_bytes(b"not an npz")
    with pytest.raises(DatasetError, match="'walk' frame 35"):
        beval.evaluate(broken, None, stereo="precomputed", progress=False)
