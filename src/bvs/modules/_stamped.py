"""The last few values of an input by capture stamp, for pairing inputs of one frame.

In a pipeline across pools the inputs of one frame arrive in different rounds: the
image before its disparity, the disparity before the ground mask computed from it. A
module keeps the early ones here and takes them when the late one arrives with the same
capture stamp (``Input.stamp``).
"""

from __future__ import annotations

from typing import Any

#: values kept: an input may lead the other by this many values
KEPT = 8


class StampedValues:
    """The last ``size`` values by capture stamp, in arrival order.

    Examples
    --------
    >>> b = StampedValues(size=2)
    >>> b.add(10, "a"); b.add(20, "b"); b.add(30, "c")
    >>> b.take(10) is None, b.take(20), b.take(25), sorted(b.values)
    (True, 'b', None, [20, 30])
    >>> b.take(30), sorted(b.values)
    ('c', [30])
    """

    def __init__(self, size: int = KEPT) -> None:
        self.size = size
        self.values: dict[int, Any] = {}   # insertion (= arrival) order

    def add(self, stamp: int, value: Any) -> None:
        """Keep ``value`` under ``stamp``; the oldest goes beyond ``size``."""
        self.values.pop(stamp, None)
        self.values[stamp] = value
        while len(self.values) > self.size:
            del self.values[next(iter(self.values))]

    def take(self, stamp: int | None) -> Any:
        """The value of ``stamp`` (None when there is none); the values that arrived
        before it are dropped, since their frames are past."""
        value = None if stamp is None else self.values.get(stamp)
        if value is not None:
            for old in list(self.values):
                if old == stamp:
                    break
                del self.values[old]
        return value

    def clear(self) -> None:
        """Forget every value."""
        self.values.clear()
