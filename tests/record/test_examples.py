"""examples/record_pipeline.conf records figure 4.1's chain; examples/replay_pipeline.conf
replays it, and the replayed results are bit-identical to the recorded ones."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np

from bvs.calib.calibfile import StereoCalibration, save_calibration
from bvs.cli.main import main
from bvs.record import Bag

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
W, H = 192, 144


def _sample(root: Path, frames: int = 3) -> None:
    """data/sample as the example expects it: a rectified random-dot walk + calibration."""
    img = root / "data" / "sample" / "img" / "sidewalk"
    img.mkdir(parents=True)
    for f in range(frames):
        rng = np.random.default_rng(f)
        left = cv2.GaussianBlur(rng.integers(0, 256, (H, W + 16), dtype=np.uint8), (0, 0), 1)
        rows = np.arange(H)[:, None]
        shift = (4 + rows * 10 // H).astype(int)            # a slanted ground: d grows down
        cols = np.clip(np.arange(W)[None, :] + shift, 0, W + 15)
        right = np.take_along_axis(left, cols, axis=1)
        cv2.imwrite(str(img / f"frame_{f:05d}.png"), left[:, :W])
        cv2.imwrite(str(img / f"frame_{f:05d}R.png"), right)
    save_calibration(root / "data" / "sample" / "calib.yml",
                     StereoCalibration.identity((W, H), fx=200.0))


def test_record_then_replay_figure_4_1(tmp_path):
    _sample(tmp_path)
    ex = tmp_path / "examples"
    ex.mkdir()
    for name in ("ground_detection.conf", "record_pipeline.conf", "replay_pipeline.conf"):
        shutil.copy(EXAMPLES / name, ex / name)
    assert main(["run", str(ex / "record_pipeline.conf"), "--no-shell"]) == 0
    live = Bag(tmp_path / "out" / "record" / "walk.mcap")
    assert live.topics() == ["cap/out1", "cap/out2", "elas/outL", "ground/outMask",
                             "ground/out1"]
    assert all(c.count == 3 for c in live.channels)
    # the replay example, plus a recorder of its results
    (ex / "replay_check.conf").write_text(
        "source replay_pipeline.conf\n[bvs]\n"
        "modules += rec(Recorder).in1(elas.outL).in2(ground.outMask)\n"
        "[rec]\nnumNodes = 2\nfile = ../out/record/replay.mcap\n")
    assert main(["run", str(ex / "replay_check.conf"), "--no-shell"]) == 0
    replay = Bag(tmp_path / "out" / "record" / "replay.mcap")
    want = [r for r in live if r.topic in ("elas/outL", "ground/outMask")]
    got = list(replay)
    assert [r.topic for r in got] == [r.topic for r in want] and len(got) == 6
    for a, b in zip(want, got):
        assert a.log_time == b.log_time                   # the camera stamps, passed on
        assert a.value.dtype == b.value.dtype and a.value.tobytes() == b.value.tobytes()
    disp = want[0].value
    assert (disp > 0).mean() > 0.5                        # ELAS found the slanted ground
    assert (tmp_path / "out" / "demo" / "replay.avi").stat().st_size > 0
