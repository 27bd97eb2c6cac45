"""Offline speech with espeak-ng (``espeak-ng -w FILE.wav``), installed by ``make speech``.

When espeak-ng is missing, :func:`speech_unavailable` says so in one line and
:func:`synthesize` raises :class:`SpeechUnavailable` with that line (never a traceback
of a failed subprocess).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..errors import BVSError
from .audio import read_wav

__all__ = ["ENGINE", "SpeechUnavailable", "speech_unavailable", "synthesize", "synthesize_array",
           "unknown_voice"]

ENGINE = "espeak-ng"


class SpeechUnavailable(BVSError):
    """The speech engine is not installed."""


def speech_unavailable() -> str | None:
    """None when espeak-ng can be run, else a one-line reason with the fix."""
    if shutil.which(ENGINE) is None:
        return (f"{ENGINE} not found: speech cues are off (install it with `make speech` or "
                f"`apt-get install {ENGINE}`)")
    return None


def _listed(arg: str) -> set[str]:
    """Names ``espeak-ng --voices[=variant]`` lists: languages, voice names, file names."""
    try:
        r = subprocess.run([ENGINE, arg], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return set()
    names = set()
    for line in r.stdout.splitlines()[1:]:
        cols = line.split()
        if len(cols) >= 5:
            names.update({cols[1].lower(), cols[3].lower(), cols[4].split("/")[-1].lower()})
            names.update(c.strip("()").lower() for c in cols[5::2])   # "(en 2)" -> en
    return names


def unknown_voice(voice: str) -> str | None:
    """None when espeak-ng knows ``voice`` (``language[+variant]``), else a one-line reason.

    espeak-ng itself falls back to its default voice without a word, so a typo in the
    config would go unnoticed; the Speech module checks at setup.
    """
    language, _, variant = voice.partition("+")
    if language.lower() not in _listed("--voices"):
        return f"{ENGINE} has no voice {language!r} (see `{ENGINE} --voices`)"
    if variant and variant.lower() not in _listed("--voices=variant"):
        return f"{ENGINE} has no voice variant {variant!r} (see `{ENGINE} --voices=variant`)"
    return None


def synthesize(text: str, path: str | os.PathLike, *, voice: str = "en", rate: int = 160,
               pitch: int = 50) -> Path:
    """Speak ``text`` into the WAV file ``path`` (mono 16-bit, 22050 Hz).

    Parameters
    ----------
    voice : str
        espeak-ng voice or language (``en``, ``en-gb``, ``de``, ...).
    rate : int
        Words per minute (80..450).
    pitch : int
        0..99.

    Raises
    ------
    SpeechUnavailable
        When espeak-ng is not installed.
    BVSError
        When espeak-ng fails (the message holds its first line of error output).
    """
    reason = speech_unavailable()
    if reason:
        raise SpeechUnavailable(reason)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cmd = [ENGINE, "-w", str(path), "-v", str(voice), "-s", str(int(rate)), "-p",
           str(int(pitch)), "--", text]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise BVSError(f"{ENGINE}: cannot run ({e})") from None
    err = (r.stderr or "").strip().splitlines()
    if r.returncode != 0 or not path.is_file():
        raise BVSError(f"{ENGINE} failed for voice {voice!r}: "
                       f"{err[0] if err else 'exit status ' + str(r.returncode)}")
    return path


def synthesize_array(text: str, **kwargs) -> tuple[np.ndarray, int]:
    """Speak ``text`` into an array: ``(mono float32 audio, sample_rate)``."""
    with tempfile.TemporaryDirectory(prefix="bvs-speech-") as tmp:
        p = synthesize(text, Path(tmp) / "speech.wav", **kwargs)
        return read_wav(p)
