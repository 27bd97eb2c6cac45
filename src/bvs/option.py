"""Module options declared as class attributes."""

from __future__ import annotations

from typing import Any

from .config import convert
from .declaration import Declaration


class Option(Declaration):
    """Declare a module option: ``blockSize = Option(int, 32, "block edge in pixels")``.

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
    """

    def __init__(self, type: Any = str, default: Any = None, doc: str = "",
                 name: str | None = None, choices: Any = None, mutable: bool = True) -> None:
        self.type = type
        self.default = default
        self.doc = doc
        self.name = name
        self.choices = tuple(choices) if choices is not None else None
        self.mutable = mutable
        self.attr: str | None = None

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        # Instances hold the value in their __dict__, which shadows this
        # non-data descriptor; so this runs for class access, or for an option
        # added to a class by hot swap after the instance was made.
        if instance is None:
            return self
        return self.default

    def convert(self, value: Any, what: str) -> Any:
        """Convert a raw (config text or Python) value and check the choices."""
        result = convert(value, self.type, what)
        if self.choices is not None and result not in self.choices:
            from .errors import ConfigError

            raise ConfigError(f"{what}: {result!r} is not one of {list(self.choices)}")
        return result

    def type_name(self) -> str:
        return getattr(self.type, "__name__", None) or str(self.type)

    def __repr__(self) -> str:
        return f"Option({self.type_name()}, {self.default!r}, name={self.name!r})"
