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

The run state is one :class:`RunState`; every change goes through
:meth:`Control._to`, which refuses a transition the table ``TRANSITIONS`` does
not list.
"""

from __future__ import annotations

import enum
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


class RunState(enum.Enum):
    """Where the control is between and during rounds.

    ``IDLE``
        No rounds run; ``drive()`` may start some. Commands apply at once.
    ``RUNNING``
        Rounds run until the budget is spent, a pause or a stop.
    ``PAUSING``
        The round in progress is the last of this run (pause or stop requested).
    ``DRAINING``
        A SHUTDOWN was requested: the system runs one further round per pool
        so that data in flight reaches the last module, then stops.
    ``STOPPED``
        No module runs any more (drain finished, stop requested, terminated).
    """

    IDLE = "idle"
    RUNNING = "running"
    PAUSING = "pausing"
    DRAINING = "draining"
    STOPPED = "stopped"


IDLE, RUNNING, PAUSING, DRAINING, STOPPED = (RunState.IDLE, RunState.RUNNING, RunState.PAUSING,
                                             RunState.DRAINING, RunState.STOPPED)

#: The allowed transitions. A drive() ends in IDLE or STOPPED; a drain interrupted by
#: a pause or a round budget resumes as DRAINING on the next drive().
TRANSITIONS: dict[RunState, frozenset[RunState]] = {
    IDLE: frozenset({RUNNING, DRAINING, STOPPED}),
    RUNNING: frozenset({PAUSING, DRAINING, IDLE, STOPPED}),
    DRAINING: frozenset({PAUSING, IDLE, STOPPED}),
    PAUSING: frozenset({IDLE, STOPPED}),
    STOPPED: frozenset(),
}
_ROUNDS_GO = (RUNNING, DRAINING)


@dataclass(eq=False)
class ModuleHandle:
    """A loaded module with its spec, pool and statistics."""

    spec: ModuleSpec
    instance: Module
    stats: ModuleStats
    pool: str = MAIN
    execute: Callable[[], Any] = field(init=False)
    #: perf_counter() when the running execute() began; 0.0 outside execute().
    started: float = field(default=0.0, init=False)
    #: maxExecuteTime in ms (0: no limit), cached like ``execute``.
    max_ms: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        self.rebind()

    def rebind(self) -> None:
        """Cache the bound ``execute`` and the time limit (again after a hot swap or set)."""
        self.execute = self.instance.execute
        self.max_ms = float(getattr(self.instance, "maxExecuteTime", 0.0) or 0.0)

    def in_execute_s(self, now: float | None = None) -> float | None:
        """Seconds this module has been in execute(), or None when it is not in it."""
        started = self.started
        if not started:
            return None
        return (time.perf_counter() if now is None else now) - started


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
        self.tally = info.tally
        self.min_round_time = min_round_time_ms / 1000.0
        self.log_statistics = log_statistics
        self.pools: dict[str, Pool] = {MAIN: Pool(MAIN)}
        self.barrier = DynamicBarrier(1, self._between_rounds)
        self._cond = threading.Condition()
        self._drive_lock = threading.RLock()
        # Reentrant: a signal handler in the driving thread may ask for a stop mid-transition.
        self._state_lock = threading.RLock()
        self._state = IDLE
        self._go_round = -1          # highest round number pool threads may start
        self._budget = 0             # rounds left in the current run (-1: unbounded)
        self._drain_left: int | None = None  # rounds the SHUTDOWN drain still runs
        #: Why the system stops or stopped for good ("SHUTDOWN", "SIGTERM", "quit", ...);
        #: set before the state reaches STOPPED, so a stop asked for mid-round is not lost.
        self.stop_reason: str | None = None
        #: Why the latest run ended ("round limit", "paused", "SHUTDOWN", ...).
        self.ended_by: str | None = None
        self.shutdown_by: str | None = None     # who asked for SHUTDOWN
        self.shutdown_by_error = False          # ... through onError = shutdown
        self._pending: deque[tuple[Callable[[], Any], Future]] = deque()
        self._pending_mutex = threading.Lock()
        self._driver: int | None = None  # ident of the thread in drive() (may submit directly)
        self._to_unload: list[tuple[ModuleHandle, str]] = []
        self._cross_outputs: list = []
        self._round_start = 0.0
        self.on_unload: Callable[[ModuleHandle, str], None] | None = None
        self._retired: list[threading.Thread] = []
        #: Called between rounds right after the cross-pool commit, with no pool running:
        #: how :class:`bvs.tap.Tap` observers read committed values. Change it only from a
        #: command (:meth:`submit`); a callable must be quick and must not raise.
        self.observers: list[Callable[[], None]] = []

    # -- state ----------------------------------------------------------------

    @property
    def state(self) -> RunState:
        """The current :class:`RunState`."""
        return self._state

    def _to(self, new: RunState) -> None:
        """Change the run state; call with ``_state_lock`` held."""
        old = self._state
        if new is old:
            return
        if new not in TRANSITIONS[old]:
            raise RuntimeError(f"run state {old.value} cannot become {new.value}")
        self._state = new
        log.debug("run state %s -> %s", old.value, new.value)

    @property
    def stopped(self) -> bool:
        """True once no module runs any more (SHUTDOWN drained, stop requested, terminated)."""
        return self._state is STOPPED

    @property
    def _continue(self) -> bool:
        """Whether the round after the latest barrier starts (the barrier action decides)."""
        return self._go_round == self.info.round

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
                # Still inside the barrier when removed between rounds: joined later,
                # by _drop_finished_threads() or terminate().
                self._retired.append(pool.thread)
                pool.thread = None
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

    def in_execute(self, min_s: float = 0.0) -> list[tuple[str, float]]:
        """``(module id, seconds)`` of the modules now in execute(), longest first."""
        now = time.perf_counter()
        # Snapshots: called from other threads while the barrier action may change pools.
        handles = [h for p in list(self.pools.values()) for h in list(p.modules)]
        found = [(h.spec.id, s) for h in handles
                 if (s := h.in_execute_s(now)) is not None and s >= min_s]
        return sorted(found, key=lambda x: -x[1])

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
            if self._state is STOPPED:  # terminated while a module was stuck: no more code
                break
            h.started = ts = clock()
            try:
                status = h.execute()
            except (Exception, SystemExit):  # sys.exit() in a module must not end a pool
                # thread (the barrier would wait for it forever) nor the process
                h.started = 0.0
                account(h, ts)
                self._on_exception(h)
                continue
            except BaseException:  # KeyboardInterrupt: not the module's fault, and it has
                h.started = 0.0    # left execute() all the same
                raise
            h.started = 0.0
            ms = account(h, ts)
            if h.max_ms and ms > h.max_ms:
                self._on_overtime(h, ms)
            if status is not None and status is not _OK:
                self._on_status(h, status)
        self.info.pools[pool.name] = (time.perf_counter() - t0) * 1000.0

    @staticmethod
    def _account(h: ModuleHandle, started: float) -> float:
        """Record the duration of one execute() that began at ``started``; return it in ms."""
        s = h.stats
        s.last_ms = ms = (time.perf_counter() - started) * 1000.0
        s.total_ms += ms
        s.rounds += 1
        return ms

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
        self.tally.count("exceptions", h.spec.id)
        policy = getattr(h.instance, "onError", "skip")
        h.instance.log.error("exception in execute() (round %d, onError=%s):\n%s",
                             self.info.round, policy, traceback.format_exc().rstrip())
        self._apply_policy(h, policy, "exception")

    def _on_overtime(self, h: ModuleHandle, ms: float) -> None:
        h.stats.overtime += 1
        self.tally.count("overtime", h.spec.id)
        policy = getattr(h.instance, "onError", "skip")
        h.instance.log.warning("execute() took %.1f ms in round %d, over maxExecuteTime = "
                               "%g ms (onError=%s)", ms, self.info.round, h.max_ms, policy)
        self._apply_policy(h, policy, "over maxExecuteTime")

    def _apply_policy(self, h: ModuleHandle, policy: str, why: str) -> None:
        if policy == "unload":
            self._to_unload.append((h, why))
        elif policy == "shutdown":
            self.request_shutdown(h.spec.id, error=True)

    def request_shutdown(self, by: str = "client", error: bool = False) -> None:
        """Start the SHUTDOWN drain (a no-op while one is running)."""
        with self._state_lock:
            if self._drain_left is not None or self._state is STOPPED:
                return
            busy = max(1, sum(1 for p in self.pools.values() if p.modules))
            # Counted down at the end of every round, this one included: so the
            # system runs `busy` further rounds after the one that asked.
            self._drain_left = busy + 1
            self.shutdown_by, self.shutdown_by_error = by, error
            if self._state is RUNNING:
                self._to(DRAINING)
        log.info("shutdown requested by %s: draining %d more round(s)", by, busy)

    def _pool_loop(self, pool: Pool, round_no: int) -> None:
        cond = self._cond
        while True:
            if self._go_round < round_no:
                with cond:
                    while (self._go_round < round_no and self._state is not STOPPED
                           and not pool.removed):
                        cond.wait()
            if self._state is STOPPED or pool.removed:
                return
            self._run_pool(pool)
            try:
                self.barrier.wait()
            except BarrierAborted:
                return
            if pool.removed:
                return
            round_no += 1

    # -- between rounds: the barrier action, in small steps ---------------------

    def _between_rounds(self) -> None:
        """Barrier action: everything that happens between two rounds."""
        try:
            self._commit_cross_pool_outputs()
            self._notify_observers()
            self._close_round()
            changed = self._unload_finished()
            changed = self._apply_commands() or changed
            if changed:
                self.refresh_data_flow()
            self._drop_finished_threads()
            if self._decide_next_round():
                self._release_next_round(wake=changed)
            self._round_start = time.perf_counter()
        except BaseException:
            log.error("internal error between rounds; pausing:\n%s", traceback.format_exc())
            self.tally.internal += 1
            self.ended_by = "internal error"
            self._go_round = -1  # no further round of this run
            with self._state_lock:
                if self._state is not STOPPED:
                    self._to(IDLE)

    def _commit_cross_pool_outputs(self) -> None:
        """Publish this round's values to readers in other pools."""
        for out in self._cross_outputs:
            out.committed = (out.value, out.version)

    def _notify_observers(self) -> None:
        """Let the taps (:mod:`bvs.tap`) read the values just committed."""
        for observe in self.observers:
            observe()

    def _close_round(self) -> None:
        """Keep the minimum round time, update the statistics, count the round."""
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

    def _unload_finished(self) -> bool:
        """Unload the modules that returned DONE or whose onError says unload."""
        if not self._to_unload:
            return False
        seen: set[int] = set()
        for h, why in self._to_unload:
            if id(h) not in seen and self.on_unload is not None:
                seen.add(id(h))
                self.on_unload(h, why)
        self._to_unload.clear()
        return True

    def _apply_commands(self) -> bool:
        """Run the commands queued during the round (load, unload, set, hotswap ...)."""
        changed = False
        while self._pending:
            changed = True
            _run_command(*self._pending.popleft())
        return changed

    def _drop_finished_threads(self) -> None:
        """Join and forget the threads of removed pools that have ended."""
        if self._retired:
            alive = []
            for t in self._retired:
                if t.is_alive():
                    alive.append(t)
                else:
                    t.join()
            self._retired = alive

    def _decide_next_round(self) -> bool:
        """Count the budget and the drain down and move the state; True: run another round."""
        if self._budget > 0:
            self._budget -= 1
        with self._state_lock:
            if self._drain_left is not None:
                self._drain_left -= 1
                if self._drain_left <= 0 and self.stop_reason is None:
                    self.stop_reason = "SHUTDOWN"
            if self.stop_reason is not None:
                self.ended_by = self.stop_reason
                self._to(STOPPED)
            elif self._state is PAUSING:
                self.ended_by = "paused"
                self._to(IDLE)
            elif self._budget == 0:
                self.ended_by = "round limit"
                self._to(IDLE)
            return self._state in _ROUNDS_GO

    def _release_next_round(self, wake: bool) -> None:
        """Let the pool threads start the next round."""
        if wake:
            # A pool thread started by a command in this action may already
            # wait on the condition for its first round: wake it.
            with self._cond:
                self._go_round = self.info.round
                self._cond.notify_all()
        else:
            self._go_round = self.info.round

    # -- driving --------------------------------------------------------------

    def _start_run(self, rounds: int) -> bool:
        """Move IDLE to RUNNING (or DRAINING); False when no round may run."""
        with self._state_lock:
            if self.stop_reason is not None and self._state is IDLE:
                self._to(STOPPED)
            if self._state is STOPPED or rounds == 0:
                return False
            self._to(DRAINING if self._drain_left is not None else RUNNING)
            self._budget = rounds
            self.ended_by = None
        return True

    def drive(self, rounds: int = -1) -> int:
        """Run ``rounds`` rounds (-1: until paused or stopped) in the calling thread.

        Returns the number of rounds run.
        """
        with self._drive_lock:
            if rounds == 0 or self._state is STOPPED or self.stop_reason is not None:
                self._start_run(0)  # a stop asked for while idle becomes STOPPED
                return 0
            self._apply_pending_now()
            if not self._start_run(rounds):
                return 0
            start_round = self.info.round
            self._round_start = time.perf_counter()
            with self._cond:
                self._go_round = self.info.round
                self._cond.notify_all()
            main = self.pools[MAIN]
            barrier = self.barrier
            with self._pending_mutex:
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
                    self._driver = None
                # Commands queued after the last barrier of this run: apply them now.
                self._apply_pending_now()
            return self.info.round - start_round

    def pause(self) -> None:
        """Stop after the current round (thread-safe)."""
        with self._state_lock:
            if self._state in _ROUNDS_GO:
                self._to(PAUSING)

    def request_stop(self, reason: str = "stop requested") -> None:
        """Stop after the current round and run no more rounds (safe in a signal handler).

        Unlike :meth:`pause`, a request made just before a run starts is not lost.
        """
        if self.stop_reason is None:
            self.stop_reason = reason  # first: the barrier action reads it, lock or not
        with self._state_lock:
            if self._state is IDLE:
                self.ended_by = reason
                self._to(STOPPED)
            elif self._state in _ROUNDS_GO:
                self._to(PAUSING)

    def submit(self, fn: Callable[[], Any]) -> Future:
        """Run ``fn`` between rounds: now if the system is idle, else at the next barrier."""
        fut: Future = Future()
        with self._pending_mutex:
            if self._driver is not None and self._driver != threading.get_ident():
                # The running drive() applies it at its next barrier, or as it ends.
                self._pending.append((fn, fut))
                return fut
        # Idle: wait for the lock (another command, or a drive() finishing up).
        with self._drive_lock:
            _run_command(fn, fut)
            self.refresh_data_flow()
            self._drop_finished_threads()
        return fut

    def _apply_pending_now(self) -> None:
        while self._pending:
            _run_command(*self._pending.popleft())
        self.refresh_data_flow()

    @property
    def busy(self) -> bool:
        """True while some thread is running rounds."""
        return self._driver is not None

    def terminate(self, abandon: bool = False, timeout: float = 5.0) -> list[str]:
        """End every pool thread; no module runs afterwards.

        The caller must not be driving rounds. With ``abandon`` a thread stuck in a
        module's execute() is left behind (it ends, if ever, when execute returns).
        Returns the ids of the modules left in execute().
        """
        if self.stop_reason is None:
            self.stop_reason = "quit"
        stuck = [mid for mid, _ in self.in_execute()] if abandon else []
        with self._state_lock:
            self._to(STOPPED)
        locked = self._drive_lock.acquire(timeout=-1 if not abandon else 0.5)
        try:
            with self._cond:
                self._cond.notify_all()
            self.barrier.abort()
            threads = [p.thread for p in self.pools.values() if p.thread is not None]
            deadline = time.monotonic() + timeout
            for t in threads + self._retired:
                if t is not threading.current_thread():
                    t.join(timeout=max(0.0, deadline - time.monotonic()) if not abandon
                           else 0.2)
            self._retired = [t for t in self._retired if t.is_alive()]
        finally:
            if locked:
                self._drive_lock.release()
        return stuck


def _run_command(fn: Callable[[], Any], fut: Future) -> None:
    """Run a queued command and put its result (or exception) into its future."""
    if fut.set_running_or_notify_cancel():
        try:
            fut.set_result(fn())
        except BaseException as exc:
            fut.set_exception(exc)
