"""Sonify module: one frame of stereo sound per advice, written to a WAV file."""

from __future__ import annotations

import numpy as np
import pytest

import bvs
from bvs.guide.audio import read_wav
from bvs.modules.Sonify import Sonify
from bvs.testing import feed, listen
from tests.guide.helpers import make_advice


def test_sonify_writes_the_session_with_pan_and_stop(tmp_path):
    m = Sonify("sonify", wavFile=str(tmp_path / "s.wav"), sampleRate=22050)
    m.setup()
    src = feed(m, "inAdvice")
    chunks = listen(m, "outAudio")
    assert m.execute() == bvs.Status.NOINPUT
    advices = [make_advice(6.0, -40.0)] * 15 + [make_advice(6.0, 40.0)] * 15 + \
        [make_advice(1.0)] * 15
    for a in advices:
        src.send(a)
        assert m.execute() == bvs.Status.OK
        assert chunks.receive().shape[1] == 2
    m.teardown()
    audio, rate = read_wav(tmp_path / "s.wav")
    assert rate == 22050 and audio.shape == (3 * 22050, 2)
    first, second, third = (audio[i * rate:(i + 1) * rate].astype(float) for i in range(3))
    assert (first[:, 0] ** 2).sum() > 20 * (first[:, 1] ** 2).sum()       # left
    assert (second[:, 1] ** 2).sum() > 20 * (second[:, 0] ** 2).sum()     # right
    assert np.allclose(third[:, 0], third[:, 1], atol=1e-4)               # stop: centred
    spec = np.abs(np.fft.rfft(third[:, 0]))
    freqs = np.fft.rfftfreq(len(third), 1 / rate)
    assert freqs[spec.argmax()] in (pytest.approx(1500, abs=5), pytest.approx(1000, abs=5))


def test_sonify_pitch_option():
    m = Sonify("sonify", distanceCue="pitch", pitchFarHz=200.0, pitchNearHz=800.0,
               sampleRate=8000)
    src = feed(m, "inAdvice")
    out = listen(m, "outAudio")
    for d in (10.0, 1.5):
        parts = []
        for _ in range(15):
            src.send(make_advice(d, blocked=False))
            m.execute()
            parts.append(out.receive())
        x = np.concatenate(parts)[:, 0]
        spec = np.abs(np.fft.rfft(x))
        f = np.fft.rfftfreq(len(x), 1 / 8000)[spec.argmax()]
        assert f == pytest.approx(200.0 if d == 10.0 else 800.0, abs=3)
    with pytest.raises(bvs.ConfigError, match="distanceCue"):
        Sonify("s", distanceCue="loud")
