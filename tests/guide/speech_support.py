"""Skip speech tests without espeak-ng, or fail when BVS_REQUIRE_SPEECH=1 (CI)."""

from __future__ import annotations

import os

import pytest

from bvs.guide.speech import speech_unavailable


def require_speech() -> None:
    why = speech_unavailable()
    if why is None:
        return
    if os.environ.get("BVS_REQUIRE_SPEECH") == "1":
        pytest.fail(why + " (required by BVS_REQUIRE_SPEECH=1)")
    pytest.skip(why)
