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
from .errors import BVSError, ConfigError, ConnectError, LoaderError, ModuleConfigError, SetupError
from .info import ModuleStats, RunSummary, SystemInfo
from .loader import Loader
from .module import MODULE_ERRORS, Module
from .modulespec import ModuleSpec, parse_module_spec, specs_from_config
from .suggest import did_you_mean

log = logging.getLogger("bvs.system")

PARALLELISM = ("none", "any", "force")


def waiting_text(stuck: list[tuple[str, float]]) -> str:
    """``waiting for module x (in execute for 12.3 s)`` for the modules in execute()."""
    return "waiting for " + ", ".join(f"module {mid} (in execute for {sec:.1f} s)"
                                      for mid, sec in stuck)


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

        raise_or_warn(system_section_problems(cfg))  # [bvs] keys, values and ranges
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
        #: Seconds a module may be in execute() before a command waiting for the next
        #: barrier gives up (the shell sets it; None: commands wait as long as it takes).
        self.command_patience: float | None = None
        #: Why the latest hotswap() returned False.
        self.hotswap_error: str | None = None
        try:
            specs = specs_from_config(cfg)
            raise_or_warn(unused_section_problems(cfg, specs))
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
            # file:line of a config declaration; not the "load" of a shell command
            raise LoaderError(f"{spec.where}: {exc}" if ":" in spec.where else str(exc)) \
                from exc
        try:
            instance = cls(spec.id, config=self.config, section=spec.config, info=self.info)
        except BVSError:
            raise
        except MODULE_ERRORS as exc:
            raise self._setup_failed(spec, "constructor failed", exc) from exc
        try:
            instance.setup()
        except MODULE_ERRORS as exc:
            try:  # teardown is always called once, also after a failed setup
                instance.teardown()
            except MODULE_ERRORS:
                instance.log.exception("teardown after the failed setup failed too")
            raise self._setup_failed(spec, "setup failed", exc) from exc
        stats = ModuleStats(pool=None, library=spec.library)
        handle = ModuleHandle(spec, instance, stats, self._pool_for(spec))
        stats.pool = handle.pool
        self.info.modules[spec.id] = stats
        self.modules[spec.id] = handle
        self.control.add(handle)
        self._pending_connections.append(handle)
        log.debug("loaded %s as %s in pool %s", spec.library, spec.id, handle.pool)
        return handle

    def _setup_failed(self, spec: ModuleSpec, what: str, exc: BaseException) -> SetupError:
        """The one-line error of a failed constructor or setup(), counted for the summary."""
        if isinstance(exc, ModuleConfigError) and exc.module_id == spec.id:
            detail = f"option {exc.option}: {exc.message}"
        elif isinstance(exc, BVSError):
            detail = str(exc)
        elif isinstance(exc, SystemExit):
            detail = f"the module called sys.exit({exc.code!r})"
        else:
            detail = f"{type(exc).__name__}: {exc}"
        message = f"module {spec.id!r} ({spec.library}): {what}: {detail}"
        self.info.tally.setup_failures[spec.id] = message
        err = SetupError(message)
        err.module_id = spec.id
        return err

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
        if handle in self._pending_connections:
            self._pending_connections.remove(handle)
        self._teardown(handle)
        log.info("unloaded %s (%s)", handle.spec.id, why)
        if handle.spec.id not in self.modules:
            bvslog.release(handle.spec.id)  # a logger per id would pile up over hours

    def _teardown(self, handle: ModuleHandle) -> None:
        try:
            handle.instance.teardown()
        except MODULE_ERRORS:
            handle.instance.log.exception("teardown failed")
            self.info.tally.count("faults", handle.spec.id)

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

        return self._command(do, f"load {spec.id}")

    def unload_module(self, module_id: str) -> None:
        """Unload a module between rounds; its readers see no new data."""
        def do() -> None:
            handle = self._handle(module_id)
            self._unload_handle(handle)

        self._command(do, f"unload {module_id}")

    def _command(self, fn: Any, what: str) -> Any:
        """Run ``fn`` between rounds and return its result.

        With :attr:`command_patience` set, a command still queued while a module has
        been in execute() that long is withdrawn with a :class:`BVSError` saying which
        module it waits for, so that a stuck module cannot freeze the caller.
        """
        fut = self.control.submit(fn)
        patience = self.command_patience
        if patience is None:
            return fut.result()
        while True:
            try:
                return fut.result(timeout=0.05)
            except TimeoutError:
                if fut.done():  # the command itself raised a TimeoutError
                    raise
                stuck = self.control.in_execute(min_s=patience)
                if stuck and fut.cancel():
                    raise BVSError(f"{what}: not applied, {waiting_text(stuck)}") from None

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
        def failed(reason: str) -> bool:
            self.hotswap_error = reason
            log.error("hotswap %s failed, keeping the old code: %s", module_id, reason)
            return False

        def do() -> bool:
            handle = self._handle(module_id)
            old_cls = type(handle.instance)
            try:
                new_cls = self.loader.reload_class(handle.spec.library)
            except BVSError as exc:  # SystemExit at import is a LoaderError too
                return failed(str(exc))
            targets = [h for h in self.modules.values()
                       if type(h.instance) is old_cls or h.spec.library == handle.spec.library]
            problems = [f"module {h.spec.id!r}: {p}" for h in targets
                        for p in h.instance.rebind_problems(new_cls, self.type_check)]
            if problems:
                return failed("; ".join(problems) + " (unload the modules at the other end "
                              "first, and load them again after the swap)")
            for h in targets:
                self._rebind(h, new_cls)
            self.hotswap_error = None
            log.info("hot swapped %s (%s)", module_id, handle.spec.library)
            return True

        return self._command(do, f"hotswap {module_id}")

    @staticmethod
    def _rebind(handle: ModuleHandle, new_cls: type[Module]) -> None:
        inst = handle.instance
        inst.rebind(new_cls)
        handle.rebind()
        try:
            inst.on_hotswap()
        except MODULE_ERRORS:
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
                    h.rebind()  # e.g. a new maxExecuteTime
                    changed.append(h.spec.id)
            if not changed:
                log.warning("set %s: no loaded module uses section [%s]; stored in the config"
                            "%s", assignment, section, did_you_mean(
                                section, [h.instance.section for h in self.modules.values()]))
            return changed

        return self._command(do, f"set {assignment}")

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

    def pause(self, timeout: float | None = None) -> bool:
        """Stop after the current round; returns when stopped (True) or after ``timeout``
        seconds (False: a module is still in execute(), see :meth:`in_execute`)."""
        self.control.pause()
        return self.wait(timeout)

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
        """True when the system runs no more rounds: a SHUTDOWN drain has finished, a stop
        was requested (:meth:`request_stop`) or the system has quit."""
        return self.control.stopped

    def in_execute(self, min_s: float = 0.0) -> list[tuple[str, float]]:
        """``(module id, seconds)`` of the modules in execute() for at least ``min_s``
        seconds, longest first: what a pause or quit is waiting for."""
        return self.control.in_execute(min_s)

    def outcome(self) -> RunSummary:
        """What the run so far came to: rounds, why it stopped, faults per module.

        ``outcome().ok`` is False after any module exception (whatever its onError),
        a reported :meth:`~bvs.Module.fault`, an execute() over ``maxExecuteTime``, a
        failed setup, a failed teardown or a module abandoned in execute();
        ``outcome().line()`` is the summary ``bvs run`` prints.
        """
        c, t = self.control, self.info.tally
        ended = c.ended_by or ("running" if self.running else "not run")
        return RunSummary(
            rounds=self.info.round, ended_by=ended, shutdown_by=c.shutdown_by,
            shutdown_by_error=c.shutdown_by_error, exceptions=dict(t.exceptions),
            faults=dict(t.faults), overtime=dict(t.overtime),
            setup_failures=dict(t.setup_failures), abandoned=dict(t.abandoned),
            internal_errors=t.internal)

    def request_stop(self, reason: str = "stop requested") -> None:
        """Stop after the current round, and run no more rounds (signal-safe).

        Unlike :meth:`pause`, a request made just before a run starts is not lost.
        ``reason`` (e.g. ``"SIGTERM"``) is the stop reason :meth:`outcome` reports.
        """
        self.control.request_stop(reason)

    def quit(self, abandon: bool = False) -> None:
        """Stop, end the pool threads and tear every module down (once).

        Waits for the round in progress to end. With ``abandon``, a module stuck in
        execute() is not waited for: its thread is left behind (it runs no further
        module), the module is not torn down, and the outcome counts it as a fault.
        """
        if self._closed:
            return
        self._closed = True
        self.control.pause()
        self.wait(0.5 if abandon else None)
        stuck = dict(self.control.in_execute()) if abandon else {}
        if stuck:
            self.control.ended_by = "quit"  # the run never reached a barrier to end at
        self.control.terminate(abandon=bool(stuck))
        for mid, seconds in stuck.items():
            log.warning("abandoned module %s in execute() after %.1f s; not torn down",
                        mid, seconds)
            self.info.tally.abandoned[mid] = seconds
        for handle in list(self.modules.values())[::-1]:
            if handle.spec.id not in stuck:
                self._teardown(handle)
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

    # -- observing (bvs.tap) ----------------------------------------------------

    def tap(self, module_id: str, output: str) -> Any:
        """An observer of one output's committed values: ``latest()`` -> ``(round, value)``,
        ``wait_next(timeout)``, ``close()``. See :class:`bvs.tap.Tap`; it never changes
        the data flow and is attached and removed between rounds."""
        from .tap import Tap

        return Tap(self, module_id, output)

    def system_description(self) -> dict[str, Any]:
        """Graph, pools, options (types, docs, values) and statistics as JSON-able data
        (see :func:`bvs.tap.describe_system`); safe to call while rounds run."""
        from .tap import describe_system

        return describe_system(self)

    @property
    def closed(self) -> bool:
        """True once :meth:`quit` has run."""
        return self._closed
