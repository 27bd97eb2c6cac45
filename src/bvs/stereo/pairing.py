"""Pairing the two inputs of a stereo module."""

from __future__ import annotations

from typing import Any


def receive_pair(left_input: Any, right_input: Any) -> tuple[Any, Any] | None:
    """The newest stereo pair from two input ports, or None when there is nothing new.

    A pair is new when either side is; the other side is then its latest value
    (``peek``), so a pair whose images arrive in different rounds still matches.
    None also when one side has never sent anything.
    """
    left, right = left_input.receive(), right_input.receive()
    if left is None and right is None:
        return None
    left = left if left is not None else left_input.peek()
    right = right if right is not None else right_input.peek()
    if left is None or right is None:
        return None
    return left, right
