"""Parser data that is read only when it is used, so that building every subcommand's
parser (each ``bvs`` call does) imports no heavy package.

Some choices and help texts come from registries whose import is slow (the stereo
registry imports ELAS, hence numba; the evaluation imports OpenCV): :class:`Choices`
loads its values on the first membership test or iteration (argparse: when the option is
given, or when the usage is shown), :class:`Help` renders its text when the help is
shown (parsers that use it take ``formatter_class=HelpFormatter``). Both keep the
registry the one source of the values.

Examples
--------
>>> c = Choices(lambda: ("a", "b"))
>>> "a" in c, list(c)
(True, ['a', 'b'])
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator, Sequence

__all__ = ["Choices", "Help", "HelpFormatter"]


class Choices(Sequence[str]):
    """A ``choices=`` sequence computed by ``load()`` on first use (then kept).

    Give the argument a ``metavar``: argparse builds the default metavar from the
    choices when the argument is added, which would load them at once.
    """

    def __init__(self, load: Callable[[], Sequence[str]]) -> None:
        self._load = load
        self._values: tuple[str, ...] | None = None

    def _get(self) -> tuple[str, ...]:
        if self._values is None:
            self._values = tuple(self._load())
        return self._values

    def __getitem__(self, index):  # type: ignore[override]
        return self._get()[index]

    def __len__(self) -> int:
        return len(self._get())

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())

    def __contains__(self, value: object) -> bool:
        return value in self._get()

    def __repr__(self) -> str:
        return f"Choices({self._values!r})" if self._values is not None else "Choices(...)"


class Help(str):
    """A help text rendered by ``render()`` when shown (by :class:`HelpFormatter`).

    As a string it is ``stand_in``, a short version of the text, for code that only
    looks whether there is a help line. The rendered text is plain: a ``%`` in it is
    shown as is (argparse's ``%(default)s`` expansion does not apply to it).
    """

    render: Callable[[], str]

    def __new__(cls, stand_in: str, render: Callable[[], str]) -> Help:
        obj = super().__new__(cls, stand_in)
        obj.render = render
        return obj


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, rendering :class:`Help` texts when they are shown."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help
        if isinstance(text, Help):
            return text.render().replace("%", "%%")
        return text
