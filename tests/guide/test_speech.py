"""Offline speech with espeak-ng: WAV files whose lengths follow the messages."""

from __future__ import annotations

import pytest

from bvs.guide import speech
from bvs.guide.audio import read_wav
from tests.guide.speech_support import require_speech

MESSAGES = ["stop", "path clear", "obstacle ahead, 2 metres"]


def test_wavs_exist_and_grow_with_the_message(tmp_path):
    require_speech()
    lengths = []
    for i, m in enumerate(MESSAGES):
        p = speech.synthesize(m, tmp_path / f"m{i}.wav")
        audio, rate = read_wav(p)
        assert rate > 8000 and audio.ndim == 1
        assert abs(audio).max() > 0.05                       # not silence
        lengths.append(len(audio) / rate)
    assert 0.2 < lengths[0] < lengths[1] < lengths[2] < 4.0


def test_rate_and_voice_options(tmp_path):
    require_speech()
    slow, rate = speech.synthesize_array("keep left", rate=100)
    fast, _ = speech.synthesize_array("keep left", rate=300)
    assert len(fast) < 0.7 * len(slow)
    de, _ = speech.synthesize_array("keep left", voice="de")
    assert len(de) > 0


def test_engine_failure_is_a_one_line_error(monkeypatch, tmp_path):
    fake = tmp_path / "fake-engine"                     # fails with two lines of stderr
    fake.write_text("#!/bin/sh\necho 'error: no voice xx' >&2\necho more >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(speech, "ENGINE", str(fake))
    with pytest.raises(speech.BVSError) as e:
        speech.synthesize("stop", tmp_path / "x.wav", voice="xx")
    assert "\n" not in str(e.value)
    assert str(e.value).endswith("failed for voice 'xx': error: no voice xx")


def test_missing_engine_gives_one_clear_line(monkeypatch, tmp_path):
    monkeypatch.setattr(speech.shutil, "which", lambda name: None)
    why = speech.speech_unavailable()
    assert why and "\n" not in why and "make speech" in why
    with pytest.raises(speech.SpeechUnavailable, match="espeak-ng not found"):
        speech.synthesize("stop", tmp_path / "x.wav")


def test_unknown_voices_are_named():
    require_speech()
    assert speech.unknown_voice("en") is None
    assert speech.unknown_voice("en-gb+f3") is None
    assert speech.unknown_voice("de") is None
    assert "no voice 'xx-nowhere'" in speech.unknown_voice("xx-nowhere")
    assert "no voice variant 'zz9'" in speech.unknown_voice("en+zz9")
