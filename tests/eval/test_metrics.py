"""bvs.eval metrics against hand-computed confusion matrices and scikit-learn."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from sklearn.metrics import average_precision_score, roc_auc_score

from bvs import ground
from bvs.errors import BVSError
from bvs.eval import (
    METRIC_KEYS,
    aggregate,
    auc_pr,
    auc_roc,
    confusion_curve,
    f_beta,
    frame_curve,
    frame_metrics,
    json_safe,
    parse_settings,
    table_csv,
    table_md,
)
from bvs.eval.metrics import resample_pr, resample_roc
from bvs.testing.scenes import scene


def test_hand_computed_confusion_counts():
    score = np.array([0.1, 0.2, 0.2, 0.9, np.inf])
    truth = np.array([1, 0, 1, 0, 1], bool)
    c = confusion_curve(score, truth)
    assert c.thresholds.tolist() == [0.1, 0.2, 0.9, np.inf]
    assert c.tp.tolist() == [0, 1, 2, 2, 3]
    assert c.fp.tolist() == [0, 0, 1, 2, 2]
    assert (c.positives, c.negatives) == (3, 2)
    # at t = 0.2: TP 2, FP 1, FN 1, TN 1
    m = frame_metrics(c, 0.2)
    p, r = 2 / 3, 2 / 3
    assert m["f1_fixed"] == pytest.approx(2 * p * r / (p + r))
    assert m["f05_fixed"] == pytest.approx(1.25 * p * r / (0.25 * p + r))
    assert m["acc_fixed"] == pytest.approx(3 / 5)
    # TPR = TP/(TP+FN) (eq. 4.5 corrected), not TP/(TP+FP)
    k = c.index_at(0.2)
    assert c.tpr[k] == pytest.approx(2 / 3) and c.fpr[k] == pytest.approx(1 / 2)
    # ROC points (0,0) (0,1/3) (1/2,2/3) (1,2/3) (1,1): trapezoid area by hand
    assert m["auc_roc"] == pytest.approx(0.5 * (1 / 3 + 2 / 3) / 2 + 0.5 * 2 / 3)
    # PR step rule: recall steps 1/3 at P=1, 1/3 at P=2/3, 1/3 at P=3/5
    assert m["auc_pr"] == pytest.approx((1 + 2 / 3 + 3 / 5) / 3)
    # best thresholds: F1 max at t=0.2 or inf (both 2/3 vs 0.75): inf gives P=.6 R=1 F1=.75
    assert m["f1_best"] == pytest.approx(0.75)
    assert m["acc_best"] == pytest.approx(3 / 5)


def test_pixel_masks_hand_confusion():
    truth = np.array([[1, 1, 0, 0],
                      [1, 1, 0, 0],
                      [1, 1, 1, 0],
                      [1, 1, 1, 1]], bool)
    score = np.where(np.array([[0, 1, 1, 0],
                               [1, 1, 0, 0],
                               [1, 1, 1, 1],
                               [1, 1, 1, 1]], bool), 0.1, 1.0)
    # at t=0.5, by hand: TP 1+2+3+4 = 10, FP (0,2) (2,3) = 2, FN (0,0) = 1,
    # TN (0,3) (1,2) (1,3) = 3
    pred = score <= 0.5
    tp, fp = int((pred & truth).sum()), int((pred & ~truth).sum())
    fn, tn = int((~pred & truth).sum()), int((~pred & ~truth).sum())
    assert (tp, fp, fn, tn) == (10, 2, 1, 3)
    m = frame_metrics(confusion_curve(score, truth), 0.5)
    assert m["acc_fixed"] == pytest.approx(13 / 16)
    assert m["f1_fixed"] == pytest.approx(2 * 10 / (2 * 10 + 2 + 1))


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("ties", [False, True])
def test_auc_matches_sklearn(seed, ties):
    rng = np.random.default_rng(seed)
    n = 2000
    truth = rng.random(n) < 0.4
    score = rng.random(n) - 0.3 * truth               # lower score = more likely positive
    if ties:
        score = np.round(score * 20) / 20
    c = confusion_curve(score, truth)
    # sklearn: higher score = positive, so pass -score
    assert auc_roc(c) == pytest.approx(roc_auc_score(truth, -score), abs=1e-12)
    assert auc_pr(c) == pytest.approx(average_precision_score(truth, -score), abs=1e-12)
    # the trapezoidal PR rule is a different number (interpolates between operating points)
    assert auc_pr(c, "trapezoid") != pytest.approx(auc_pr(c), abs=1e-6)


def test_weighted_block_curve_equals_pixel_curve():
    _, d, label = scene(3)
    r = ground.detect(d, 32)
    pix = confusion_curve(r.score, label)
    blk, pos, tot = frame_curve(r.critical, label, 32)
    assert tot.sum() == label.size and pos.sum() == label.sum()
    np.testing.assert_array_equal(pix.thresholds, blk.thresholds)
    np.testing.assert_allclose(pix.tp, blk.tp)
    np.testing.assert_allclose(pix.fp, blk.fp)
    # the fixed-threshold prediction of the curve is the core's accessible section
    k = blk.index_at(ground.DEFAULT_MAX_DEVIATION)
    mask = ground.accessible_section(d)
    assert blk.tp[k] == (mask & label).sum() and blk.fp[k] == (mask & ~label).sum()


def test_degenerate_frames():
    c = confusion_curve(np.array([0.1, 0.5]), np.array([False, False]))   # no positives
    m = frame_metrics(c)
    assert math.isnan(m["auc_roc"]) and math.isnan(m["auc_pr"]) and math.isnan(m["f1_best"])
    assert m["acc_fixed"] == 0.5
    c = confusion_curve(np.array([0.1, 0.5]), np.array([True, True]))     # no negatives
    assert math.isnan(auc_roc(c)) and auc_pr(c) == 1.0
    c = confusion_curve(np.array([1.0, 1.0]), np.array([True, False]))
    assert f_beta(c, 1.0)[0] == 0.0                    # nothing predicted: F = 0
    assert c.precision[0] == 1.0                       # and precision taken as 1
    with pytest.raises(ValueError, match="NaN"):
        confusion_curve(np.array([np.nan]), np.array([True]))


def test_resampled_curves_are_bounded_and_monotone():
    _, d, label = scene(4)
    c, _, _ = frame_curve(ground.detect(d, 32).critical, label, 32)
    roc, pr = resample_roc(c), resample_pr(c)
    assert roc[0] >= 0 and roc[-1] == 1.0 and np.all(np.diff(roc) >= -1e-12)
    assert np.all((pr >= 0) & (pr <= 1)) and np.all(np.diff(pr) <= 1e-12)


def _metrics(v):
    return dict.fromkeys(METRIC_KEYS, v)


def test_aggregate_per_video_and_overall():
    frames = [("a", _metrics(0.2)), ("a", _metrics(0.4)), ("a", _metrics(0.6)),
              ("b", _metrics(1.0))]
    r = aggregate(frames, ["a", "b"], {"stereo": "gt"})
    assert set(r) == {"videos", "overall", "config"}
    a = r["videos"]["a"]
    assert a["frames"] == 3
    assert a["mean"]["auc_roc"] == pytest.approx(0.4)
    assert a["std"]["auc_roc"] == pytest.approx(np.std([0.2, 0.4, 0.6]))   # ddof = 0
    assert r["videos"]["b"]["std"]["f1_best"] == 0.0
    assert r["overall"]["mean"]["acc_best"] == pytest.approx((0.4 + 1.0) / 2)
    assert r["overall"]["frame_weighted_mean"]["acc_best"] == pytest.approx(2.2 / 4)
    assert r["overall"]["std"]["auc_pr"] == pytest.approx((np.std([0.2, 0.4, 0.6]) + 0) / 2)


def test_aggregate_skips_nan_frames():
    frames = [("a", _metrics(0.5)), ("a", {**_metrics(0.7), "auc_roc": float("nan")})]
    r = aggregate(frames, ["a"], {})
    assert r["videos"]["a"]["mean"]["auc_roc"] == 0.5
    assert r["videos"]["a"]["mean"]["f1_fixed"] == pytest.approx(0.6)
    assert json.loads(json.dumps(json_safe({"x": float("nan"), "y": np.float32(1)}))) == \
        {"x": None, "y": 1.0}


def test_tables_have_the_thesis_columns():
    frames = [("Alley", _metrics(0.9)), ("Alley", _metrics(0.8)), ("Car", _metrics(0.5))]
    r = json_safe(aggregate(frames, ["Alley", "Car"], {"stereo": "gt", "block_size": 32,
                                                       "max_deviation": np.pi / 8}))
    md = table_md(r)
    # the thesis' columns; its two "Accuracy" columns are told apart (issue 9)
    header = ("| Name | ∫ROC | ∫PR | F̂0.5 | F0.5 | F̂1 | F1 | Accuracy (best) | "
              "Accuracy (fixed) |")
    lines = [ln for ln in md.splitlines() if ln.startswith("| Name")]
    assert len(lines) == 2                                   # figure 4.14 and 4.15
    assert all(" ".join(ln.split()) == header for ln in lines)
    assert "| Alley" in md and "0.850" in md and "0.0500" in md and "x̄" in md
    rows = [ln.split(",") for ln in table_csv(r).strip().splitlines()]
    assert rows[0] == ["table", "name", "frames", *METRIC_KEYS]
    assert [(x[0], x[1]) for x in rows[1:]] == [
        ("mean", "Alley"), ("mean", "Car"), ("mean", "x̄"), ("mean", "x̄ (frame-weighted)"),
        ("std", "Alley"), ("std", "Car"), ("std", "x̄")]
    assert float(rows[1][3]) == pytest.approx(0.85)


def test_parse_settings():
    assert parse_settings(["ground.maxDeviationDegrees=30", "ground.min_valid_fraction=0.3"]) \
        == {"max_deviation_degrees": 30, "min_valid_fraction": 0.3}
    assert parse_settings(["sgbm.numDisparities=64"], "sgbm") == \
        {"stereo_params": {"numDisparities": 64}}
    assert parse_settings(["elas.add_corners=off"], "elas") == \
        {"stereo_params": {"add_corners": False}}
    for bad in (["ground.nope=1"], ["block_size=3"], ["elas.x=1"], ["foo.bar=1"]):
        with pytest.raises(BVSError):
            parse_settings(bad, "gt")
