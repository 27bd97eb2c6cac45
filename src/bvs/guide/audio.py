"""Audio in and out: WAV files with the standard ``wave`` module, optional live playback.

Audio arrays are float32 in ``[-1, 1]``, shape ``(n,)`` (mono) or ``(n, 2)`` (left, right).
Live playback uses ``sounddevice`` when it is installed and an output device exists; it is
imported lazily and is not a dependency of BVS.
"""

from __future__ import annotations

import os
import wave
from pathlib import Path

import numpy as np

from ..errors import BVSError

__all__ = ["WavWriter", "live_output_available", "mix_into", "mix_wavs", "play", "read_wav",
           "resample", "write_wav"]


def _to_int16(audio: np.ndarray) -> bytes:
    a = np.clip(np.asarray(audio, np.float32), -1.0, 1.0)
    return (np.round(a * 32767.0)).astype("<i2").tobytes()


def write_wav(path: str | os.PathLike, audio: np.ndarray, sample_rate: int) -> Path:
    """Write a mono ``(n,)`` or stereo ``(n, 2)`` float array as 16-bit PCM WAV.

    Examples
    --------
    >>> import tempfile
    >>> p = write_wav(tempfile.mkdtemp() + "/a.wav", np.zeros((100, 2)), 8000)
    >>> read_wav(p)[0].shape, read_wav(p)[1]
    ((100, 2), 8000)
    """
    path = Path(path)
    audio = np.asarray(audio)
    channels = 1 if audio.ndim == 1 else audio.shape[1]
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with wave.open(str(path), "wb") as w:
            w.setnchannels(channels)
            w.setsampwidth(2)
            w.setframerate(int(sample_rate))
            w.writeframes(_to_int16(audio))
    except OSError as e:
        raise BVSError(f"{path}: cannot write WAV file ({e.strerror or e})") from None
    return path


def read_wav(path: str | os.PathLike) -> tuple[np.ndarray, int]:
    """Read a 16-bit PCM WAV file: ``(audio, sample_rate)``, float32 in ``[-1, 1]``."""
    try:
        with wave.open(str(path), "rb") as w:
            if w.getsampwidth() != 2:
                raise BVSError(f"{path}: only 16-bit PCM WAV files are read")
            n, ch, rate = w.getnframes(), w.getnchannels(), w.getframerate()
            data = np.frombuffer(w.readframes(n), "<i2").astype(np.float32) / 32767.0
    except (OSError, EOFError, wave.Error) as e:
        raise BVSError(f"{path}: cannot read WAV file ({e})") from None
    return (data if ch == 1 else data.reshape(-1, ch)), rate


class WavWriter:
    """A WAV file written chunk by chunk (a running Sonify module), closed by :meth:`close`."""

    def __init__(self, path: str | os.PathLike, sample_rate: int, channels: int = 2) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._w = wave.open(str(self.path), "wb")
        except OSError as e:
            raise BVSError(f"{self.path}: cannot write WAV file ({e.strerror or e})") from None
        self._w.setnchannels(channels)
        self._w.setsampwidth(2)
        self._w.setframerate(int(sample_rate))
        self.frames = 0

    def write(self, audio: np.ndarray) -> None:
        self._w.writeframes(_to_int16(audio))
        self.frames += len(audio)

    def close(self) -> None:
        if self._w is not None:
            self._w.close()
            self._w = None


def resample(audio: np.ndarray, rate_in: int, rate_out: int) -> np.ndarray:
    """Linear resampling (speech from espeak-ng at 22050 Hz into a 44100 Hz mix)."""
    if rate_in == rate_out or len(audio) == 0:
        return np.asarray(audio, np.float32)
    n = int(round(len(audio) * rate_out / rate_in))
    x = np.arange(n) * (rate_in / rate_out)
    src = np.arange(len(audio))
    if audio.ndim == 1:
        return np.interp(x, src, audio).astype(np.float32)
    return np.stack([np.interp(x, src, audio[:, c]) for c in range(audio.shape[1])],
                    1).astype(np.float32)


def mix_into(track: np.ndarray, clip: np.ndarray, start: int) -> np.ndarray:
    """Add ``clip`` into ``track`` from sample ``start``, growing the track when needed."""
    end = start + len(clip)
    if end > len(track):
        grown = np.zeros((end,) + track.shape[1:], np.float32)
        grown[:len(track)] = track
        track = grown
    if clip.ndim == 1 and track.ndim == 2:
        clip = clip[:, None]
    track[start:end] += clip
    return track


def mix_wavs(paths, out: str | os.PathLike, sample_rate: int = 44100,
             gains=None) -> Path:
    """Mix WAV files (e.g. the speech and the sonification of one session) into one stereo
    WAV at ``sample_rate``: mono files go to both ears, the result is as long as the
    longest input and is scaled down only if it would clip.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> a = write_wav(d + "/a.wav", np.full(8000, 0.5), 8000)
    >>> b = write_wav(d + "/b.wav", np.full((4000, 2), 0.25), 16000)
    >>> m, rate = read_wav(mix_wavs([a, b], d + "/m.wav", 16000))
    >>> m.shape, rate, round(float(m[0, 0]), 2), round(float(m[-1, 1]), 2)
    ((16000, 2), 16000, 0.75, 0.5)
    """
    gains = [1.0] * len(paths) if gains is None else list(gains)
    track = np.zeros((0, 2), np.float32)
    for path, gain in zip(paths, gains):
        audio, rate = read_wav(path)
        if audio.ndim == 1:
            audio = np.stack([audio, audio], 1)
        track = mix_into(track, gain * resample(audio[:, :2], rate, sample_rate), 0)
    peak = float(np.abs(track).max()) if len(track) else 0.0
    if peak > 1.0:
        track /= peak
    return write_wav(out, track, sample_rate)


def live_output_available() -> tuple[bool, str]:
    """Whether live playback can work here: ``(ok, reason)`` (sounddevice and a device)."""
    try:
        import sounddevice as sd  # noqa: PLC0415 - optional, imported lazily
    except (ImportError, OSError) as e:
        return False, f"sounddevice not available ({e.__class__.__name__}); writing WAV only"
    try:
        sd.query_devices(kind="output")
    except Exception as e:  # noqa: BLE001 - PortAudio raises its own error types
        return False, f"no audio output device ({e}); writing WAV only"
    return True, "live audio output"


def play(audio: np.ndarray, sample_rate: int) -> None:
    """Start playing ``audio`` on the default output device (non-blocking)."""
    import sounddevice as sd  # noqa: PLC0415 - optional
    sd.play(np.asarray(audio, np.float32), int(sample_rate), blocking=False)
