"""`bvs sim OUT` without --videos/--frames announces its 1800 frames before rendering."""

from __future__ import annotations

import logging

import pytest

import bvs.sim
from bvs.cli.main import main
from bvs.sim.estimate import estimate


@pytest.fixture
def calls(monkeypatch, caplog):
    """Record generate() calls instead of rendering, and the warnings seen before each."""
    seen = []

    def fake_generate(outdir, videos=None, frames=90, **kwargs):
        seen.append({"videos": videos, "frames": frames, **kwargs,
                     "warnings_before": [r.getMessage() for r in caplog.records
                                         if r.levelno >= logging.WARNING]})
        return ["x"]

    monkeypatch.setattr(bvs.sim, "generate", fake_generate)
    caplog.set_level(logging.WARNING, logger="bvs.sim")
    return seen


def test_default_render_warns_with_size_and_time_first(tmp_path, calls):
    assert main(["sim", str(tmp_path / "out"), "--no-progress"]) == 0
    (call,) = calls
    assert call["videos"] == "all" and str(call["frames"]) == "90"   # defaults unchanged
    (msg,) = call["warnings_before"]
    assert "no --videos/--frames given" in msg
    assert "all 20 videos x 90 frames" in msg
    assert "1800 stereo frames at 1028x768" in msg
    assert "GB" in msg and "min" in msg
    assert "--videos" in msg and "--frames" in msg                  # how to render less


def test_scale_and_supersample_change_the_estimate(tmp_path, calls):
    assert main(["sim", str(tmp_path / "o"), "--scale", "0.5", "--supersample", "1",
                 "--no-progress"]) == 0
    (msg,) = calls[0]["warnings_before"]
    assert "1800 stereo frames at 514x384" in msg
    assert estimate(1800, 0.5, 1).text() in msg


def test_explicit_small_render_does_not_warn(tmp_path, calls):
    assert main(["sim", str(tmp_path / "o"), "--videos", "sidewalk", "--no-progress"]) == 0
    assert main(["sim", str(tmp_path / "o"), "--frames", "30", "--videos", "alley,ramp",
                 "--no-progress"]) == 0
    assert [c["warnings_before"] for c in calls] == [[], []]


def test_explicit_big_render_warns_too(tmp_path, calls):
    assert main(["sim", str(tmp_path / "o"), "--frames", "thesis", "--no-progress"]) == 0
    (msg,) = calls[0]["warnings_before"]
    assert "7789 stereo frames" in msg                               # figure 4.4 total


def test_estimate_scales_with_frames_pixels_and_rays():
    one = estimate(100, 1.0, 1)
    assert estimate(200, 1.0, 1).seconds == pytest.approx(2 * one.seconds)
    assert estimate(100, 1.0, 2).seconds == pytest.approx(4 * one.seconds)
    assert estimate(100, 0.5, 1).bytes == pytest.approx(one.bytes * 514 * 384 / (1028 * 768))
    assert estimate(100, 1.0, 1, raw=True).seconds > one.seconds
