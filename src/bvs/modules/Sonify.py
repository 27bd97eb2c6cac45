"""Sonify: spatialised sound from the advice (issue 12).

A thin adapter over :func:`bvs.guide.sonify.render`::

    sonify(Sonify).inAdvice(guide.outAdvice)

Each advice becomes ``1 / frameRate`` seconds of stereo sound: the pan (or, with
``spatial = binaural``, an interaural time and level difference) follows the heading,
the pulse rate (``distanceCue = pulse``) or the pitch (``pitch``) the free
distance, and a distinct alarm plays while blocked. The sound goes to ``wavFile``
(written as it comes) and, with ``play``, to the audio device when one exists.
"""

from __future__ import annotations

import numpy as np

import bvs
from bvs.guide import Advice
from bvs.guide import audio as guide_audio
from bvs.guide.sonify import DISTANCE_CUES, SPATIAL, SonifyMapping, SonifyPhase, render
from bvs.modules._advice import AdviceModule


class Sonify(AdviceModule):
    """Stereo sonification of the free path (pan = heading, pulses/pitch = distance)."""

    outAudio = bvs.Output(np.ndarray, doc="this frame's sound, float32 (n, 2) in [-1, 1]")

    distanceCue = bvs.Option(str, "pulse", "free distance as pulse rate or pitch",
                             choices=DISTANCE_CUES)
    spatial = bvs.Option(str, "pan", "direction as stereo pan, or binaural (ITD + ILD "
                         "for headphones; not a measured HRTF)", choices=SPATIAL)
    maxHeadingDegrees = bvs.Option(float, 45.0, "heading panned fully to one side (deg)",
                                   min=1.0)
    toneHz = bvs.Option(float, 660.0, "tone of the pulses (Hz)", min=20.0)
    pulseNearHz = bvs.Option(float, 8.0, "pulses per second at the stop distance", min=0.1)
    pulseFarHz = bvs.Option(float, 1.0, "pulses per second at maxRange", min=0.1)
    pitchNearHz = bvs.Option(float, 1200.0, "pitch at the stop distance (Hz)", min=20.0)
    pitchFarHz = bvs.Option(float, 300.0, "pitch at maxRange (Hz)", min=20.0)
    volume = bvs.Option(float, 0.5, "guidance tone volume (0..1)", min=0.0, max=1.0)
    stopVolume = bvs.Option(float, 0.8, "stop alarm volume (0..1)", min=0.0, max=1.0)
    sampleRate = bvs.Option(int, 44100, "audio sample rate (Hz)", min=8000, mutable=False)
    frameRate = bvs.Option(float, 15.0, "frames per second: sound per advice = 1/frameRate",
                           min=0.1, mutable=False)
    wavFile = bvs.Option(str, "", "WAV file the sound is written to", mutable=False,
                         path=True)
    play = bvs.Option(bool, False, "play live (needs sounddevice and an audio device)",
                      mutable=False)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.phase = SonifyPhase()
        self.samples = 0
        self.frames = 0
        self.writer: guide_audio.WavWriter | None = None
        self.stream = None

    @property
    def mapping(self) -> SonifyMapping:
        return SonifyMapping(self.distanceCue, self.maxHeadingDegrees, self.toneHz,
                             self.pulseNearHz, self.pulseFarHz, pitch_near_hz=self.pitchNearHz,
                             pitch_far_hz=self.pitchFarHz, volume=self.volume,
                             stop_volume=self.stopVolume, spatial=self.spatial)

    def setup(self) -> None:
        super().setup()
        if self.wavFile:
            self.writer = guide_audio.WavWriter(self.wavFile, self.sampleRate, 2)
        if self.play and self.live_audio():
            import sounddevice as sd  # noqa: PLC0415 - optional

            self.stream = sd.OutputStream(self.sampleRate, channels=2, dtype="float32")
            self.stream.start()

    def advise(self, advice: Advice):
        self.frames += 1
        end = int(round(self.frames * self.sampleRate / self.frameRate))
        audio, self.phase = render(advice, end - self.samples, self.sampleRate, self.mapping,
                                   self.phase)
        self.samples = end
        if self.writer is not None:
            self.writer.write(audio)
        if self.stream is not None:
            self.stream.write(audio)
        self.outAudio.send(audio)
        return bvs.Status.OK

    def teardown(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.log.info("sonification written to %s", self.wavFile)
            self.writer = None
        if self.stream is not None:
            self.stream.stop()
            self.stream.close()
            self.stream = None
