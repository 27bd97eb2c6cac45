"""Which message is spoken when: state changes only, minimum interval, stop first."""

from __future__ import annotations

import pytest

from bvs.guide.speech_policy import SpeechPolicy, SpeechState, next_message, state_of
from tests.guide.helpers import make_advice


def speak(advices, policy=None, fps=15.0):
    policy = policy or SpeechPolicy()
    state, out = SpeechState(), []
    for i, a in enumerate(advices):
        m, state = next_message(a, i / fps, state, policy)
        if m is not None:
            out.append((i / fps, m))
    return out


@pytest.mark.parametrize("advice,message", [
    (make_advice(10.0), "path clear"),
    (make_advice(1.0), "stop"),
    (make_advice(2.4), "obstacle ahead, 2 metres"),
    (make_advice(1.6), "obstacle ahead, 2 metres"),
    (make_advice(8.0, 30.0), "keep right"),
    (make_advice(8.0, -20.0), "keep left"),
    (make_advice(8.0, 10.0), "path clear"),
])
def test_messages(advice, message):
    assert next_message(advice, 0.0)[0] == message


def test_only_on_a_change_of_state():
    said = speak([make_advice(10.0)] * 100)
    assert said == [(0.0, "path clear")]


def test_no_message_repeats_within_the_minimum_interval():
    # a chattering input: clear / keep right every other frame, blocked now and then
    advices = []
    for i in range(300):
        if i % 37 == 5:
            advices.append(make_advice(1.0))
        else:
            advices.append(make_advice(8.0, 30.0 if i % 2 else 0.0))
    said = speak(advices)
    assert len(said) > 3
    last = {}
    for t, m in said:
        if m in last:
            assert t - last[m] >= 3.0, (m, last[m], t)
        last[m] = t
    for (t1, _), (t2, m2) in zip(said, said[1:]):
        assert m2 == "stop" or t2 - t1 >= 3.0


def test_stop_has_priority_over_the_interval():
    said = speak([make_advice(10.0)] * 3 + [make_advice(1.0)])
    assert said == [(0.0, "path clear"), (3 / 15, "stop")]


def test_held_back_change_is_spoken_after_the_interval():
    said = speak([make_advice(10.0)] * 5 + [make_advice(8.0, 30.0)] * 60)
    assert said == [(0.0, "path clear"), (45 / 15, "keep right")]


def test_early_alerts_are_not_given():
    # sparse feedback: an obstacle 5 m away is not announced (alert distance 3 m)
    assert state_of(make_advice(5.0)) == ("clear",)
    assert state_of(make_advice(5.0), SpeechPolicy(alert_distance=6.0)) == ("obstacle", 5)


def test_messages_in_german():
    policy = SpeechPolicy(language="de")
    said = speak([make_advice(10.0)] * 50 + [make_advice(2.2)] * 50 + [make_advice(1.0)], policy)
    assert [m for _, m in said] == ["Weg frei", "Hindernis in 2 Metern", "halt"]
