"""The client interface (thesis 3.2.1): ``bvs.BVS``.

Examples
--------
>>> import bvs
>>> text = '''
... [bvs]
... modules = counter(Counter)
... modules += double(Multiply).inValue(counter.out)
... [double]
... factor = 2
... '''
>>> with bvs.BVS(config=bvs.Config.from_string(text), log=False) as system:
...     _ = system.step(3)
...     system.module("double").out.value
4
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Iterable
from typing import Any

from . import log as bvslog
from .config import Config
from .control import MAIN, Control, ModuleHandle
from .errors import BVSError, ConfigError, ConnectError, LoaderError
from .info import ModuleStats, SystemInfo
from .loader import Loader
from .module import Module
from .modulespec import ModuleSpec, parse_module_spec, specs_from_config
from .suggest import did_you_mean

log = logging.getLogger("bvs.system")

PARALLELISM = ("none", "any", "force")


class BVS:
    """A BVS system: config, loader, control and the loaded modules.

    Parameters
    ----------
    config : str, path, Config or None
        A config file or a parsed :class:`Config`. Its ``[bvs] modules`` are
        loaded and connected at once.
    overrides : iterable of str
        ``section.option=value`` assignments that beat the file.
    log : bool
        Configure the ``bvs`` loggers from the config (console output).
    """

    def __init__(self, config: str | os.PathLike[str] | Config | None = None,
                 overrides: Iterable[str] = (), *, log: bool = True) -> None:
        if isinstance(config, Config):
            self.config = config
        elif config is None:
            self.config = Config()
        else:
            self.config = Config.from_file(config)
        self.config.apply_overrides(overrides)
        if log:
            bvslog.configure(self.config)
        cfg = self.config
        from .check import raise_or_warn, system_section_problems, unused_section_problems

        raise_or_warn(system_section_problems(cfg), log)  # [bvs] keys, values and ranges
        self.parallelism = cfg.get("bvs", "parallelism", str, "any").lower()
        if self.parallelism not in PARALLELISM:
            e = cfg.entry("bvs", "parallelism")
            raise ConfigError(f"{e.where if e else '[bvs]'}: parallelism must be one of "
                              f"{', '.join(PARALLELISM)}, got {self.parallelism!r}")
        self.type_check = cfg.get("bvs", "connectorTypeMatching", bool, True)
        self.loader = Loader(self._module_path())
        self.info = SystemInfo(config=cfg)
        self.control = Control(self.info, cfg.get("bvs", "minRoundTime", float, 0.0),
                               cfg.get("bvs", "logStatistics", bool, False))
        self.control.on_unload = self._unload_handle
        self.modules: dict[str, ModuleHandle] = {}
        self._pending_connections: list[ModuleHandle] = []
        self._thread: threading.Thread | None = None
        self._closed = False
        try:
            specs = specs_from_config(cfg)
            raise_or_warn(unused_section_problems(cfg, specs), log)
            for spec in specs:
                self._load(spec)
            self.connect_all()
        except BaseException:
            self.quit()
            raise

    def _module_path(self) -> list[str]:
        from .system_options import module_path

        return module_path(self.config)  # each folder relative to the file that named it

    # -- modules --------------------------------------------------------------

    def _pool_for(self, spec: ModuleSpec) -> str:
        if self.parallelism == "none":
            return MAIN
        if self.parallelism == "force":
            return spec.pool or spec.id
        return spec.pool or MAIN

    def _load(self, spec: ModuleSpec) -> ModuleHandle:
        if spec.id in self.modules:
            raise ConfigError(f"{spec.text!r}: module id {spec.id!r} already loaded")
        try:
            cls = self.loader.load_class(spec.library)
        except LoaderError as exc:
            raise LoaderError(f"{spec.where}: {exc}" if spec.where else str(exc)) from exc
        try:
            instance = cls(spec.id, config=self.config, section=spec.config, info=self.info)
        except BVSError:
            raise
        except Exception as exc:
            raise BVSError(f"module {spec.id!r} ({spec.library}): constructor failed: "
                           f"{type(exc).__name__}: {exc}") from exc
        try:
            instance.setup()
        except Exception as exc:
            try:  # teardown is always called once, also after a failed setup
                instance.teardown()
            except Exception:
                instance.log.exception("teardown after the failed setup failed too")
            detail = str(exc) if isinstance(exc, BVSError) else f"{type(exc).__name__}: {exc}"
            raise BVSError(f"module {spec.id!r} ({spec.library}): setup failed: "
                           f"{detail}") from exc
        stats = ModuleStats(pool=None, library=spec.library)
        handle = ModuleHandle(spec, instance, stats, self._pool_for(spec))
        stats.pool = handle.pool
        self.info.modules[spec.id] = stats
        self.modules[spec.id] = handle
        self.control.add(handle)
        self._pending_connections.append(handle)
        log.debug("loaded %s as %s in pool %s", spec.library, spec.id, handle.pool)
        return handle

    def connect_all(self) -> None:
        """Make every pending connection (all modules are loaded by now)."""
        pending, self._pending_connections = self._pending_connections, []
        first_error: BVSError | None = None
        for handle in pending:
            try:
                self._connect(handle)
            except BVSError as exc:
                # A module that cannot be connected is unloaded, not left half-wired.
                self._unload_handle(handle, "failed to connect")
                first_error = first_error or exc
        if first_error is not None:
            self.control.refresh_data_flow()
            raise first_error
        # Inputs of other modules that named a module loaded later (e.g. after unload+load).
        for handle in self.modules.values():
            for inp, (src_id, _) in handle.spec.connections.items():
                port = handle.instance.inputs.get(inp)
                if port is not None and port.source is None and src_id in self.modules:
                    self._connect_one(handle, inp)
        self.control.refresh_data_flow()

    def _connect(self, handle: ModuleHandle) -> None:
        for inp in handle.spec.connections:
            self._connect_one(handle, inp)

    def _connect_one(self, handle: ModuleHandle, inp: str) -> None:
        from .check import wiring_problem

        src_id, out = handle.spec.connections[inp]
        where = f"module {handle.spec.id!r} ({handle.spec.text})"
        if handle.spec.where:
            where = f"{handle.spec.where}: {where}"
        me = handle.instance
        problem = wiring_problem(handle.spec, inp, me,
                                 {k: h.instance for k, h in self.modules.items()},
                                 self.type_check)
        if problem is not None:
            raise ConnectError(problem)
        port = me.inputs[inp]
        oport = self.modules[src_id].instance.outputs[out]
        if port.source is not None and port.source is not oport:
            raise ConnectError(f"{where}: input {inp!r} is already connected to "
                               f"{port.source.module.id}.{port.source.name}")
        port.source = oport
        port.seen = 0
        if port not in oport.readers:
            oport.readers.append(port)

    def _disconnect(self, handle: ModuleHandle) -> None:
        for port in handle.instance.inputs.values():
            if port.source is not None and port in port.source.readers:
                port.source.readers.remove(port)
            port.source = None
        for oport in handle.instance.outputs.values():
            for reader in list(oport.readers):
                reader.source = None
            oport.readers.clear()

    def _unload_handle(self, handle: ModuleHandle, why: str = "unload") -> None:
        self.control.remove(handle)
        self._disconnect(handle)
        self.modules.pop(handle.spec.id, None)
        self.info.modules.pop(handle.spec.id, None)
        try:
            handle.instance.teardown()
        except Exception:
            handle.instance.log.exception("teardown failed")
        log.info("unloaded %s (%s)", handle.spec.id, why)

    def load_module(self, spec: str | ModuleSpec) -> Any:
        """Load (and, once the system runs, connect) a module at any time.

        Returns the module instance.
        """
        if isinstance(spec, str):
            spec = parse_module_spec(spec, "load")

        def do() -> Module:
            handle = self._load(spec)
            if self.info.round > 0 or self.control.busy:
                try:
                    self.connect_all()
                except BaseException:
                    self._unload_handle(handle, "failed to connect")
                    raise
            return handle.instance

        return self.control.submit(do).result()

    def unload_module(self, module_id: str) -> None:
        """Unload a module between rounds; its readers see no new data."""
        def do() -> None:
            handle = self._handle(module_id)
            self._unload_handle(handle)

        self.control.submit(do).result()

    def _handle(self, module_id: str) -> ModuleHandle:
        try:
            return self.modules[module_id]
        except KeyError:
            raise BVSError(f"no module {module_id!r}; loaded: "
                           f"{', '.join(self.modules) or 'none'}"
                           f"{did_you_mean(module_id, self.modules)}") from None

    def module(self, module_id: str) -> Module:
        """The instance of a loaded module."""
        return self._handle(module_id).instance

    def hotswap(self, module_id: str) -> bool:
        """Reload a module's source and rebind its live instances (thesis 3.3.1).

        Pauses after the current round, re-imports the library, switches every
        instance of the old class to the new one (attributes and connections
        stay), calls ``on_hotswap()`` and resumes. On an import error the old
        code keeps running and False is returned.
        """
        def do() -> bool:
            handle = self._handle(module_id)
            old_cls = type(handle.instance)
            try:
                new_cls = self.loader.reload_class(handle.spec.library)
            except BVSError as exc:
                log.error("hotswap %s failed, keeping the old code: %s", module_id, exc)
                return False
            for h in self.modules.values():
                if type(h.instance) is old_cls or h.spec.library == handle.spec.library:
                    self._rebind(h, new_cls)
            log.info("hot swapped %s (%s)", module_id, handle.spec.library)
            return True

        return self.control.submit(do).result()

    def _rebind(self, handle: ModuleHandle, new_cls: type[Module]) -> None:
        inst = handle.instance
        inst.__class__ = new_cls
        for decl in new_cls.declared_connectors():  # connectors new in this version
            if decl.name not in inst._ports:
                inst._make_port(decl.name, decl.type, decl.direction, decl.attr, decl.doc)
        section = self.config.section(inst.section)
        for opt in new_cls.declared_options():      # options new in this version
            if opt.attr not in inst.__dict__:
                e = section.get(opt.name.lower())
                inst.__dict__[opt.attr] = opt.default if e is None else opt.convert(
                    e.value, f"{e.where}: option {inst.section}.{opt.name}")
        handle.rebind()
        try:
            inst.on_hotswap()
        except Exception:
            inst.log.exception("on_hotswap() failed")

    def set_option(self, assignment: str) -> list[str]:
        """``section.option=value``: update the config and, between rounds, every
        module whose config section it is. Returns the ids of the modules changed."""
        def do() -> list[str]:
            section, key = self.config.set(assignment, "set")
            value = self.config.raw(section, key)
            changed = []
            for h in self.modules.values():
                if h.instance.section == section:
                    h.instance.set_option(key, value, f"set {assignment}")
                    changed.append(h.spec.id)
            if not changed:
                log.warning("set %s: no loaded module uses section [%s]; stored in the config",
                            assignment, section)
            return changed

        return self.control.submit(do).result()

    # -- control --------------------------------------------------------------

    def _ready(self) -> None:
        if self._closed:
            raise BVSError("this BVS system has quit")
        if self._pending_connections:
            self.connect_all()

    def step(self, n: int = 1) -> int:
        """Run ``n`` rounds in the calling thread; returns the rounds run."""
        self._ready()
        if n <= 0:  # drive() reads a negative count as "until paused"
            return 0
        if self._thread is not None and self._thread.is_alive():
            raise BVSError("the system is running; pause it before stepping")
        return self.control.drive(n)

    def run(self, rounds: int | None = None, block: bool = True) -> int | None:
        """Run until paused, stopped (SHUTDOWN drain) or ``rounds`` rounds.

        With ``block=False`` the rounds run in a background thread and this
        returns at once; use :meth:`pause` or :meth:`wait` later.
        """
        self._ready()
        n = -1 if rounds is None else rounds
        if self.running:
            if block:
                raise BVSError("the system is already running; pause it first")
            return None
        if block:
            return self.control.drive(n)
        self._thread = threading.Thread(target=self.control.drive, args=(n,),
                                        name="bvs-main", daemon=True)
        self._thread.start()
        return None

    def pause(self) -> None:
        """Stop after the current round; returns when stopped."""
        self.control.pause()
        self.wait()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for a background run to end; True when it has."""
        t = self._thread
        if t is not None:
            t.join(timeout)
            return not t.is_alive()
        return True

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def stopped(self) -> bool:
        """True when a SHUTDOWN drain has finished; the system runs no more rounds."""
        return self.control.stopped

    def request_stop(self, reason: str = "stop requested") -> None:
        """Stop after the current round, and run no more rounds (signal-safe).

        Unlike :meth:`pause`, a request made just before a run starts is not lost.
        ``reason`` (e.g. ``"SIGTERM"``) is the stop reason :meth:`outcome` reports.
        """
        self.control.request_stop(reason)

    def quit(self) -> None:
        """Stop, end the pool threads and tear every module down (once)."""
        if self._closed:
            return
        self._closed = True
        self.control.pause()
        self.wait()
        self.control.terminate()
        for handle in list(self.modules.values())[::-1]:
            try:
                handle.instance.teardown()
            except Exception:
                handle.instance.log.exception("teardown failed")
        self.modules.clear()

    def __enter__(self) -> BVS:
        return self

    def __exit__(self, *exc: object) -> None:
        self.quit()

    def describe(self) -> list[dict[str, Any]]:
        """Module ids, libraries, pools and connections (the shell's ``modules``)."""
        out = []
        for h in self.modules.values():
            conns = {}
            for name, port in h.instance.inputs.items():
                conns[name] = (f"{port.source.module.id}.{port.source.name}"
                               if port.source is not None else None)
            out.append({"id": h.spec.id, "library": h.spec.library, "config": h.spec.config,
                        "pool": h.pool, "inputs": conns,
                        "outputs": {n: len(p.readers) for n, p in h.instance.outputs.items()}})
        return out
