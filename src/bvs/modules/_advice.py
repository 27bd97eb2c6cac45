"""What the feedback modules (Sonify, Speech, Haptic) share: the advice input, the lazy
setup and the live-audio check. Not a module library itself (the loader skips ``_`` files)."""

from __future__ import annotations

import bvs
from bvs.guide import Advice
from bvs.guide import audio as guide_audio


class AdviceModule(bvs.Module):
    """Base of a module that turns each :class:`bvs.guide.Advice` into feedback.

    A subclass implements :meth:`advise`; :meth:`execute` receives the advice (``NOINPUT``
    without one) and runs :meth:`setup` first when the framework has not (a module fed
    directly). A subclass's ``setup`` calls ``super().setup()`` first.
    """

    inAdvice = bvs.Input(Advice, doc="bvs.guide.Advice (Guide.outAdvice)")

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._setup_done = False

    def setup(self) -> None:
        self._setup_done = True

    def execute(self):
        if not self._setup_done:
            self.setup()
        advice = self.inAdvice.receive()
        if advice is None:
            return bvs.Status.NOINPUT
        return self.advise(advice)

    def advise(self, advice: Advice) -> bvs.Status | None:
        """Turn this round's advice into feedback; the return value is the round's status."""
        raise NotImplementedError(f"module {self.id!r} ({type(self).__name__}) has no advise()")

    def live_audio(self) -> bool:
        """Whether sound can be played live; when not, says why in one warning."""
        ok, why = guide_audio.live_output_available()
        if not ok:
            self.log.warning("module %s: %s", self.id, why)
        return ok
