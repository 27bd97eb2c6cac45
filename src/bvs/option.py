"""Module options declared as class attributes."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from .config import convert, resolve_path
from .declaration import Declaration
from .errors import ConfigError

if TYPE_CHECKING:
    from .config import Entry


class Option(Declaration):
    """Declare a module option: ``blockSize = Option(int, 32, "block edge in pixels", min=1)``.

    The option is read from the module's config section (case-insensitive key
    equal to the option name). Reading ``self.blockSize`` gives the current value.

    Parameters
    ----------
    type : type
        ``str``, ``int``, ``float``, ``bool`` or ``list[T]``.
    default : object
        Value when the config does not set the option.
    doc : str
        One line for ``bvs modules --describe``.
    name : str, optional
        Config key when it differs from the attribute name.
    choices : sequence, optional
        Allowed values; anything else is a config error.
    mutable : bool
        Whether ``set section.option=value`` may change it at runtime.
    min, max : number, optional
        Inclusive bounds of a number (of every element of a list), checked on every
        conversion: config, ``--set`` and the shell's ``set``.
    path : bool
        The value (a ``str`` or ``list[str]``) names files or folders: a relative
        path resolves against the folder of the config file it was written in
        (the working directory for ``--set`` and ``set``).

    Examples
    --------
    >>> limit = Option(int, 0, "values before SHUTDOWN", min=0)
    >>> limit.convert("5", "option limit")
    5
    >>> limit.convert("-5", "option limit")
    Traceback (most recent call last):
    ...
    bvs.errors.ConfigError: option limit: -5 is out of range (allowed: >= 0)
    """

    def __init__(self, type: Any = str, default: Any = None, doc: str = "",
                 name: str | None = None, choices: Any = None, mutable: bool = True, *,
                 min: float | None = None, max: float | None = None,
                 path: bool = False) -> None:
        self.type = type
        self.default = default
        self.doc = doc
        self.name = name
        self.choices = tuple(choices) if choices is not None else None
        self.mutable = mutable
        self.min = min
        self.max = max
        self.path = path
        self.attr: str | None = None
        if min is not None and max is not None and min > max:
            raise ValueError(f"Option: min {min} is above max {max}")
        if default is not None and (min is not None or max is not None):
            self._check_range(default, "default")  # a declaration mistake, caught at import

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        # Instances hold the value in their __dict__, which shadows this
        # non-data descriptor; so this runs for class access, or for an option
        # added to a class by hot swap after the instance was made.
        if instance is None:
            return self
        return self.default

    def convert(self, value: Any, what: str, base_dir: str | list[str] | None = None) -> Any:
        """Convert a raw (config text or Python) value; check the choices and the range.

        ``base_dir`` (one folder, or one per list element) resolves relative paths of
        a ``path`` option; None leaves them relative to the working directory.
        """
        result = convert(value, self.type, what)
        if self.choices is not None and result not in self.choices:
            raise ConfigError(f"{what}: {result!r} is not one of {list(self.choices)}")
        self._check_range(result, what)
        if self.path and base_dir is not None:
            result = self._resolve(result, base_dir)
        return result

    def from_entry(self, entry: Entry, what: str) -> Any:
        """Convert a config :class:`~bvs.config.Entry`, resolving paths where it was written."""
        bases = [o.base_dir for o in entry.element_origins()]
        return self.convert(entry.value, what, bases if isinstance(entry.value, list)
                            else bases[0])

    def range_text(self) -> str:
        """The declared range, e.g. ``">= 0"`` or ``"1 .. 64"`` (``""`` when unbounded)."""
        if self.min is not None and self.max is not None:
            return f"{self.min} .. {self.max}"
        if self.min is not None:
            return f">= {self.min}"
        if self.max is not None:
            return f"<= {self.max}"
        return ""

    def _check_range(self, value: Any, what: str) -> None:
        if self.min is None and self.max is None:
            return
        for v in value if isinstance(value, list | tuple) else [value]:
            if isinstance(v, bool) or not isinstance(v, int | float):
                continue
            if math.isnan(v) or (self.min is not None and v < self.min) or (
                    self.max is not None and v > self.max):
                raise ConfigError(f"{what}: {v!r} is out of range (allowed: "
                                  f"{self.range_text()})")

    def _resolve(self, value: Any, base_dir: str | list[str]) -> Any:
        if isinstance(value, list):
            bases = base_dir if isinstance(base_dir, list) else [base_dir] * len(value)
            if len(bases) != len(value):  # e.g. one text value split into a list
                bases = [bases[-1] if bases else ""] * len(value)
            return [resolve_path(v, b) if isinstance(v, str) else v
                    for v, b in zip(value, bases, strict=True)]
        if isinstance(value, str):
            return resolve_path(value, base_dir[-1] if isinstance(base_dir, list) else base_dir)
        return value

    def type_name(self) -> str:
        return getattr(self.type, "__name__", None) or str(self.type)

    def __repr__(self) -> str:
        return f"Option({self.type_name()}, {self.default!r}, name={self.name!r})"
