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

Time and identity: every value sent carries a :class:`Meta` -- the round it was
sent in, a capture stamp (ns since the Unix epoch) and a per-output sequence
number (1, 2, ...). A reader finds it on its input after ``receive()``
(``self.inL.stamp``, ``.round``, ``.seq``, ``.meta``); it travels in the same
slot as the value, so a cross-pool reader gets the metadata of the value it
gets. ``send(value, stamp=t)`` sets the stamp. Without one, the stamp is passed
on: the newest stamp among the values the module received *this round* (on any
input), or, when it received none (a source that sets no stamp), the wall-clock
time of the send.
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np

from .declaration import Declaration

_ndarray = np.ndarray
_time_ns = time.time_ns


class Meta(NamedTuple):
    """What a value carries besides itself (see the module docstring)."""

    round: int
    """Round the value was sent in (0 when the module runs outside a system)."""
    stamp: int
    """Capture time in ns since the Unix epoch (set by sources, passed on by the others)."""
    seq: int
    """Per-output sequence number, 1 for the first value an output sent."""


_make_meta = tuple.__new__  # Meta(...) without NamedTuple's argument parsing (hot path)
_NO_SHARED: tuple[Any, int, Meta | None] = (None, 0, None)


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

    __slots__ = ("name", "type", "module", "value", "version", "meta", "_shared", "readers",
                 "doc", "taps")
    direction = "output"

    def __init__(self, name: str, type: Any = object, module: Any = None, doc: str = "") -> None:
        self.name = name
        self.type = type
        self.module = module
        self.doc = doc
        self.value: Any = None
        self.version = 0
        self.meta: Meta | None = None
        # the committed slot: (value, version, meta), replaced as one tuple at barrier time
        self._shared: tuple[Any, int, Meta | None] = _NO_SHARED
        self.readers: list[InputPort] = []
        self.taps = 0  # observers outside the rounds (bvs.tap.Tap): they make it active too

    def send(self, value: Any, stamp: int | None = None) -> None:
        """Publish ``value`` by reference. A numpy array is made read-only first.

        Parameters
        ----------
        value : object
            The value; readers get this very object (no copy).
        stamp : int, optional
            Capture time in ns since the Unix epoch. Default: passed on from the
            inputs received this round, else the time of this call (module docstring).
        """
        if isinstance(value, _ndarray):
            value.flags.writeable = False
        module = self.module
        info = getattr(module, "info", None)
        rnd = 0 if info is None else info.round
        if stamp is None:  # pass-on (inlined: this is the hot path of every module)
            stamp = -1
            inputs = getattr(module, "inputs", None)
            if inputs:
                for port in inputs.values():
                    meta = port.meta
                    if meta is not None and port.rx_round == rnd and meta[1] > stamp:
                        stamp = meta[1]
            if stamp < 0:
                stamp = _time_ns()
        elif type(stamp) is not int:
            stamp = int(stamp)
        version = self.version + 1
        self.meta = _make_meta(Meta, (rnd, stamp, version))
        self.value = value
        self.version = version

    @property
    def stamp(self) -> int | None:
        """Capture stamp (ns) of the last value sent, None before the first send."""
        return None if self.meta is None else self.meta.stamp

    @property
    def active(self) -> bool:
        """True when at least one input is connected (or a :class:`bvs.tap.Tap` watches
        it), so the value is worth computing."""
        return bool(self.readers) or self.taps > 0

    def commit(self) -> None:
        """Make the live value visible to readers in other pools (barrier time only)."""
        self._shared = (self.value, self.version, self.meta)

    @property
    def committed(self) -> tuple[Any, int]:
        """``(value, version)`` of the committed slot."""
        return self._shared[0], self._shared[1]

    @committed.setter
    def committed(self, slot: tuple[Any, int]) -> None:
        # Assigning (value, version) is how the control commits; it runs at barrier
        # time, so the live metadata is that of the live value.
        value, version = slot
        self._shared = (value, version, self.meta if version == self.version else None)

    def __repr__(self) -> str:
        owner = getattr(self.module, "id", "?")
        return f"<Output {owner}.{self.name}: {type_name(self.type)}>"


class InputPort:
    """The runtime side of an :class:`Input` on one module instance."""

    __slots__ = ("name", "type", "module", "source", "cross_pool", "seen", "doc", "meta",
                 "rx_round")
    direction = "input"

    def __init__(self, name: str, type: Any = object, module: Any = None, doc: str = "") -> None:
        self.name = name
        self.type = type
        self.module = module
        self.doc = doc
        self.source: OutputPort | None = None
        self.cross_pool = False
        self.seen = 0
        self.meta: Meta | None = None   # of the value the last receive() returned
        self.rx_round = -1              # round of that receive (for the stamp pass-on)

    def _slot(self) -> tuple[Any, int, Meta | None]:
        src = self.source
        if src is None:
            return _NO_SHARED
        if self.cross_pool:
            return src._shared
        return src.value, src.version, src.meta

    def receive(self) -> Any:
        """Return the newest value, or None if nothing new arrived since the last receive.

        After a receive that returned a value, :attr:`meta` (and :attr:`stamp`,
        :attr:`round`, :attr:`seq`) describe it.
        """
        src = self.source
        if src is None:
            return None
        if self.cross_pool:
            value, version, meta = src._shared
        else:
            value, version, meta = src.value, src.version, src.meta
        if version == self.seen:
            return None
        self.seen = version
        self.meta = meta
        info = getattr(self.module, "info", None)
        self.rx_round = 0 if info is None else info.round
        return value

    def peek(self) -> Any:
        """Return the latest value even if it was received before (None if never sent)."""
        return self._slot()[0]

    @property
    def stamp(self) -> int | None:
        """Capture stamp (ns since the Unix epoch) of the last received value."""
        meta = self.meta
        return None if meta is None else meta.stamp

    @property
    def round(self) -> int | None:
        """Round in which the last received value was sent."""
        meta = self.meta
        return None if meta is None else meta.round

    @property
    def seq(self) -> int | None:
        """Sequence number (per output, from 1) of the last received value."""
        meta = self.meta
        return None if meta is None else meta.seq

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
