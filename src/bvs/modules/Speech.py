"""Speech: short spoken messages from the advice, offline with espeak-ng (issue 12).

A thin adapter over :func:`bvs.guide.speech_policy.next_message` (which message, when)
and :mod:`bvs.guide.speech` (espeak-ng)::

    speech(Speech).inAdvice(guide.outAdvice)

Messages ("stop", "obstacle ahead, 2 metres", "path clear", "keep left", "keep right")
are spoken only on a change of state, at most one every ``minInterval`` seconds, "stop"
at once; a new message cuts the one still being spoken. Time is the frame time
``round / frameRate``, so a run gives the same WAV every time. ``wavFile`` receives the
whole session (the messages at their frame times) when the system stops;
``messageDirectory`` one WAV per message spoken. ``play`` speaks
live when sounddevice and an audio device exist (else a one-line note, and WAV only).
Without espeak-ng the module says so in one line and goes on without sound (the
messages still go to ``outMessage`` and the log), unless ``required`` is on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import bvs
from bvs.errors import BVSError
from bvs.guide import Advice, speech
from bvs.guide import audio as guide_audio
from bvs.guide.speech_policy import SpeechPolicy, SpeechState, next_message
from bvs.modules._advice import AdviceModule

SPEECH_RATE = 22050     # espeak-ng's output rate; the session WAV uses it


class Speech(AdviceModule):
    """Spoken guidance messages (espeak-ng, offline)."""

    outMessage = bvs.Output(str, doc="the message spoken this round (only when one is)")

    language = bvs.Option(str, "en", "espeak-ng language/voice (en, en-gb, de, ...); the "
                          "messages are in English or German (de)", mutable=False)
    voice = bvs.Option(str, "", "espeak-ng voice variant (e.g. f3, m2; empty: default)",
                       mutable=False)
    rate = bvs.Option(int, 170, "words per minute", min=80, max=450, mutable=False)
    minInterval = bvs.Option(float, 3.0, "seconds between two messages (stop excepted)",
                             min=0.0)
    alertDistance = bvs.Option(float, 3.0, "announce obstacles nearer than this (m)", min=0.0)
    keepSideDegrees = bvs.Option(float, 15.0, "say keep left/right from this heading (deg)",
                                 min=0.0)
    frameRate = bvs.Option(float, 15.0, "frames per second: the clock of the messages",
                           min=0.1)
    wavFile = bvs.Option(str, "", "WAV file of the whole session, written at the end",
                         mutable=False, path=True)
    messageDirectory = bvs.Option(str, "", "folder for one WAV per message spoken",
                                  mutable=False, path=True)
    play = bvs.Option(bool, False, "speak live (needs sounddevice and an audio device)",
                      mutable=False)
    required = bvs.Option(bool, False, "fail at setup when espeak-ng is missing",
                          mutable=False)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.state = SpeechState()
        self.frame = 0
        self.spoken: list[tuple[float, str]] = []
        self.track = np.zeros(0, np.float32)
        self.available = False
        self.live = False
        self._clips: dict[str, np.ndarray] = {}

    def setup(self) -> None:
        super().setup()
        reason = speech.speech_unavailable()
        if reason is None:
            reason = speech.unknown_voice(self.espeak_voice)
        self.available = reason is None
        if reason:
            if self.required:
                raise BVSError(f"module {self.id!r} (Speech): {reason}")
            self.log.warning("module %s: %s", self.id, reason)
        if self.play:
            self.live = self.live_audio()

    @property
    def espeak_voice(self) -> str:
        """The espeak-ng voice: ``language`` or ``language+voice``."""
        return self.language + (f"+{self.voice}" if self.voice else "")

    @property
    def policy(self) -> SpeechPolicy:
        return SpeechPolicy(self.minInterval, self.alertDistance, self.keepSideDegrees,
                            self.language)

    def clip(self, message: str) -> np.ndarray:
        """The spoken message at ``SPEECH_RATE`` (cached per text)."""
        if message not in self._clips:
            audio, sr = speech.synthesize_array(message, voice=self.espeak_voice,
                                                rate=self.rate)
            self._clips[message] = guide_audio.resample(audio, sr, SPEECH_RATE)
        return self._clips[message]

    def advise(self, advice: Advice):
        now = self.frame / self.frameRate
        self.frame += 1
        message, self.state = next_message(advice, now, self.state, self.policy)
        if message is None:
            return bvs.Status.OK
        self.spoken.append((now, message))
        self.log.info("say %r at %.2f s", message, now)
        self.outMessage.send(message)
        if self.available:
            clip = self.clip(message)
            start = int(round(now * SPEECH_RATE))
            self.track[start:] = 0.0          # a new message cuts the one still being spoken
            self.track = guide_audio.mix_into(self.track, clip, start)
            if self.messageDirectory:
                name = f"speech_{len(self.spoken):04d}_{message.split(',')[0].replace(' ', '_')}"
                guide_audio.write_wav(Path(self.messageDirectory) / f"{name}.wav", clip,
                                      SPEECH_RATE)
            if self.live:
                guide_audio.play(clip, SPEECH_RATE)
        return bvs.Status.OK

    def teardown(self) -> None:
        if self.wavFile:
            end = int(round(self.frame / self.frameRate * SPEECH_RATE))
            track = self.track
            if len(track) < end:
                track = guide_audio.mix_into(track, np.zeros(end - len(track), np.float32),
                                             len(track))
            guide_audio.write_wav(self.wavFile, track, SPEECH_RATE)
            self.log.info("speech of %d messages written to %s", len(self.spoken), self.wavFile)
