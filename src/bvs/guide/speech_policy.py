"""Which short message to speak, and when: a pure function of the advice and a small state.

Design brief (docs/guidance.md): blind users prefer sparse feedback and dislike early
alerts, so a message is spoken only when the *state* changes, at most one every
``min_interval_s`` seconds, and obstacles are announced only within ``alert_distance``.
"stop" has priority: it is spoken at once, whatever the interval.

States and messages (first match wins):

============ ==================================== ==========================================
state        condition                            message
============ ==================================== ==========================================
stop         ``advice.blocked``                   "stop"
obstacle     free distance < ``alert_distance``   "obstacle ahead, N metres" (N rounded, >= 1)
keep right   heading >= ``keep_side_deg``         "keep right"
keep left    heading <= -``keep_side_deg``        "keep left"
clear        otherwise                            "path clear"
============ ==================================== ==========================================

A state change inside the interval is held back and spoken when the interval has passed,
if the state still holds then; a message never repeats within ``min_interval_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

from .advice import Advice

__all__ = ["MESSAGES", "SpeechPolicy", "SpeechState", "message_for", "next_message",
           "state_of"]


@dataclass(frozen=True)
class SpeechPolicy:
    """Parameters of the speech cues (seconds, metres, degrees)."""

    min_interval_s: float = 3.0
    alert_distance: float = 3.0
    keep_side_deg: float = 15.0
    language: str = "en"


@dataclass(frozen=True)
class SpeechState:
    """What was last spoken: the state key, the message and when (seconds)."""

    key: tuple = ()
    message: str = ""
    time_s: float = float("-inf")


def state_of(advice: Advice, policy: SpeechPolicy = SpeechPolicy()) -> tuple:
    """The state key of an advice (see the table in the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> from bvs.guide import Advice
    >>> a = Advice(2.2, 0.0, False, (), None, "fit", np.zeros(1), np.zeros(1))
    >>> state_of(a)
    ('obstacle', 2)
    """
    if advice.blocked:
        return ("stop",)
    if advice.free_distance_m < policy.alert_distance:
        return ("obstacle", max(1, int(round(advice.free_distance_m))))
    if advice.heading_deg >= policy.keep_side_deg:
        return ("keep right",)
    if advice.heading_deg <= -policy.keep_side_deg:
        return ("keep left",)
    return ("clear",)


#: The messages per language (the part of an espeak-ng voice name before "-"); others: en.
MESSAGES = {
    "en": {"stop": "stop", "clear": "path clear", "keep left": "keep left",
           "keep right": "keep right", "obstacle": ("obstacle ahead, {n} metres",
                                                    "obstacle ahead, 1 metre")},
    "de": {"stop": "halt", "clear": "Weg frei", "keep left": "links halten",
           "keep right": "rechts halten", "obstacle": ("Hindernis in {n} Metern",
                                                       "Hindernis in einem Meter")},
}


def message_for(key: tuple, language: str = "en") -> str:
    """The words of a state key in ``language`` (``en``, ``de``; others fall back to en).

    Examples
    --------
    >>> message_for(("obstacle", 2)), message_for(("obstacle", 1)), message_for(("stop",))
    ('obstacle ahead, 2 metres', 'obstacle ahead, 1 metre', 'stop')
    >>> message_for(("obstacle", 3), "de-DE"), message_for(("clear",), "fr")
    ('Hindernis in 3 Metern', 'path clear')
    """
    words = MESSAGES.get(language.split("-")[0].split("+")[0].lower(), MESSAGES["en"])
    if key[0] == "obstacle":
        many, one = words["obstacle"]
        return one if key[1] == 1 else many.format(n=key[1])
    return words[key[0]]


def next_message(advice: Advice, now_s: float, state: SpeechState = SpeechState(),
                 policy: SpeechPolicy = SpeechPolicy()) -> tuple[str | None, SpeechState]:
    """The message to speak now (or None) and the new state.

    Parameters
    ----------
    advice : Advice
        This frame's advice.
    now_s : float
        The time of the frame in seconds (monotonic).
    state : SpeechState
        What :func:`next_message` returned last time (``SpeechState()`` at the start).
    policy : SpeechPolicy

    Examples
    --------
    >>> import numpy as np
    >>> from bvs.guide import Advice
    >>> def adv(free, blocked=False):
    ...     return Advice(free, 0.0, blocked, (), None, "fit", np.zeros(1), np.zeros(1))
    >>> m, s = next_message(adv(10.0), 0.0)
    >>> m
    'path clear'
    >>> next_message(adv(10.0), 0.5, s)[0] is None        # no change of state
    True
    >>> next_message(adv(1.0, True), 0.5, s)[0]            # stop has priority
    'stop'
    """
    key = state_of(advice, policy)
    if key == state.key:
        return None, state
    message = message_for(key, policy.language)
    since = now_s - state.time_s
    if key[0] != "stop" and since < policy.min_interval_s:
        return None, state          # held back: spoken later if the state still holds
    if message == state.message and since < policy.min_interval_s:
        return None, state
    return message, SpeechState(key, message, now_s)
