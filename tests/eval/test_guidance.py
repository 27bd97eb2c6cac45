"""``bvs eval --guidance`` (bvs.eval.guidance): metrics on hand-made advice sequences with
known answers, and the whole evaluation on a tiny analytic dataset (a wall approached)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bvs.cli.main import main
from bvs.dataset import layout
from bvs.eval.guidance import (
    AdviceRecord,
    alert_latencies,
    blocked_agreement,
    evaluate_guidance,
    guidance_metrics,
)
from bvs.sim import make_rig, write_calibration
from bvs.testing.scenes import ground_plane


def rec(frame, ref_b, est_b, ref_f=5.0, est_f=5.0, ref_h=0.0, est_h=0.0, video="v",
        go_b=False):
    return AdviceRecord(video, frame, ref_f, ref_h, ref_b, est_f, est_h, est_b, ref_f, go_b)


def test_blocked_precision_and_recall_separate_misses_from_false_alarms():
    ref = [1, 1, 1, 1, 0, 0, 0, 0]
    est = [1, 1, 0, 0, 1, 0, 0, 0]          # 2 hits, 2 misses, 1 false alarm
    r = blocked_agreement(ref, est)
    assert (r["tp"], r["fp"], r["fn"], r["tn"]) == (2, 1, 2, 3)
    assert r["precision"] == pytest.approx(2 / 3) and r["recall"] == pytest.approx(0.5)
    none = blocked_agreement([0, 0], [0, 0])
    assert math.isnan(none["precision"]) and math.isnan(none["recall"])


def test_alert_latency_counts_frames_and_misses_and_splits_at_gaps():
    frames = list(range(12))
    ref = [0, 1, 1, 1, 1, 0, 0, 1, 1, 0, 1, 1]
    est = [0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 1, 1]
    assert alert_latencies(frames, ref, est) == ([2, 0], 1)
    # an early alert before the reference is blocked does not count as caught at 0
    assert alert_latencies(range(4), [0, 0, 1, 1], [1, 0, 0, 1]) == ([1], 0)
    # labelled every 5th frame: each labelled frame is its own run, latency in frames
    assert alert_latencies([30, 35, 40], [1, 1, 0], [0, 1, 0]) == ([0], 1)


def test_metrics_on_a_hand_made_sequence():
    recs = [rec(0, 0, 0, 10.0, 9.0, 0.0, 2.0), rec(1, 0, 0, 8.0, 8.0, 0.0, -4.0),
            rec(2, 1, 0, 1.0, 2.0, 0.0, 10.0), rec(3, 1, 1, 0.0, 0.5, 0.0, 0.0),
            rec(4, 1, 1, 1.2, 1.2, 0.0, 30.0)]
    m = guidance_metrics(recs)
    assert m["frames"] == 5 and m["blocked_ref"] == 3
    assert m["blocked_precision"] == 1.0 and m["blocked_recall"] == pytest.approx(2 / 3)
    assert m["heading_median_deg"] == 4.0
    assert m["heading_p90_deg"] == pytest.approx(np.percentile([2, 4, 10, 0, 30], 90))
    # free_ref = 0 is left out: |9-10|/10, 0, |2-1|/1, 0
    assert m["free_rel_median"] == pytest.approx(0.05)
    assert (m["alerts"], m["missed_alerts"], m["latency_median_frames"]) == (1, 0, 1.0)
    assert m["ground_only_recall"] == 0.0


def test_alerts_never_span_two_videos():
    recs = [rec(0, 0, 0, video="a"), rec(1, 1, 0, video="a"),
            rec(2, 1, 1, video="b"), rec(3, 0, 0, video="b")]
    m = guidance_metrics(recs)
    assert (m["alerts"], m["missed_alerts"], m["latency_median_frames"]) == (2, 1, 0.0)


# -- end to end: a wall approached on an analytic ground plane ---------------------------

F, SHAPE, HEIGHT, PITCH = 200.0, (192, 257), 1.4, 0.4
DISTANCES = [4.0, 3.4, 2.8, 2.3, 1.9, 1.6, 1.4, 1.3, 1.3, 1.3]   # the wall, per frame


def foot_row(distance):
    """Image row of the ground point ``distance`` m ahead (camera pitched down)."""
    return int(round((SHAPE[0] - 1) / 2 + F * math.tan(math.atan(HEIGHT / distance) - PITCH)))


def wall_dataset(root, with_wall_in_estimate=True):
    write_calibration(layout.calib_path(root), make_rig(0.25))   # f = 200, 257 x 192
    g = ground_plane(SHAPE, focal=F, baseline=0.12, height=HEIGHT, pitch=PITCH)
    for k, dist in enumerate(DISTANCES):
        row = foot_row(dist)
        d = g.copy()
        d[:row] = g[row].mean()                     # a wall across the whole view
        label = np.zeros(SHAPE, bool)
        label[row:] = True
        img = (np.clip(d, 0, 60) * 4).astype(np.uint8)
        layout.write_frame(root, "walk", k, img, img, label=label,
                           disparity=d if with_wall_in_estimate else g, gt_disparity=d)
    layout.write_videos(root, ["walk"])
    return root


def test_reference_sees_the_wall_close_in():
    assert 0 < foot_row(DISTANCES[0]) < foot_row(DISTANCES[-1]) < SHAPE[0]


def test_evaluate_guidance_on_the_known_answer(tmp_path):
    ds = wall_dataset(tmp_path / "ds")
    res = evaluate_guidance(ds, tmp_path / "out", stereo="gt", progress=False,
                            detector_params={"block_size": 16})
    recs = res["records"]
    assert [r.frame for r in recs] == list(range(len(DISTANCES)))
    ref_free = [r.ref_free for r in recs]
    assert ref_free[0] == pytest.approx(4.0, rel=0.15) and ref_free[-1] < 1.5
    assert all(a >= b - 1e-6 for a, b in zip(ref_free, ref_free[1:]))  # closer and closer
    m = res["overall"]
    assert m["blocked_ref"] >= 3 and m["blocked_recall"] == 1.0
    assert m["blocked_precision"] == 1.0 and m["missed_alerts"] == 0
    assert m["heading_median_deg"] <= 10 and m["free_rel_median"] <= 0.15
    for name in ("guidance.json", "guidance.md", "guidance_frames.csv"):
        assert (tmp_path / "out" / name).is_file()
    assert (tmp_path / "out" / "guidance_frames.csv").read_text().count("\n") == 11


def test_cli_guidance_reports_a_missed_wall(tmp_path, capsys):
    ds = wall_dataset(tmp_path / "ds", with_wall_in_estimate=False)   # a matcher blind to it
    out = tmp_path / "out"
    rc = main(["eval", str(ds), "--stereo", "precomputed", "--guidance", "--out", str(out),
               "--no-plots", "--workers", "1", "--quiet", "--set", "ground.block_size=16"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "guidance" in text and "recall 0" in text
    g = json.loads((out / "results.json").read_text())["guidance"]
    assert g["overall"]["blocked_recall"] == 0.0 and g["overall"]["missed_alerts"] == 1
    assert g["overall"]["blocked_precision"] is None      # nothing predicted blocked
    assert g["config"]["stereo"] == "precomputed" and g["config"]["detector"] == "thesis"
    assert "walk" in (out / "guidance.md").read_text()
    rc = main(["eval", str(ds), "--stereo", "precomputed", "--guidance", "--out", str(out),
               "--no-plots", "--workers", "1", "--quiet", "--set", "ground.block_size=16",
               "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["guidance"]["overall"]["missed_alerts"] == 1


def test_cli_guidance_takes_one_detector(tmp_path, capsys):
    ds = wall_dataset(tmp_path / "ds")
    rc = main(["eval", str(ds), "--stereo", "gt", "--guidance", "--detector", "thesis,normals",
               "--out", str(tmp_path / "o"), "--quiet"])
    assert rc == 2 and "--guidance takes one --detector" in capsys.readouterr().err


def test_oracle_on_ground_truth_equals_the_reference(tmp_path):
    ds = wall_dataset(tmp_path / "ds")
    m = evaluate_guidance(ds, stereo="gt", detector="labels", progress=False)["overall"]
    assert (m["blocked_precision"], m["blocked_recall"], m["missed_alerts"]) == (1.0, 1.0, 0)
    assert m["heading_p90_deg"] == 0.0 and m["free_rel_median"] == 0.0
    assert m["latency_max_frames"] == 0.0
