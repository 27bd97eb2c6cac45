"""The module contract (thesis 3.2.2): one class, declared connectors and options,
one ``execute()`` per round returning a :class:`~bvs.status.Status`.

Example
-------
>>> import bvs
>>> class Double(bvs.Module):
...     inValue = bvs.Input(int)
...     out = bvs.Output(int)
...     factor = bvs.Option(int, 2, "multiplier")
...     def execute(self):
...         v = self.inValue.receive()
...         if v is None:
...             return bvs.Status.NOINPUT
...         self.out.send(v * self.factor)
>>> m = Double("double", factor=3)
>>> m.factor
3
>>> [c.name for c in m.describe_connectors()]
['inValue', 'out']
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from .connector import Input, InputPort, Output, OutputPort, _ConnectorDecl
from .errors import ConfigError, ConnectError
from .option import Option
from .status import Status
from .suggest import did_you_mean

if TYPE_CHECKING:
    from .config import Config
    from .info import SystemInfo


class Module:
    """Base class of every BVS module.

    Subclasses declare ``Input``/``Output`` connectors and ``Option``\\ s as class
    attributes and implement :meth:`execute`. The hooks :meth:`setup` (before
    connections are made), :meth:`teardown` and :meth:`on_hotswap` are optional.

    Parameters
    ----------
    id : str, optional
        Instance id (defaults to the class name).
    config : Config, optional
        System config; options are read from its section ``section``.
    section : str, optional
        Config section of this instance (the ``.config`` part of a module spec;
        defaults to the id).
    info : SystemInfo, optional
        Read-only system information (round number, timings, counters).
    **options
        Option values given directly; they beat the config.
    """

    #: Names the framework sets on every instance; connectors and options may not use them.
    RESERVED = frozenset({"id", "section", "config", "info", "log", "inputs", "outputs",
                          "last_message", "_ports"})

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for attr, value in vars(cls).items():
            if isinstance(value, Input | Output | Option) and (
                    attr in cls.RESERVED or callable(getattr(Module, attr, None))):
                kind = type(value).__name__
                raise TypeError(f"{cls.__name__}.{attr}: a {kind} may not be called {attr!r}, "
                                "which bvs.Module uses itself; pick another attribute name "
                                f"and keep the config name with {kind}(..., name={attr!r})")

    onError = Option(str, "skip", "what an exception in execute() does: skip, unload, shutdown",
                     choices=("skip", "unload", "shutdown"))

    def __init__(self, id: str | None = None, *, config: Config | None = None,
                 section: str | None = None, info: SystemInfo | None = None,
                 **options: Any) -> None:
        self.id = id or type(self).__name__
        self.section = (section or self.id).lower()
        self.config = config
        self.info = info
        self.log = logging.getLogger(f"bvs.{self.id}")
        self.last_message = ""
        self._ports: dict[str, InputPort | OutputPort] = {}
        self.inputs: dict[str, InputPort] = {}
        self.outputs: dict[str, OutputPort] = {}
        for decl in self.declared_connectors():
            self._make_port(decl.name, decl.type, decl.direction, decl.attr, decl.doc)
        self._init_options(options)

    # -- declarations ---------------------------------------------------------

    @classmethod
    def declared_connectors(cls) -> list[_ConnectorDecl]:
        found: dict[str, _ConnectorDecl] = {}
        for klass in reversed(cls.__mro__):
            for value in vars(klass).values():
                if isinstance(value, Input | Output):
                    found[value.name] = value
        return list(found.values())

    @classmethod
    def declared_options(cls) -> list[Option]:
        found: dict[str, Option] = {}
        for klass in reversed(cls.__mro__):
            for value in vars(klass).values():
                if isinstance(value, Option):
                    found[value.name.lower()] = value
        return list(found.values())

    def describe_connectors(self) -> list[InputPort | OutputPort]:
        return list(self._ports.values())

    # -- connectors -----------------------------------------------------------

    def _make_port(self, name: str, tp: Any, direction: str, attr: str | None,
                   doc: str = "") -> Any:
        if name in self._ports:
            raise ConnectError(f"module {self.id!r}: connector {name!r} declared twice")
        port = (InputPort if direction == "input" else OutputPort)(name, tp, self, doc)
        self._ports[name] = port
        (self.inputs if direction == "input" else self.outputs)[name] = port
        attr = attr or name
        if attr.isidentifier() and attr not in self.RESERVED and attr not in self.__dict__ \
                and not callable(getattr(Module, attr, None)):
            self.__dict__[attr] = port
        return port

    def add_input(self, name: str, type: Any = object, doc: str = "") -> InputPort:
        """Create an input at runtime (e.g. ``in1..N`` from an option). Call from
        ``__init__`` or :meth:`setup`, before connections are made."""
        return self._make_port(name, type, "input", None, doc)

    def add_output(self, name: str, type: Any = object, doc: str = "") -> OutputPort:
        """Create an output at runtime; see :meth:`add_input`."""
        return self._make_port(name, type, "output", None, doc)

    def connector(self, name: str) -> InputPort | OutputPort:
        try:
            return self._ports[name]
        except KeyError:
            raise ConnectError(f"module {self.id!r} has no connector {name!r}; it has: "
                               f"{self.connector_list()}") from None

    def connector_list(self) -> str:
        return ", ".join(f"{p.name} ({p.direction})" for p in self._ports.values()) or "none"

    # -- options --------------------------------------------------------------

    def _init_options(self, given: dict[str, Any]) -> None:
        opts = {o.name.lower(): o for o in self.declared_options()}
        attrs = {o.attr: o for o in opts.values()}
        for key, value in given.items():
            opt = opts.get(key.lower()) or attrs.get(key)
            if opt is None:
                raise ConfigError(f"module {self.id!r} ({type(self).__name__}) has no option "
                                  f"{key!r}; options: {', '.join(o.name for o in opts.values())}")
            self.__dict__[opt.attr] = opt.convert(value, f"module {self.id!r}: option {key}")
        section = self.config.section(self.section) if self.config is not None else {}
        for opt in opts.values():
            if opt.attr in self.__dict__:
                continue
            entry = section.get(opt.name.lower())
            if entry is None:  # a copy: instances must not share a mutable default
                self.__dict__[opt.attr] = copy.copy(opt.default)
            else:
                what = f"{entry.where}: option {self.section}.{opt.name} of module {self.id!r}"
                self.__dict__[opt.attr] = opt.from_entry(entry, what)
        for key, entry in section.items():
            if key not in opts:
                self.log.warning("%s: unknown option %r in section [%s] for module %s (%s); "
                                 "known: %s%s", entry.where, key, self.section, self.id,
                                 type(self).__name__, ", ".join(sorted(opts)),
                                 did_you_mean(key, [o.name for o in opts.values()]))

    def set_option(self, name: str, value: Any, origin: str = "set") -> None:
        """Change an option at runtime (the shell's ``set``); the value is converted."""
        opts = {o.name.lower(): o for o in self.declared_options()}
        opt = opts.get(name.lower())
        if opt is None:
            raise ConfigError(f"{origin}: module {self.id!r} has no option {name!r}; options: "
                              f"{', '.join(o.name for o in opts.values())}"
                              f"{did_you_mean(name, [o.name for o in opts.values()])}")
        if not opt.mutable:
            raise ConfigError(f"{origin}: option {opt.name} of module {self.id!r} cannot "
                              "change at runtime")
        new = opt.convert(value, f"{origin}: option {opt.name} of module {self.id!r}")
        old = self.__dict__.get(opt.attr, opt.default)
        self.__dict__[opt.attr] = new
        self.on_option_changed(opt.name, old, new)

    def options(self) -> dict[str, Any]:
        """Current option values by name."""
        return {o.name: getattr(self, o.attr) for o in self.declared_options()}

    # -- hooks ----------------------------------------------------------------

    def setup(self) -> None:
        """Open resources and create dynamic connectors. Runs before connections."""

    def execute(self) -> Status | None:
        """Do one round's work and return a :class:`Status` (``None`` means OK)."""
        raise NotImplementedError(f"module {self.id!r} ({type(self).__name__}) has no execute()")

    def teardown(self) -> None:
        """Release resources (close files, finalise writers). Always called once."""

    def fail(self, message: str) -> Status:
        """Return value for a failed round: ``return self.fail("no pattern found")``.

        The control logs ``message`` with the module id and counts the failure.
        """
        self.last_message = message
        return Status.FAIL

    def on_hotswap(self) -> None:
        """Called after the instance has been rebound to freshly loaded code."""

    def on_option_changed(self, name: str, old: Any, new: Any) -> None:
        """Called after ``set`` changed an option at runtime."""

    def __iter__(self) -> Iterator[InputPort | OutputPort]:
        return iter(self._ports.values())

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.id!r}>"
