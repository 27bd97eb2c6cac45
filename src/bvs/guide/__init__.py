"""Guidance for the user: free path and obstacles in metres, and the cues that carry them.

* :func:`advise` (the core): disparity + accessible section + :class:`Camera` -> :class:`Advice`;
* cue policies and encoders, pure functions: :mod:`.speech_policy` (which message when),
  :mod:`.sonify` (stereo sound), :mod:`.haptic` (vibration belt protocol);
* outputs: :mod:`.audio` (WAV files, optional live playback), :mod:`.speech` (espeak-ng),
  :mod:`.transport` (UDP, serial), :mod:`.draw` (the advice drawn on a frame).

See docs/guidance.md for the definitions, the user-study rationale and the protocol.
"""

from .advice import Advice, Plane, advise, fit_ground_plane, ground_point_to_image
from .camera import Camera

__all__ = ["Advice", "Camera", "Plane", "advise", "fit_ground_plane", "ground_point_to_image"]
