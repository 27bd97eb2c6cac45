"""WAV files in and out, resampling and mixing."""

from __future__ import annotations

import wave

import numpy as np
import pytest

from bvs.errors import BVSError
from bvs.guide.audio import WavWriter, mix_into, read_wav, resample, write_wav


def test_wav_round_trip_stereo_and_mono(tmp_path):
    t = np.arange(4410) / 44100
    st = np.stack([0.5 * np.sin(2 * np.pi * 440 * t), np.zeros_like(t)], 1)
    p = write_wav(tmp_path / "s.wav", st, 44100)
    with wave.open(str(p)) as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate(), w.getnframes()) == \
            (2, 2, 44100, 4410)
    back, rate = read_wav(p)
    assert rate == 44100 and np.abs(back - st).max() < 1e-4
    mono, _ = read_wav(write_wav(tmp_path / "m.wav", st[:, 0], 8000))
    assert mono.ndim == 1 and len(mono) == 4410


def test_writer_appends_chunks(tmp_path):
    w = WavWriter(tmp_path / "x.wav", 8000)
    for _ in range(3):
        w.write(np.full((100, 2), 0.25, np.float32))
    w.close()
    a, _ = read_wav(tmp_path / "x.wav")
    assert a.shape == (300, 2) and np.allclose(a, 0.25, atol=1e-4)


def test_resample_and_mix():
    x = np.sin(np.linspace(0, 20, 2205)).astype(np.float32)
    y = resample(x, 22050, 44100)
    assert len(y) == 4410
    track = mix_into(np.zeros(100, np.float32), np.ones(50, np.float32), 80)
    assert len(track) == 130 and track[79] == 0 and track[80] == 1


def test_unreadable_wav_is_a_one_line_error(tmp_path):
    p = tmp_path / "bad.wav"
    p.write_bytes(b"not a wav")
    with pytest.raises(BVSError, match="bad.wav: cannot read WAV"):
        read_wav(p)


def test_mix_wavs_speech_and_sonification(tmp_path):
    from bvs.guide.audio import mix_wavs

    speech = write_wav(tmp_path / "speech.wav", np.full(22050, 0.8, np.float32), 22050)
    sound = write_wav(tmp_path / "sound.wav", np.full((88200, 2), 0.6, np.float32), 44100)
    mixed, rate = read_wav(mix_wavs([speech, sound], tmp_path / "mix.wav"))
    assert rate == 44100 and mixed.shape == (88200, 2)
    assert np.abs(mixed).max() <= 1.0                       # 0.8 + 0.6 scaled, no clipping
    assert mixed[1000, 0] == pytest.approx(1.0, abs=1e-3)
    assert mixed[-1000, 0] == pytest.approx(0.6 / 1.4, abs=1e-3)
