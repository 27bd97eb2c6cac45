"""CaptureCV's video recorder survives SIGKILL with ``segmentDuration``: a ``bvs run``
recording killed mid-run leaves segments that OpenCV reads up to at most 2 s before the
kill; VideoSink's segments, their playlist and the timer that closes an idle one."""

from __future__ import annotations

import os
import signal
import subprocess
import textwrap
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from bvs.capture import VideoSink, VideoSource, read_all
from bvs.capture.sinks import segment_path, segment_playlist
from tests.support.cli import popen_bvs

FPS = 15          # the recording's rounds (minRoundTime), so 2 s hold at most 30 frames
BITS = 12         # frame numbers painted as 12 black/white blocks, which JPEG keeps

FRAMES = f'''
    import os
    import numpy as np
    import bvs

    class Frames(bvs.Module):
        """Frame i shows i in {BITS} blocks of 16x16; `count` gets the frames sent so far."""
        out = bvs.Output(np.ndarray)
        count = bvs.Option(str, "", "side file")

        def execute(self):
            i = self.info.round
            img = np.full((48, 16 * {BITS}), 128, np.uint8)
            for b in range({BITS}):
                img[16:32, 16 * b:16 * b + 16] = 255 if (i >> b) & 1 else 0
            self.out.send(img)
            with open(self.count + ".tmp", "w") as fh:
                fh.write(str(i + 1))
            os.replace(self.count + ".tmp", self.count)  # never read half-written
'''


def frame_number(img: np.ndarray) -> int:
    grey = img if img.ndim == 2 else img[..., 0]
    return sum(1 << b for b in range(BITS) if grey[24, 16 * b + 8] > 128)


def read_numbers(path: str | Path) -> list[int]:
    cap = cv2.VideoCapture(str(path))
    got = []
    while cap.isOpened():
        ok, img = cap.read()
        if not ok:
            break
        got.append(frame_number(img))
    cap.release()
    return got


def _bvs(*args: str, **kw) -> subprocess.Popen:
    return popen_bvs(*args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, **kw)


@pytest.mark.parametrize("fourcc", ["FFV1", "MJPG"])
def test_sigkill_loses_at_most_two_seconds(tmp_path, fourcc):
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "Frames.py").write_text(textwrap.dedent(FRAMES), encoding="utf-8")
    count = tmp_path / "sent.txt"
    conf = tmp_path / "rec.conf"
    conf.write_text(f"[bvs]\nmodulePath = {mods}\nminRoundTime = {1000 // FPS}\n"
                    "modules = src(Frames), vid(CaptureCV).in1(src.out)\n"
                    f"[src]\ncount = {count}\n"
                    f"[vid]\nmode = record\nvideoFiles = {tmp_path / 'walk.avi'}\n"
                    f"recordFOURCC = {fourcc}\nrecordFPS = {FPS}\nrecordColor = off\n"
                    "segmentDuration = 1\n", encoding="utf-8")
    proc = _bvs("run", str(conf), "--no-shell")
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if count.exists() and int(count.read_text()) >= 3 * FPS + 7:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()[0]
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    sent = int(count.read_text())
    assert sent >= 3 * FPS + 7
    segments = sorted(tmp_path.glob("walk_*.avi"))
    assert len(segments) >= 3 and not (tmp_path / "walk.avi").exists()
    assert [p.name for p in segments] == [f"walk_{i:03d}.avi" for i in range(len(segments))]
    got = [n for p in segments for n in read_numbers(p)]
    assert got == list(range(len(got)))                      # in order, nothing corrupt
    assert sent - 2 * FPS - 1 <= len(got) <= sent + 1         # at most 2 s lost
    # The playlist plays the segments as one video.
    playlist = tmp_path / "walk.ffconcat"
    assert playlist.read_text().splitlines() == (
        ["ffconcat version 1.0"] + [f"file '{p.name}'" for p in segments])
    assert read_numbers(playlist)[:len(got) - FPS] == got[:len(got) - FPS]


def test_segments_by_duration_and_the_idle_timer(tmp_path, caplog):
    file = str(tmp_path / "v.avi")
    sink = VideoSink([file], "FFV1", 10, color=False, segment_duration=0.2)
    sink.open()
    img = np.zeros((48, 16 * BITS), np.uint8)
    n = 0
    deadline = time.monotonic() + 20
    while sink.segments[0] < 3 and time.monotonic() < deadline:
        frame = img.copy()
        for b in range(BITS):
            frame[16:32, 16 * b:16 * b + 16] = 255 if (n >> b) & 1 else 0
        sink.write(0, frame)
        n += 1
        time.sleep(0.01)
    assert sink.segments[0] == 3
    while sink.writers[0] is not None and time.monotonic() < deadline:
        time.sleep(0.01)  # no frame comes: the timer closes the segment by itself
    assert sink.writers[0] is None
    segs = [segment_path(file, i) for i in range(3)]
    got = [k for p in segs for k in read_numbers(p)]  # complete files before close()
    assert got == list(range(n)) and sink.frames[0] == n
    sink.write(0, img)                                 # the next frame: a fourth segment
    with caplog.at_level("INFO", logger="bvs.capture"):
        sink.close()
        sink.close()
    assert sink.segments[0] == 4 and read_numbers(segment_path(file, 3)) == [0]
    assert segment_playlist(file) == str(tmp_path / "v.ffconcat")
    assert len(read_numbers(tmp_path / "v.ffconcat")) == n + 1
    assert len(read_all(VideoSource([str(tmp_path / "v.ffconcat")]))) == n + 1  # CaptureCV
    assert [r.getMessage() for r in caplog.records] == [
        f"wrote {n + 1} frames in 4 segment(s) (v_000.avi .. v_003.avi), listed in "
        f"{tmp_path / 'v.ffconcat'}"]
    assert not os.path.exists(file)


def test_no_segments_by_default(tmp_path):
    sink = VideoSink([str(tmp_path / "v.avi")], "FFV1", 10, color=False)
    for _ in range(3):
        sink.write(0, np.zeros((48, 16 * BITS), np.uint8))
    sink.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.avi"]
    assert len(read_numbers(tmp_path / "v.avi")) == 3
    with pytest.raises(Exception, match="segmentDuration must be >= 0"):
        VideoSink(["x.avi"], segment_duration=-1)
