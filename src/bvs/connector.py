"""Typed zero-copy module connectors (thesis 3.2.3).

A module declares connectors as class attributes::

    class Blur(bvs.Module):
        inImage = bvs.Input(np.ndarray)
        out = bvs.Output(np.ndarray)

Each instance gets its own :class:`InputPort` / :class:`OutputPort` under the
same attribute name. An output is a "latest value" blackboard: ``send`` stores a
reference (no copy, numpy arrays are made read-only) and bumps a version
counter; an input remembers the last version it received, so ``receive`` can
tell new data from stale data.

Determinism across threads: a reader in the writer's pool reads the live slot
(this round's value when the writer ran earlier in the pool). A reader in
another pool reads the committed slot, which the control copies from the live
slot at the round barrier, while no pool is running. So a cross-pool reader
always sees the value published in the previous round, whatever the thread
timing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .declaration import Declaration

_ndarray = np.ndarray


class _ConnectorDecl(Declaration):
    """Class-level declaration; instances get a port under the same attribute."""

    direction = ""

    def __init__(self, type: Any = object, name: str | None = None, doc: str = "") -> None:
        self.type = type
        self.name = name
        self.doc = doc
        self.attr: str | None = None

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        # Only reached for class access (instances shadow it with their port).
        if instance is None:
            return self
        return instance._ports[self.name]

    def type_name(self) -> str:
        return type_name(self.type)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.type_name()}, name={self.name!r})"


class Input(_ConnectorDecl):
    """Declare an input connector: ``inL = Input(np.ndarray)``.

    Parameters
    ----------
    type : type, optional
        Expected type of the values; ``object`` accepts anything. Checked at
        connect time against the output's declared type.
    name : str, optional
        Connector name in configs when it differs from the attribute name
        (``Input(np.ndarray, name="in")`` for figure 4.1's ``.in(elas.outL)``).
    doc : str, optional
        One line shown by ``bvs modules --describe``.
    """

    direction = "input"


class Output(_ConnectorDecl):
    """Declare an output connector: ``outL = Output(np.ndarray)``. See :class:`Input`."""

    direction = "output"


def type_name(tp: Any) -> str:
    """Readable name of a connector type."""
    if tp is object:
        return "any"
    if isinstance(tp, tuple):
        return " | ".join(type_name(t) for t in tp)
    mod = getattr(tp, "__module__", "")
    name = getattr(tp, "__qualname__", repr(tp))
    return name if mod in ("builtins", "") else f"{mod}.{name}"


def types_compatible(out_type: Any, in_type: Any) -> bool:
    """Whether values declared as ``out_type`` may flow into an ``in_type`` input."""
    if in_type is object or out_type is object:
        return True
    outs = out_type if isinstance(out_type, tuple) else (out_type,)
    ins = in_type if isinstance(in_type, tuple) else (in_type,)
    try:
        return all(any(issubclass(o, i) for i in ins) for o in outs)
    except TypeError:
        return out_type == in_type


class OutputPort:
    """The runtime side of an :class:`Output` on one module instance."""

    __slots__ = ("name", "type", "module", "value", "version", "committed", "readers", "doc")
    direction = "output"

    def __init__(self, name: str, type: Any = object, module: Any = None, doc: str = "") -> None:
        self.name = name
        self.type = type
        self.module = module
        self.doc = doc
        self.value: Any = None
        self.version = 0
        self.committed: tuple[Any, int] = (None, 0)
        self.readers: list[InputPort] = []

    def send(self, value: Any) -> None:
        """Publish ``value`` by reference. A numpy array is made read-only first."""
        if isinstance(value, _ndarray):
            value.flags.writeable = False
        self.value = value
        self.version += 1

    @property
    def active(self) -> bool:
        """True when at least one input is connected, so the value is worth computing."""
        return bool(self.readers)

    def commit(self) -> None:
        """Make the live value visible to readers in other pools (barrier time only)."""
        self.committed = (self.value, self.version)

    def __repr__(self) -> str:
        owner = getattr(self.module, "id", "?")
        return f"<Output {owner}.{self.name}: {type_name(self.type)}>"


class InputPort:
    """The runtime side of an :class:`Input` on one module instance."""

    __slots__ = ("name", "type", "module", "source", "cross_pool", "seen", "doc")
    direction = "input"

    def __init__(self, name: str, type: Any = object, module: Any = None, doc: str = "") -> None:
        self.name = name
        self.type = type
        self.module = module
        self.doc = doc
        self.source: OutputPort | None = None
        self.cross_pool = False
        self.seen = 0

    def _slot(self) -> tuple[Any, int]:
        src = self.source
        if src is None:
            return None, 0
        if self.cross_pool:
            return src.committed
        return src.value, src.version

    def receive(self) -> Any:
        """Return the newest value, or None if nothing new arrived since the last receive."""
        src = self.source
        if src is None:
            return None
        if self.cross_pool:
            value, version = src.committed
        else:
            value, version = src.value, src.version
        if version == self.seen:
            return None
        self.seen = version
        return value

    def peek(self) -> Any:
        """Return the latest value even if it was received before (None if never sent)."""
        return self._slot()[0]

    @property
    def fresh(self) -> bool:
        """True when ``receive()`` would return a new value."""
        version = self._slot()[1]
        return version != 0 and version != self.seen

    @property
    def connected(self) -> bool:
        """True when this input is connected to an output."""
        return self.source is not None

    def __repr__(self) -> str:
        owner = getattr(self.module, "id", "?")
        return f"<Input {owner}.{self.name}: {type_name(self.type)}>"
