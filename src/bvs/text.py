"""Small helpers for the messages the tools print."""

from __future__ import annotations


def plural(n: int, word: str, many: str | None = None) -> str:
    """``n`` and ``word`` in the number that ``n`` asks for.

    Examples
    --------
    >>> plural(1, "video"), plural(3, "video"), plural(0, "frame")
    ('1 video', '3 videos', '0 frames')
    >>> plural(2, "match", "matches")
    '2 matches'
    """
    return f"{n} {word if n == 1 else (many or word + 's')}"
