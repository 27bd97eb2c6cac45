"""Speech module: messages on changes of state, session and per-message WAV files."""

from __future__ import annotations

import logging

import numpy as np
import pytest

import bvs
from bvs.errors import BVSError
from bvs.guide import speech
from bvs.guide.audio import read_wav
from bvs.modules.Speech import SPEECH_RATE, Speech
from bvs.testing import feed, listen
from tests.guide.helpers import make_advice
from tests.guide.speech_support import require_speech

FPS = 15.0


def sequence():
    """clear 1 s, keep right 1 s, obstacle 2 m 1 s, stop 1 s, clear 2 s, with chatter."""
    seq = [make_advice(10.0)] * 15 + [make_advice(8.0, 30.0)] * 15
    seq += [make_advice(2.2)] * 15 + [make_advice(1.0)] * 15
    seq += [make_advice(10.0) if i % 2 else make_advice(8.0, 30.0) for i in range(30)]
    return seq


def run(module, advices):
    src = feed(module, "inAdvice")
    said = listen(module, "outMessage")
    messages = []
    for a in advices:
        src.send(a)
        assert module.execute() == bvs.Status.OK
        m = said.receive()
        if m is not None:
            messages.append(m)
    module.teardown()
    return messages


def test_speech_session_and_message_wavs(tmp_path):
    require_speech()
    m = Speech("speech", wavFile=str(tmp_path / "session.wav"),
               messageDirectory=str(tmp_path / "msgs"), minInterval=0.9, rate=200)
    m.setup()
    assert m.available
    messages = run(m, sequence())
    assert messages[:4] == ["path clear", "keep right", "obstacle ahead, 2 metres", "stop"]
    assert [msg for _, msg in m.spoken] == messages
    # no message repeats within the minimum interval
    last = {}
    for t, msg in m.spoken:
        assert msg not in last or t - last[msg] >= 0.9
        last[msg] = t
    # one WAV per message, longer for longer messages
    files = sorted((tmp_path / "msgs").glob("speech_*.wav"))
    assert len(files) == len(messages)
    length = {msg: len(read_wav(f)[0]) for f, msg in zip(files, messages)}
    assert length["stop"] < length["path clear"] < length["obstacle ahead, 2 metres"]
    # the session holds each message at its frame time
    audio, rate = read_wav(tmp_path / "session.wav")
    assert rate == SPEECH_RATE and len(audio) >= 90 / FPS * rate
    # each message from its frame time until it ends or the next one cuts it; silence else
    expected = np.zeros(len(audio), bool)
    times = [int(round(t * rate)) for t, _ in m.spoken] + [len(audio)]
    for (start, nxt), msg in zip(zip(times, times[1:]), messages):
        expected[start:min(start + length[msg], nxt)] = True
        assert np.abs(audio[start:start + int(0.3 * rate)]).max() > 0.05, msg
    assert np.abs(audio[~expected]).max() < 1e-3


def test_speech_without_espeak_is_one_line_and_goes_on(tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(speech.shutil, "which", lambda name: None)
    m = Speech("speech", wavFile=str(tmp_path / "session.wav"))
    with caplog.at_level(logging.WARNING, logger="bvs"):
        m.setup()
    assert not m.available
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1 and "espeak-ng not found" in warnings[0]
    assert "\n" not in warnings[0] and "make speech" in warnings[0]
    assert run(m, sequence()[:20]) == ["path clear"]      # still decided and sent
    audio, _ = read_wav(tmp_path / "session.wav")        # a silent session
    assert np.abs(audio).max() == 0
    with pytest.raises(BVSError, match=r"^module 'speech' \(Speech\): espeak-ng not found"):
        Speech("speech", required=True).setup()


def test_live_playback_is_optional(monkeypatch, caplog):
    require_speech()
    import bvs.guide.audio as audio

    monkeypatch.setattr(audio, "live_output_available", lambda: (False, "no audio device"))
    m = Speech("speech", play=True)
    with caplog.at_level(logging.WARNING, logger="bvs"):
        m.setup()
    assert not m.live and any("no audio device" in r.getMessage() for r in caplog.records)
    assert run(m, [make_advice(1.0)]) == ["stop"]


def test_unknown_voice_is_caught_at_setup(caplog):
    require_speech()
    with pytest.raises(BVSError, match=r"Speech\): espeak-ng has no voice 'xx-nowhere'"):
        Speech("speech", language="xx-nowhere", required=True).setup()
    m = Speech("speech", voice="zz9")
    with caplog.at_level(logging.WARNING, logger="bvs"):
        m.setup()
    assert not m.available and "no voice variant 'zz9'" in caplog.text
