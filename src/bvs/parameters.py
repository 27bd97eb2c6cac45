"""Typed parameters of the algorithm cores, and the one ``--set`` grammar over them.

A core declares its parameters once, as :class:`Param` (name, type, default, doc) in a
:class:`ParamSet`; the modules derive their options from it and the command-line tools
(``bvs stereo``, ``bvs eval``) read ``--set SECTION.NAME=VALUE`` through
:func:`parse_assignments`. The text is split by the config's own grammar
(:meth:`bvs.config.Config.set`) and converted by the config's one value parser
(:func:`bvs.config.convert`), so ``on``, ``1`` or ``0x10`` mean in ``--set`` what they
mean in a config file. Cores then receive typed values only.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from .config import Config, Value, convert
from .errors import ConfigError
from .suggest import did_you_mean

__all__ = ["Param", "ParamSet", "attach", "parse_assignments", "split_assignment"]


@dataclass(frozen=True)
class Param:
    """One typed parameter of a core.

    Parameters
    ----------
    name : str
        The core's keyword (``disp_max``, ``block_size``, ``numDisparities``).
    type : type
        ``int``, ``float``, ``bool``, ``str`` (anything :func:`bvs.config.convert` takes).
    default : object
        The core's default value.
    doc : str
        One line, shown in ``--help`` texts and ``bvs modules --describe``.
    alias : str, optional
        A second spelling, the module option's (``blockSize`` for ``block_size``).
    low, high : float, optional
        Inclusive bounds checked at the edge.
    """

    name: str
    type: Any
    default: Any
    doc: str = ""
    alias: str | None = None
    low: float | None = None
    high: float | None = None

    @property
    def option_name(self) -> str:
        """The module option spelling: the alias when there is one."""
        return self.alias or self.name

    def typed(self, value: Any, what: str = "") -> Any:
        """``value`` checked as a typed value of this parameter, for cores: text and
        other types are refused (a TypeError), ints pass for floats.

        Examples
        --------
        >>> Param("beta", float, 0.02).typed(1)
        1.0
        """
        ok = (isinstance(value, bool) if self.type is bool
              else isinstance(value, numbers.Integral) and not isinstance(value, bool)
              if self.type is int
              else isinstance(value, numbers.Real) and not isinstance(value, bool)
              if self.type is float else isinstance(value, self.type))
        if not ok:
            name = getattr(self.type, "__name__", str(self.type))
            article = "an" if name[:1] in "aeiou" else "a"
            raise TypeError(f"{what or self.name}: expected {article} {name}, got {value!r} "
                            f"({type(value).__name__}); text is converted where it is read")
        return float(value) if self.type is float else value

    def convert(self, raw: Value | Any, what: str) -> Any:
        """Convert config text (or a Python value) to the declared type and check bounds."""
        value = convert(raw, self.type, what)
        if self.low is not None and value < self.low:
            raise ConfigError(f"{what}: {value!r} is below the minimum {self.low:g}")
        if self.high is not None and value > self.high:
            raise ConfigError(f"{what}: {value!r} is above the maximum {self.high:g}")
        return value


@dataclass(frozen=True)
class ParamSet:
    """The parameters of one core, looked up case-insensitively by name or alias.

    ``label`` names a parameter in messages (``"ELAS parameter"``).
    """

    label: str
    params: tuple[Param, ...]

    def __iter__(self) -> Iterator[Param]:
        return iter(self.params)

    def __len__(self) -> int:
        return len(self.params)

    def names(self) -> list[str]:
        return [p.name for p in self.params]

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.params}

    def find(self, name: str, what: str = "") -> Param:
        """The parameter called ``name`` (or its alias), any case; else a ConfigError
        with the closest known name."""
        key = "".join(name.split()).lower()
        for p in self.params:
            if key in (p.name.lower(), (p.alias or "").lower()):
                return p
        prefix = f"{what}: " if what else ""
        raise ConfigError(f"{prefix}unknown {self.label} {name!r}"
                          f"{did_you_mean(key, self.names())}; known: {', '.join(self.names())}")


def split_assignment(text: str, origin: str = "--set") -> tuple[str, str, Value]:
    """Split ``SECTION.NAME=VALUE`` by the config grammar (as ``bvs run --set``).

    Section and name come back lowercase (config keys are case-insensitive), the value
    as the config parses it (a string, or a list for ``a,b``).

    Examples
    --------
    >>> split_assignment("Elas.disp_max = 128")
    ('elas', 'disp_max', '128')
    """
    cfg = Config()
    section, key = cfg.set(text, origin)
    raw = cfg.raw(section, key)
    assert raw is not None
    return section, key, raw


def parse_assignments(assignments: Iterable[str], sections: Mapping[str, ParamSet],
                      unavailable: Mapping[str, str] | None = None,
                      origin: str = "--set") -> dict[str, dict[str, Any]]:
    """Typed values of ``SECTION.NAME=VALUE`` assignments, by section and parameter name.

    Parameters
    ----------
    assignments : iterable of str
        The ``--set`` texts, in order; a later one wins.
    sections : mapping
        The sections this command reads and their parameters.
    unavailable : mapping, optional
        Known sections this command does not read now, with the reason (e.g.
        ``{"sgbm": "needs --method sgbm"}``).
    origin : str
        Names the source in messages.

    Returns
    -------
    dict
        ``{section: {name: value}}`` with every section of ``sections`` present.

    Raises
    ------
    ConfigError
        For a malformed assignment, an unknown or unavailable section, an unknown
        name (with the closest match) or a value the declared type refuses.

    Examples
    --------
    >>> ground = ParamSet("ground parameter", (Param("block_size", int, 32, alias="blockSize"),))
    >>> parse_assignments(["ground.blocksize=16"], {"ground": ground})
    {'ground': {'block_size': 16}}
    """
    unavailable = dict(unavailable or {})
    out: dict[str, dict[str, Any]] = {s: {} for s in sections}
    for text in assignments:
        try:
            section, key, raw = split_assignment(text, origin)
        except ConfigError:
            example = next(iter(sections), "section")
            raise ConfigError(f"{origin} {text!r}: expected SECTION.NAME=VALUE (e.g. "
                              f"{example}.{_example(sections)})") from None
        what = f"{origin} {text!r}"
        if section not in sections:
            if section in unavailable:
                raise ConfigError(f"{what}: {unavailable[section]}")
            known = [*sections, *unavailable]
            raise ConfigError(f"{what}: unknown section {section!r}"
                              f"{did_you_mean(section, known)}; known: {', '.join(known)}")
        param = sections[section].find(key, what)
        out[section][param.name] = param.convert(raw, what)
    return out


def _example(sections: Mapping[str, ParamSet]) -> str:
    first = next(iter(sections.values()), None)
    if first is None or not len(first):
        return "name=value"
    p = first.params[0]
    return f"{p.name}={p.default}"


def attach(cls: type, declarations: Mapping[str, Any]) -> None:
    """Add declarations (module ``Option``\\ s derived from a :class:`ParamSet`) to a
    class as if they were written in its body, in order.

    Examples
    --------
    >>> import bvs
    >>> class M(bvs.Module):
    ...     pass
    >>> attach(M, {"blockSize": bvs.Option(int, 32, "block edge")})
    >>> [o.name for o in M.declared_options()][-1]
    'blockSize'
    """
    for attr, decl in declarations.items():
        setattr(cls, attr, decl)
        decl.__set_name__(cls, attr)
