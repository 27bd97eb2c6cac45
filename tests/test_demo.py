"""``make demo`` (bvs.demo): the guidance chain draws the advice over the accessible
section and writes the guidance WAV; on a 4-frame sample at 1/5 scale."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np

from bvs.demo import demo_config, run_pipeline
from bvs.guide import audio, speech
from bvs.modulespec import specs_from_config
from bvs.sim import generate

ROOT = Path(__file__).resolve().parents[1]


def test_demo_config_draws_the_advice_over_the_ground_picture():
    specs = {s.id: s for s in specs_from_config(demo_config(ROOT / "examples" /
                                                            "guidance.conf"))}
    assert specs["guide"].connections["inImage"] == ("ground", "out1")
    assert specs["ground"].connections["inImage"] == ("calib", "out1")
    assert specs["vid"].connections["in1"] == ("guide", "out1")


def tiny_demo(root: Path) -> Path:
    """examples/guidance.conf beside a 4-frame sidewalk sample at 1/5 scale."""
    (root / "examples").mkdir()
    shutil.copy(ROOT / "examples" / "guidance.conf", root / "examples")
    generate(root / "data" / "sample", videos=["sidewalk"], frames=4, scale=0.2,
             progress=False)
    out = root / "out" / "demo"
    out.mkdir(parents=True)
    return out


def test_demo_pipeline_writes_the_video_and_the_guidance_wav(tmp_path):
    out = tiny_demo(tmp_path)
    video, wav = run_pipeline(tmp_path / "examples" / "guidance.conf", out)
    cap = cv2.VideoCapture(str(video))
    frames = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img)
    cap.release()
    assert len(frames) == 4 and frames[0].shape[:2] == (154, 206)
    # the heading arrow (yellow) is drawn over the ground detector's green section
    b, g, r = (frames[0][..., k].astype(int) for k in range(3))
    assert ((b < 90) & (g > 170) & (r > 200)).sum() > 30
    sound, rate = audio.read_wav(wav)
    assert sound.ndim == 2 and sound.shape[1] == 2
    sonified, srate = audio.read_wav(out / "guidance_sonify.wav")
    assert abs(len(sonified) / srate - 4 / 15) < 0.01         # 1/15 s of sound per frame
    assert len(sound) / rate >= 4 / 15 - 0.01 and np.abs(sound).max() > 0.01
    if speech.speech_unavailable() is None:       # the speech is mixed in
        spoken, srate = audio.read_wav(out / "guidance_speech.wav")
        assert len(sound) / rate >= len(spoken) / srate - 0.01


def test_demo_without_espeak_says_so_and_mixes_the_sonification_only(tmp_path, monkeypatch,
                                                                      capsys):
    out = tiny_demo(tmp_path)
    monkeypatch.setattr(speech, "speech_unavailable", lambda: "espeak-ng not found")
    _, wav = run_pipeline(tmp_path / "examples" / "guidance.conf", out)
    said = [line for line in capsys.readouterr().out.splitlines() if "speech" in line]
    assert said == ["[demo] no speech in the guidance WAV: espeak-ng not found (make speech "
                    "installs espeak-ng)"]
    sound, rate = audio.read_wav(wav)
    sonified, srate = audio.read_wav(out / "guidance_sonify.wav")
    assert len(sound) / rate == len(sonified) / srate
