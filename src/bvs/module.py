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

from .connector import (
    Input,
    InputPort,
    Output,
    OutputPort,
    _ConnectorDecl,
    type_name,
    types_compatible,
)
from .errors import ConfigError, ConnectError
from .option import Option
from .status import Status
from .suggest import did_you_mean

if TYPE_CHECKING:
    from .config import Config
    from .info import SystemInfo

#: What module code may raise that the framework contains (reports, applies onError) instead
#: of letting it end a thread or the process: ``sys.exit()`` in a module is a module fault.
MODULE_ERRORS = (Exception, SystemExit)


def _framework_option(name: str, type: Any, default: Any, doc: str, **kw: Any) -> Option:
    opt = Option(type, default, doc, name=name, **kw)
    opt.attr = name
    return opt


#: Keys of a module's config section that the framework reads itself; they are not
#: declared options of the class (``bvs modules --describe`` does not list them). A key
#: missing from the module's section falls back to the same key in ``[bvs]``.
FRAMEWORK_OPTIONS: dict[str, Option] = {o.name.lower(): o for o in (
    _framework_option("maxExecuteTime", float, 0.0, "milliseconds one execute() may take; "
                      "longer is a warning and applies onError (0: no limit)", min=0),
)}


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
            opt = opts.get(key.lower()) or attrs.get(key) or FRAMEWORK_OPTIONS.get(key.lower())
            if opt is None:
                names = [o.name for o in opts.values()]
                raise ConfigError(f"module {self.id!r} ({type(self).__name__}) has no option "
                                  f"{key!r}; options: {', '.join(names)}"
                                  f"{did_you_mean(key, names)}")
            self.__dict__[opt.attr] = opt.convert(value, f"module {self.id!r}: option {key}")
        section = self._section()
        for opt in opts.values():
            if opt.attr not in self.__dict__:
                self.__dict__[opt.attr] = self._option_value(opt, section)
        for opt in FRAMEWORK_OPTIONS.values():
            if opt.attr not in self.__dict__:
                self.__dict__[opt.attr] = self._option_value(opt, section, fallback="bvs")
        for key, entry in section.items():
            if key not in opts and key not in FRAMEWORK_OPTIONS:
                self.log.warning("%s: unknown option %r in section [%s] for module %s (%s); "
                                 "known: %s%s", entry.where, key, self.section, self.id,
                                 type(self).__name__,
                                 ", ".join(sorted((o.name for o in opts.values()), key=str.lower)),
                                 did_you_mean(key, [o.name for o in opts.values()]))

    def _section(self) -> Any:
        return self.config.section(self.section) if self.config is not None else {}

    def _option_value(self, opt: Option, section: Any, fallback: str | None = None) -> Any:
        """The value of ``opt`` from the config section (or ``[fallback]``), else its default."""
        entry = section.get(opt.name.lower())
        where = self.section
        if entry is None and fallback is not None and self.config is not None:
            entry, where = self.config.entry(fallback, opt.name), fallback
        if entry is None:  # a copy: instances must not share a mutable default
            return copy.copy(opt.default)
        what = f"{entry.where}: option {where}.{opt.name} of module {self.id!r}"
        return opt.from_entry(entry, what)

    def set_option(self, name: str, value: Any, origin: str = "set") -> None:
        """Change an option at runtime (the shell's ``set``); the value is converted."""
        opts = {o.name.lower(): o for o in self.declared_options()}
        opt = opts.get(name.lower()) or FRAMEWORK_OPTIONS.get(name.lower())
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

    def fault(self, message: str) -> None:
        """Report a fault that makes the run end non-zero, and keep running.

        For trouble that is not worth an exception but must not go unnoticed, e.g. a
        recorder that could not write a frame: ``self.fault("disk full, frame 12 lost")``.
        The message is logged at error level and counted; ``bvs run`` then exits 1.
        Raise instead when the module's ``onError`` policy should apply.
        """
        self.log.error("fault: %s", message)
        if self.info is not None:
            self.info.report_fault(self.id, message)

    def on_hotswap(self) -> None:
        """Called after the instance has been rebound to freshly loaded code."""

    # -- hot swap ---------------------------------------------------------------

    def rebind_problems(self, new_cls: type[Module], type_check: bool = True) -> list[str]:
        """Why this instance cannot switch to ``new_cls`` (empty when it can).

        A connector declared by the current class that is connected must still exist
        in ``new_cls`` with the same direction and, with ``type_check``, a type that
        fits its partners. Connectors made at runtime (:meth:`add_input`) are kept.
        """
        old = {d.name for d in type(self).declared_connectors()}
        new = {d.name: d for d in new_cls.declared_connectors()}
        problems = []
        for name, port in self._ports.items():
            peers = _peers(port)
            if name not in old or not peers:
                continue
            decl = new.get(name)
            names = ", ".join(f"{p.module.id}.{p.name}" for p in peers)
            if decl is None or decl.direction != port.direction:
                problems.append(f"{port.direction} {name!r} is connected to {names} but the "
                                f"new {new_cls.__name__} has no {port.direction} {name!r}")
                continue
            if not type_check:
                continue
            bad = [p for p in peers if not (
                types_compatible(decl.type, p.type) if port.direction == "output"
                else types_compatible(p.type, decl.type))]
            if bad:
                verb = "sends" if port.direction == "output" else "expects"
                problems.append(f"{port.direction} {name!r} now {verb} {type_name(decl.type)}, "
                                "which does not fit " + ", ".join(
                                    f"{p.module.id}.{p.name} ({type_name(p.type)})"
                                    for p in bad))
        return problems

    def rebind(self, new_cls: type[Module]) -> None:
        """Switch this instance to ``new_cls`` (hot swap), keeping its state.

        Connectors and options new in ``new_cls`` are made as :meth:`__init__` makes
        them (options from the config, else a copy of the default); declared
        connectors it dropped go, changed ones take the new type. Check
        :meth:`rebind_problems` first. ``on_hotswap`` is the caller's to call.
        """
        old = {d.name for d in type(self).declared_connectors()}
        new = {d.name: d for d in new_cls.declared_connectors()}
        self.__class__ = new_cls
        for name in list(self._ports):
            decl = new.get(name)
            port = self._ports[name]
            if name in old and (decl is None or decl.direction != port.direction):
                self._drop_port(name)
            elif decl is not None:
                port.type, port.doc = decl.type, decl.doc or port.doc
        for decl in new.values():
            if decl.name not in self._ports:
                self._make_port(decl.name, decl.type, decl.direction, decl.attr, decl.doc)
        section = self._section()
        for opt in new_cls.declared_options():
            if opt.attr not in self.__dict__:
                self.__dict__[opt.attr] = self._option_value(opt, section)

    def _drop_port(self, name: str) -> None:
        port = self._ports.pop(name)
        (self.inputs if port.direction == "input" else self.outputs).pop(name, None)
        for attr, value in list(self.__dict__.items()):
            if value is port:
                del self.__dict__[attr]

    def on_option_changed(self, name: str, old: Any, new: Any) -> None:
        """Called after ``set`` changed an option at runtime."""

    def __iter__(self) -> Iterator[InputPort | OutputPort]:
        return iter(self._ports.values())

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.id!r}>"


def _peers(port: InputPort | OutputPort) -> list[Any]:
    """The ports at the other end of a connector's connections."""
    if port.direction == "output":
        return list(port.readers)
    return [port.source] if port.source is not None else []
