"""A barrier whose number of parties can change between rounds (thesis 3.3.2)."""

from __future__ import annotations

import threading
from collections.abc import Callable


class BarrierAborted(RuntimeError):
    """Raised in waiting threads when the barrier is aborted (system shutdown)."""


class DynamicBarrier:
    """Rendezvous of ``parties`` threads; the last to arrive runs ``action``.

    ``action`` runs while every other party is blocked, so it may safely
    change shared state, including :attr:`parties` for the next generation.
    Changing ``parties`` from outside is allowed only while no thread waits.

    Examples
    --------
    >>> b = DynamicBarrier(1, action=lambda: print("round closed"))
    >>> b.wait()
    round closed
    """

    def __init__(self, parties: int, action: Callable[[], None] | None = None) -> None:
        self._cond = threading.Condition(threading.Lock())
        self.parties = parties
        self.action = action
        self._count = 0
        self._generation = 0
        self._aborted = False

    def wait(self) -> None:
        with self._cond:
            if self._aborted:
                raise BarrierAborted
            gen = self._generation
            self._count += 1
            if self._count >= self.parties:
                try:
                    if self.action is not None:
                        self.action()
                finally:
                    self._count = 0
                    self._generation += 1
                    self._cond.notify_all()
                return
            while gen == self._generation and not self._aborted:
                self._cond.wait()
            if gen == self._generation:
                raise BarrierAborted

    def abort(self) -> None:
        """Release every waiting thread with :class:`BarrierAborted`."""
        with self._cond:
            self._aborted = True
            self._cond.notify_all()

    def reset(self) -> None:
        with self._cond:
            self._aborted = False
            self._count = 0
