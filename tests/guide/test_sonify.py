"""Sonification analysed from the sound it makes: pan, pulse rate, pitch, stop alarm."""

from __future__ import annotations

import numpy as np
import pytest

from bvs.guide.audio import read_wav, write_wav
from bvs.guide.sonify import SonifyMapping, SonifyPhase, distance_value, render
from tests.guide.helpers import make_advice

RATE = 44100


def sound(advice, seconds=3.0, mapping=None, chunks=45):
    """Render in per-frame chunks, as the module does, and return the joined audio."""
    mapping = mapping or SonifyMapping()
    n = int(seconds * RATE)
    parts, phase = [], SonifyPhase()
    edges = np.linspace(0, n, chunks + 1).astype(int)
    for a, b in zip(edges, edges[1:]):
        x, phase = render(advice, b - a, RATE, mapping, phase)
        parts.append(x)
    return np.concatenate(parts)


def pulse_rate(audio) -> float:
    env = np.abs(audio).max(axis=1)
    win = int(0.002 * RATE)
    env = env[: len(env) // win * win].reshape(-1, win).max(axis=1)
    on = env > 0.5 * env.max()
    onsets = np.count_nonzero(on[1:] & ~on[:-1]) + int(on[0])
    return onsets / (len(audio) / RATE)


def dominant_hz(x) -> float:
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    return float(np.fft.rfftfreq(len(x), 1 / RATE)[spec.argmax()])


def test_left_right_energy_follows_the_heading(tmp_path):
    shares = []
    for heading in (-45, -20, 0, 20, 45):
        p = write_wav(tmp_path / f"h{heading}.wav", sound(make_advice(5.0, heading)), RATE)
        audio, _ = read_wav(p)                          # analyse the file itself
        e = (audio.astype(np.float64) ** 2).sum(axis=0)
        shares.append(e[1] / e.sum())
    assert shares[0] < 0.01 and shares[-1] > 0.99
    assert shares[2] == pytest.approx(0.5, abs=0.01)
    assert all(a < b for a, b in zip(shares, shares[1:]))


@pytest.mark.parametrize("distance", [2.0, 3.5, 6.0, 9.0])
def test_pulse_rate_follows_the_distance(distance):
    rate = pulse_rate(sound(make_advice(distance), seconds=4.0))
    expected = distance_value(distance, 1.5, 10.0, 8.0, 1.0)
    assert rate == pytest.approx(expected, abs=max(0.3, 0.1 * expected))


def test_pulses_get_faster_as_the_obstacle_nears():
    rates = [pulse_rate(sound(make_advice(d), seconds=4.0)) for d in (9.0, 6.0, 3.0, 1.8)]
    assert all(a < b for a, b in zip(rates, rates[1:]))


def test_pitch_follows_the_distance():
    m = SonifyMapping(distance_cue="pitch")
    pitches = [dominant_hz(sound(make_advice(d), 1.0, m)[:, 0]) for d in (9.0, 5.0, 2.0)]
    for d, f in zip((9.0, 5.0, 2.0), pitches):
        assert f == pytest.approx(distance_value(d, 1.5, 10.0, 1200.0, 300.0), rel=0.02)
    assert pitches[0] < pitches[1] < pitches[2]


def test_stop_sound_is_distinct():
    stop = sound(make_advice(1.0), 2.0)
    normal = sound(make_advice(2.0), 2.0)
    assert np.allclose(stop[:, 0], stop[:, 1])              # centred, on both ears
    spec = np.abs(np.fft.rfft(stop[:, 0]))
    freqs = np.fft.rfftfreq(len(stop), 1 / RATE)

    def band(f):
        return spec[(freqs > f - 20) & (freqs < f + 20)].sum()

    assert band(1500) > 10 * band(660) and band(1000) > 10 * band(660)
    assert band(4500) > 0.1 * band(1500)                    # the third harmonic: timbre
    nspec = np.abs(np.fft.rfft(normal[:, 0]))
    assert nspec[(freqs > 640) & (freqs < 680)].sum() > 10 * nspec[
        (freqs > 1480) & (freqs < 1520)].sum()
    assert (stop ** 2).mean() > 2 * (normal ** 2).mean()    # louder


def test_chunks_join_without_clicks():
    x = sound(make_advice(5.0, 10.0, ), 1.0, SonifyMapping(distance_cue="pitch"))
    assert np.abs(np.diff(x[:, 1])).max() < 0.2             # a jump would be a click


def test_bad_mapping_is_rejected():
    with pytest.raises(ValueError, match="distance_cue"):
        SonifyMapping(distance_cue="colour")


@pytest.mark.parametrize("heading", [-40.0, -15.0, 20.0, 45.0])
def test_binaural_delay_and_level_follow_the_heading(heading):
    from bvs.guide.sonify import interaural_delay_s

    m = SonifyMapping(distance_cue="pitch", spatial="binaural")
    x = sound(make_advice(6.0, heading), 0.5, m).astype(np.float64)
    left, right = x[:, 0], x[:, 1]
    near, far = (right, left) if heading > 0 else (left, right)
    assert (near ** 2).sum() > 1.5 * (far ** 2).sum()
    lags = np.arange(-40, 41)
    # the far ear hears the same tone later: its best match is the near ear shifted
    score = [np.dot(near[100:-100], np.roll(far, -k)[100:-100]) for k in lags]
    lag = lags[int(np.argmax(score))]
    assert lag == pytest.approx(abs(interaural_delay_s(heading)) * RATE, abs=1.5)
