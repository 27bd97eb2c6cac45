""""Did you mean ...?" hints for unknown names (libraries, module ids, connectors,
options, config keys and sections)."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def closest(name: str, candidates: Iterable[str]) -> str | None:
    """The candidate most like ``name`` (case-insensitive), or None when none is close.

    Examples
    --------
    >>> closest("module", ["modules", "modulePath", "logFile"])
    'modules'
    >>> closest("xyz", ["modules"]) is None
    True
    """
    names = list(dict.fromkeys(candidates))
    by_lower: dict[str, str] = {}
    for c in names:
        by_lower.setdefault(c.lower(), c)
    match = difflib.get_close_matches(name.lower(), list(by_lower), n=1, cutoff=0.6)
    return by_lower[match[0]] if match else None


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or ``""`` when none is close.

    Meant to be appended to an error or warning message.

    Examples
    --------
    >>> "unknown library 'Printr'" + did_you_mean("Printr", ["Printer", "Counter"])
    "unknown library 'Printr'; did you mean 'Printer'?"
    >>> did_you_mean("zzz", ["Printer"])
    ''
    """
    match = closest(name, candidates)
    return f"; did you mean {match!r}?" if match is not None and match != name else ""
