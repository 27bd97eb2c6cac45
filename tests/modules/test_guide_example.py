"""examples/guidance.conf runs: figure 4.1 chain + Guide, Speech, Sonify on a small sample."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np

import bvs
from bvs.calib import StereoCalibration, save_calibration
from bvs.capture import VideoSource, read_all
from bvs.guide.audio import read_wav
from bvs.guide.speech import speech_unavailable

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
W, H, FRAMES = 192, 128, 5


def test_guidance_example_writes_video_and_sound(tmp_path):
    root = tmp_path
    (root / "examples").mkdir()
    shutil.copy(EXAMPLES / "guidance.conf", root / "examples" / "guidance.conf")
    img = root / "data" / "sample" / "img" / "sidewalk"
    img.mkdir(parents=True)
    rng = np.random.default_rng(12)
    for k in range(FRAMES):
        right = cv2.GaussianBlur((rng.random((H, W)) * 255).astype(np.uint8), (0, 0), 1.2)
        cv2.imwrite(str(img / f"frame_{k:05d}.png"), np.roll(right, 6, axis=1))
        cv2.imwrite(str(img / f"frame_{k:05d}R.png"), right)
    save_calibration(str(root / "data" / "sample" / "calib.yml"),
                     StereoCalibration.identity((W, H), fx=100.0))
    out = root / "out" / "demo"
    with bvs.BVS(config=str(root / "examples" / "guidance.conf"), log=False,
                 overrides=["elas.disp_max=32", "video_writer.recordFOURCC=FFV1",
                            f"video_writer.videoFiles={out / 'g.avi'}"]) as system:
        for _ in range(FRAMES + 6):
            if system.stopped:
                break
            system.step(1)
        assert system.stopped
        advice = system.module("guide").outAdvice.value
    assert advice is not None and advice.frame == FRAMES - 1
    frames = [fs.images[0] for fs in read_all(VideoSource([str(out / "g.avi")]))]
    assert len(frames) == FRAMES and frames[0].shape == (H, W, 3)
    sound, rate = read_wav(out / "guidance_sonify.wav")
    assert sound.shape == (round(FRAMES * rate / 15), 2)
    if speech_unavailable() is None:
        speech, srate = read_wav(out / "guidance_speech.wav")
        assert len(speech) >= FRAMES / 15 * srate - 1 and np.abs(speech).max() > 0.05
