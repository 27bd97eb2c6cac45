"""The control (thesis 3.3.2): rounds, pools, the barrier and module statuses.

A round runs every module exactly once. The main pool runs in the thread that
drives the system (the caller of ``step``/``run``); every other pool has a
thread of its own and runs its modules in config order. One
:class:`~bvs.barrier.DynamicBarrier` closes each round; its action, run by the
last thread to arrive while all others wait, does the between-rounds work:
committing cross-pool outputs, statistics, unloading modules, applying queued
commands, adding and removing pools, and deciding whether the next round
starts. So a round costs one thread wake-up per pool, and no command ever
races a running module.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

from .barrier import BarrierAborted, DynamicBarrier
from .info import ModuleStats, SystemInfo
from .module import Module
from .modulespec import ModuleSpec
from .status import Status

log = logging.getLogger("bvs.control")

MAIN = "main"
_OK = Status.OK


@dataclass(eq=False)
class ModuleHandle:
    """A loaded module with its spec, pool and statistics."""

    spec: ModuleSpec
    instance: Module
    stats: ModuleStats
    pool: str = MAIN
    execute: Callable[[], Any] = field(init=False)

    def __post_init__(self) -> None:
        self.rebind()

    def rebind(self) -> None:
        """Cache the bound ``execute`` (again after a hot swap)."""
        self.execute = self.instance.execute


@dataclass(eq=False)
class Pool:
    name: str
    modules: list[ModuleHandle] = field(default_factory=list)
    thread: threading.Thread | None = None
    removed: bool = False


class Control:
    """Runs rounds over pools of modules. Used through :class:`bvs.BVS`."""

    def __init__(self, info: SystemInfo, min_round_time_ms: float = 0.0,
                 log_statistics: bool = False) -> None:
        self.info = info
        self.min_round_time = min_round_time_ms / 1000.0
        self.log_statistics = log_statistics
        self.pools: dict[str, Pool] = {MAIN: Pool(MAIN)}
        self.barrier = DynamicBarrier(1, self._between_rounds)
        self._cond = threading.Condition()
        self._drive_lock = threading.RLock()
        self._go_round = -1          # highest round number pool threads may start
        self._budget = 0             # rounds left in the current run (-1: unbounded)
        self._pause = False
        self.stop_requested = False  # a signal's stop: unlike pause, no drive() clears it
        self._terminating = False
        self._shutdown_drain: int | None = None
        self.stopped = False         # set when a SHUTDOWN drain finished
        self._pending: deque[tuple[Callable[[], Any], Future]] = deque()
        self._pending_mutex = threading.Lock()
        self._driving = False        # a drive() will still visit a barrier or its end
        self._driver = 0             # the thread running drive() (it may submit directly)
        self._to_unload: list[tuple[ModuleHandle, str]] = []
        self._cross_outputs: list = []
        self._round_start = 0.0
        self.on_unload: Callable[[ModuleHandle, str], None] | None = None
        self._retired: list[threading.Thread] = []

    # -- pools ----------------------------------------------------------------

    def add(self, handle: ModuleHandle) -> None:
        """Add a module to its pool (creating the pool). Call between rounds."""
        pool = self.pools.get(handle.pool)
        if pool is None:
            pool = self.pools[handle.pool] = Pool(handle.pool)
        pool.modules.append(handle)
        if pool.name != MAIN and pool.thread is None:
            self._start_thread(pool)

    def remove(self, handle: ModuleHandle) -> None:
        """Remove a module; an empty pool other than main ends its thread."""
        pool = self.pools.get(handle.pool)
        if pool is None or handle not in pool.modules:
            return
        pool.modules.remove(handle)
        if not pool.modules and pool.name != MAIN:
            pool.removed = True
            del self.pools[pool.name]
            self.info.pools.pop(pool.name, None)
            if pool.thread is not None:
                self._retired.append(pool.thread)  # joined by terminate()
            self.barrier.parties -= 1
            with self._cond:
                self._cond.notify_all()

    def _start_thread(self, pool: Pool) -> None:
        first_round = self.info.round
        t = threading.Thread(target=self._pool_loop, args=(pool, first_round),
                             name=f"bvs-pool-{pool.name}", daemon=True)
        pool.thread = t
        self.barrier.parties += 1
        t.start()

    def handles(self) -> list[ModuleHandle]:
        return [h for p in self.pools.values() for h in p.modules]

    def refresh_data_flow(self) -> None:
        """Mark each input as same-pool or cross-pool; list outputs to commit."""
        cross = {}
        for h in self.handles():
            for port in h.instance.inputs.values():
                src = port.source
                port.cross_pool = src is not None and src.module is not None and \
                    self._pool_of(src.module) != h.pool
                if port.cross_pool:
                    cross[id(src)] = src
                    src.commit()
        self._cross_outputs = list(cross.values())

    def _pool_of(self, module: Module) -> str | None:
        for h in self.handles():
            if h.instance is module:
                return h.pool
        return None

    # -- running --------------------------------------------------------------

    def _run_pool(self, pool: Pool) -> None:
        t0 = time.perf_counter()
        clock = time.perf_counter
        account = self._account
        for h in pool.modules:
            ts = clock()
            try:
                status = h.execute()
            except (Exception, SystemExit):  # sys.exit() in a module must not end a pool
                # thread (the barrier would wait for it forever) nor the process
                account(h, ts)
                self._on_exception(h)
                continue
            account(h, ts)
            if status is not None and status is not _OK:
                self._on_status(h, status)
        self.info.pools[pool.name] = (time.perf_counter() - t0) * 1000.0

    @staticmethod
    def _account(h: ModuleHandle, started: float) -> None:
        """Record the duration of one execute() that began at ``started``."""
        s = h.stats
        s.last_ms = ms = (time.perf_counter() - started) * 1000.0
        s.total_ms += ms
        s.rounds += 1

    def _on_status(self, h: ModuleHandle, status: Any) -> None:
        s = h.stats
        try:
            # Not `status == ...` on the raw value: an array returned by mistake
            # would raise here, in a pool thread, and hang the barrier.
            status = Status(status)
        except (ValueError, TypeError):
            s.fail += 1
            h.instance.log.error("execute() returned %s, not a bvs.Status",
                                 type(status).__name__ if hasattr(status, "__len__")
                                 else repr(status))
            return
        if status == Status.OK:
            return
        if status == Status.NOINPUT:
            s.noinput += 1
            h.instance.log.debug("no input in round %d", self.info.round)
        elif status == Status.FAIL:
            s.fail += 1
            h.instance.log.warning("FAIL in round %d: %s", self.info.round,
                                   h.instance.last_message or "(no message)")
            h.instance.last_message = ""  # a later bare FAIL must not repeat this message
        elif status == Status.WAIT:
            s.wait += 1
        elif status == Status.DONE:
            self._to_unload.append((h, "DONE"))
        elif status == Status.SHUTDOWN:
            self.request_shutdown(h.spec.id)

    def _on_exception(self, h: ModuleHandle) -> None:
        h.stats.exceptions += 1
        policy = getattr(h.instance, "onError", "skip")
        h.instance.log.error("exception in execute() (round %d, onError=%s):\n%s",
                             self.info.round, policy, traceback.format_exc().rstrip())
        if policy == "unload":
            self._to_unload.append((h, "exception"))
        elif policy == "shutdown":
            self.request_shutdown(h.spec.id)

    def request_shutdown(self, by: str = "client") -> None:
        """Start the SHUTDOWN drain (a no-op while one is running)."""
        if self._shutdown_drain is None:
            busy = max(1, sum(1 for p in self.pools.values() if p.modules))
            # Counted down at the end of every round, this one included: so the
            # system runs `busy` further rounds after the one that asked.
            self._shutdown_drain = busy + 1
            log.info("shutdown requested by %s: draining %d more round(s)", by, busy)

    def _pool_loop(self, pool: Pool, round_no: int) -> None:
        cond = self._cond
        while True:
            if self._go_round < round_no:
                with cond:
                    while (self._go_round < round_no and not self._terminating
                           and not pool.removed):
                        cond.wait()
            if self._terminating or pool.removed:
                return
            self._run_pool(pool)
            try:
                self.barrier.wait()
            except BarrierAborted:
                return
            if pool.removed:
                return
            round_no += 1

    def _between_rounds(self) -> None:
        """Barrier action: everything that happens between two rounds."""
        try:
            for out in self._cross_outputs:
                out.committed = (out.value, out.version)
            info = self.info
            now = time.perf_counter()
            if self.min_round_time > 0:
                rest = self.min_round_time - (now - self._round_start)
                if rest > 0:
                    time.sleep(rest)
                    now = time.perf_counter()
            info.update_round(now - self._round_start)
            if self.log_statistics:
                log.info(info.stats_line())
            info.round += 1
            changed = False
            if self._to_unload:
                for h, why in self._to_unload:
                    if self.on_unload is not None:
                        self.on_unload(h, why)
                self._to_unload.clear()
                changed = True
            while self._pending:
                changed = True
                _run_command(*self._pending.popleft())
            if changed:
                self.refresh_data_flow()
            if self._budget > 0:
                self._budget -= 1
            cont = self._budget != 0 and not self._pause and not self.stop_requested
            if self._shutdown_drain is not None:
                self._shutdown_drain -= 1
                if self._shutdown_drain <= 0:
                    self.stopped = True
                    cont = False
            if cont:
                if changed:
                    # A pool thread started by a command in this action may already
                    # wait on the condition for its first round: wake it.
                    with self._cond:
                        self._go_round = info.round
                        self._cond.notify_all()
                else:
                    self._go_round = info.round
            self._continue = cont
            self._round_start = time.perf_counter()
        except BaseException:
            log.error("internal error between rounds; pausing:\n%s", traceback.format_exc())
            self._continue = False

    def drive(self, rounds: int = -1) -> int:
        """Run ``rounds`` rounds (-1: until paused or stopped) in the calling thread.

        Returns the number of rounds run.
        """
        with self._drive_lock:
            if self.stopped or self._terminating or self.stop_requested or rounds == 0:
                return 0
            self._apply_pending_now()
            self._pause = False
            self._budget = rounds
            start_round = self.info.round
            self._round_start = time.perf_counter()
            with self._cond:
                self._go_round = self.info.round
                self._cond.notify_all()
            main = self.pools[MAIN]
            barrier = self.barrier
            self._continue = True
            with self._pending_mutex:
                self._driving = True
                self._driver = threading.get_ident()
            try:
                while self._continue:
                    self._run_pool(main)
                    try:
                        barrier.wait()  # the last party to arrive runs the action
                    except BarrierAborted:
                        break
            finally:
                with self._pending_mutex:
                    self._driving = False
                # Commands queued after the last barrier of this run: apply them now.
                self._apply_pending_now()
            return self.info.round - start_round

    def pause(self) -> None:
        """Stop after the current round (thread-safe)."""
        self._pause = True

    def submit(self, fn: Callable[[], Any]) -> Future:
        """Run ``fn`` between rounds: now if the system is idle, else at the next barrier."""
        fut: Future = Future()
        with self._pending_mutex:
            if self._driving and self._driver != threading.get_ident():
                # The running drive() applies it at its next barrier, or as it ends.
                self._pending.append((fn, fut))
                return fut
        # Idle: wait for the lock (another command, or a drive() finishing up).
        with self._drive_lock:
            _run_command(fn, fut)
            self.refresh_data_flow()
        return fut

    def _apply_pending_now(self) -> None:
        while self._pending:
            _run_command(*self._pending.popleft())
        self.refresh_data_flow()

    @property
    def busy(self) -> bool:
        """True while some thread is running rounds."""
        return self._driving

    def terminate(self) -> None:
        """End every pool thread. The caller must not be driving rounds."""
        self._terminating = True
        self._pause = True
        with self._drive_lock:
            with self._cond:
                self._cond.notify_all()
            self.barrier.abort()
            threads = [p.thread for p in self.pools.values() if p.thread is not None]
            for t in threads + self._retired:
                if t is not threading.current_thread():
                    t.join(timeout=5)


def _run_command(fn: Callable[[], Any], fut: Future) -> None:
    """Run a queued command and put its result (or exception) into its future."""
    if fut.set_running_or_notify_cancel():
        try:
            fut.set_result(fn())
        except BaseException as exc:
            fut.set_exception(exc)
