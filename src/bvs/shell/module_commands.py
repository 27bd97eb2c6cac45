"""Shell commands that a module declares itself.

A module class lists them in a ``commands`` mapping, command name to a one-line help::

    class Player(bvs.Module):
        commands = {"seek": "continue at SECONDS from the recording's start", ...}

        def seek(self, seconds: float) -> int: ...

Each command calls the method of the same name. The shell converts the words
after the command with the method's parameter annotations (``int``, ``float``,
``str``; a parameter with a default is optional) and prints ``ID: TEXT``: the
method's result when it is a string, else the module's ``command_status()``
when it has one, else the result. The methods run in the shell's thread, while
rounds may be running: they must be thread-safe (e.g. take effect from the next
round).
"""

from __future__ import annotations

import inspect
import typing
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ModuleCommand:
    """One command of a module: its name, help and the method's parameters."""

    name: str
    help: str
    params: tuple[inspect.Parameter, ...]
    types: tuple[Any, ...]

    @property
    def usage(self) -> str:
        """The arguments, e.g. ``SECONDS`` or ``[N]``."""
        words = []
        for p in self.params:
            word = p.name.upper()
            words.append(word if p.default is inspect.Parameter.empty else f"[{word}]")
        return " ".join(words)

    def convert(self, words: list[str]) -> list[Any]:
        """The method's arguments from the command's words.

        Raises
        ------
        ValueError
            Too few or too many words, or a word that is not of its parameter's type.
        """
        required = sum(p.default is inspect.Parameter.empty for p in self.params)
        if not required <= len(words) <= len(self.params):
            raise ValueError(f"{self.name} takes {self._count(required)}")
        values = []
        for word, p, tp in zip(words, self.params, self.types, strict=False):
            try:
                values.append(tp(word))
            except (TypeError, ValueError):
                kind = {int: "an integer", float: "a number"}.get(tp, getattr(tp, "__name__", tp))
                raise ValueError(f"{p.name.upper()} must be {kind}, not {word!r}") from None
        return values

    def _count(self, required: int) -> str:
        n = len(self.params)
        if n == 0:
            return "no arguments"
        plural = "s" * (n != 1)
        if required == n:
            return f"{n} argument{plural}"
        return f"at most {n} argument{plural}" if required == 0 else f"{required} to {n} arguments"


def declared_commands(module: object) -> dict[str, ModuleCommand]:
    """The commands a module (instance or class) declares in ``commands`` (see the module
    docstring)."""
    is_class = isinstance(module, type)
    found: dict[str, ModuleCommand] = {}
    for name, help_text in dict(getattr(module if is_class else type(module), "commands",
                                        None) or {}).items():
        method = getattr(module, name, None)
        if not callable(method):
            continue  # a declaration without a method is not offered
        try:
            hints = typing.get_type_hints(method)
        except Exception:  # unresolvable annotations: hand the words over as text
            hints = {}
        params = tuple(p for p in inspect.signature(method).parameters.values()
                       if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD))
        params = params[1:] if is_class else params  # the class's function takes self
        types = tuple(_plain(hints.get(p.name, str)) for p in params)
        found[name] = ModuleCommand(name, str(help_text), params, types)
    return found


def _plain(tp: Any) -> type:
    """A parameter's converter: its annotation when that is a plain type, else ``str``."""
    return tp if isinstance(tp, type) and tp is not bool else str


def reply(module: object, result: Any) -> str:
    """What a module command prints after ``ID:`` (see the module docstring)."""
    if isinstance(result, str):
        return result
    status = getattr(module, "command_status", None)
    if callable(status):
        return str(status())
    return "done" if result is None else str(result)
