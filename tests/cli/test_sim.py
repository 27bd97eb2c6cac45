"""`bvs sim` says so when the sample it wrote has no labelled frame (bvs eval needs one)."""

from __future__ import annotations

import logging

from bvs.cli.main import main


def _sim(tmp_path, frames, caplog):
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="bvs.sim"):
        assert main(["sim", str(tmp_path / f"s{frames}"), "--videos", "sidewalk", "--frames",
                     str(frames), "--scale", "0.1", "--supersample", "1",
                     "--no-progress"]) == 0
    return [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]


def test_a_sample_without_labelled_frames_is_named(tmp_path, caplog):
    (msg,) = _sim(tmp_path, 3, caplog)
    assert "no frame is labelled" in msg and "--frames 31" in msg


def test_a_sample_with_a_labelled_frame_is_not_warned(tmp_path, caplog):
    assert _sim(tmp_path, 31, caplog) == []
