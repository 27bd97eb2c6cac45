"""The module configuration syntax of thesis figure 3.3.

``modules [+]= [+|[poolName]]id[(library[.config])][.input(module.output)]...``

- ``+id`` runs the module in a pool of its own, named after the id
  (``+id2(lib2)`` is ``[id2]id2(lib2.id2)``); ``[pool]id`` adds it to the
  pool ``pool`` (created on first use). Without either it joins the main pool.
- The id ends at the first ``.``, ``(`` or ``)``.
- ``library`` defaults to the id, ``config`` (the config section holding the
  module's options) defaults to the id as well (``id(lib)`` is ``id(lib.id)``).
- Each ``.input(module.output)`` connects an input of this module to an output
  of another one. Whitespace is insignificant.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from .errors import ConfigError

NAME = re.compile(r"[-_A-Za-z0-9]+")


@dataclass
class ModuleSpec:
    """One parsed module declaration."""

    id: str
    library: str
    config: str
    pool: str | None = None
    connections: dict[str, tuple[str, str]] = field(default_factory=dict)
    text: str = ""
    where: str = ""  #: ``file:line`` of the declaration, for error messages

    def to_json(self) -> dict:
        return {"id": self.id, "library": self.library, "config": self.config,
                "pool": self.pool,
                "connections": {k: [m, o] for k, (m, o) in self.connections.items()}}

    def verbose(self) -> str:
        """The fully spelled-out form of figure 3.3's right column."""
        pool = f"[{self.pool}]" if self.pool else ""
        conns = "".join(f".{i}({m}.{o})" for i, (m, o) in self.connections.items())
        return f"{pool}{self.id}({self.library}.{self.config}){conns}"


class _Reader:
    def __init__(self, text: str, where: str) -> None:
        self.src = text
        self.text = "".join(text.split())
        self.pos = 0
        self.where = where

    def fail(self, msg: str) -> ConfigError:
        pointer = self.text[: self.pos] + "<HERE>" + self.text[self.pos:]
        return ConfigError(f"{self.where}: bad module spec {self.src.strip()!r}: {msg} at "
                           f"position {self.pos} ({pointer!r})")

    def peek(self) -> str:
        return self.text[self.pos] if self.pos < len(self.text) else ""

    def expect(self, ch: str) -> None:
        if self.peek() != ch:
            got = repr(self.peek()) if self.peek() else "end of text"
            raise self.fail(f"expected {ch!r}, got {got}")
        self.pos += 1

    def name(self, what: str) -> str:
        m = NAME.match(self.text, self.pos)
        if not m:
            got = repr(self.peek()) if self.peek() else "end of text"
            raise self.fail(f"expected {what} (letters, digits, '-', '_'), got {got}")
        self.pos = m.end()
        return m.group()


def parse_module_spec(text: str, where: str = "<spec>") -> ModuleSpec:
    """Parse one module declaration of figure 3.3.

    Parameters
    ----------
    text : str
        E.g. ``"+id3(lib2.conf).in(id2.out)"``.
    where : str
        Location for error messages (``file:line``).

    Returns
    -------
    ModuleSpec

    Raises
    ------
    ConfigError
        Naming the spec text and the position of the fault.

    Examples
    --------
    >>> parse_module_spec("+id3(lib2.conf).in(id2.out)").verbose()
    '[id3]id3(lib2.conf).in(id2.out)'
    >>> parse_module_spec("id(lib)").verbose()
    'id(lib.id)'
    """
    r = _Reader(text, where)
    if not r.text:
        raise r.fail("empty module spec")
    pool: str | None = None
    own_pool = False
    if r.peek() == "+":
        r.pos += 1
        own_pool = True
    elif r.peek() == "[":
        r.pos += 1
        pool = r.name("pool name")
        r.expect("]")
    mid = r.name("module id")
    if own_pool:
        pool = mid
    library, config = mid, mid
    if r.peek() == "(":
        r.pos += 1
        library = r.name("library name")
        if r.peek() == ".":
            r.pos += 1
            config = r.name("config name")
        r.expect(")")
    connections: dict[str, tuple[str, str]] = {}
    while r.peek():
        r.expect(".")
        inp = r.name("input name")
        r.expect("(")
        src_mod = r.name("source module id")
        r.expect(".")
        src_out = r.name("source output name")
        r.expect(")")
        if inp in connections:
            r.pos -= 1
            raise r.fail(f"input {inp!r} connected twice")
        connections[inp] = (src_mod, src_out)
    return ModuleSpec(mid, library, config, pool, connections, text.strip(), where)


def parse_module_list(specs: list[tuple[str, str]],
                      errors: list[ConfigError] | None = None) -> list[ModuleSpec]:
    """Parse ``(text, where)`` pairs and check that module ids are unique.

    With an ``errors`` list, faulty specs are collected there and left out instead
    of raising at the first.
    """
    out: list[ModuleSpec] = []
    seen: dict[str, str] = {}
    for text, where in specs:
        try:
            spec = parse_module_spec(text, where)
            if spec.id in seen:
                raise ConfigError(f"{where}: duplicate module id {spec.id!r} (first declared "
                                  f"at {seen[spec.id]})")
        except ConfigError as exc:
            if errors is None:
                raise
            errors.append(exc)
            continue
        seen[spec.id] = where
        out.append(spec)
    return out


def specs_from_config(cfg, errors: list[ConfigError] | None = None) -> list[ModuleSpec]:
    """The ``[bvs] modules`` option of a :class:`~bvs.config.Config`, parsed.

    Each spec names the line it was declared on (``modules +=`` lines, possibly in
    several files). ``errors``: see :func:`parse_module_list`.
    """
    entry = cfg.entry("bvs", "modules")
    if entry is None:
        return []
    values = entry.value if isinstance(entry.value, list) else [entry.value]
    pairs = [(v, o.where) for v, o in zip(values, entry.element_origins(), strict=True)]
    return parse_module_list([(v, w) for v, w in pairs if v.strip()], errors)
