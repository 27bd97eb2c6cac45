"""System information (thesis 3.2.6): round counter, timings and counters.

Modules read it through ``self.info``; clients through ``BVS.info``. Only the
control writes it, between rounds or from the thread that owns an entry.
"""

from __future__ import annotations

import threading
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any

from .text import plural


@dataclass
class ModuleStats:
    """Counters and the last duration of one module."""

    pool: str | None = None
    library: str = ""
    last_ms: float = 0.0
    total_ms: float = 0.0
    rounds: int = 0
    noinput: int = 0
    fail: int = 0
    wait: int = 0
    exceptions: int = 0
    overtime: int = 0

    def as_dict(self) -> dict[str, Any]:
        return dict(vars(self))


@dataclass
class FaultTally:
    """Faults of a whole run, kept across unloads; they make a run end non-zero.

    Attributes
    ----------
    exceptions, faults, overtime : Counter
        By module id: exceptions raised in execute(), faults reported with
        :meth:`bvs.Module.fault`, execute() calls over ``maxExecuteTime``.
    setup_failures : dict
        Module id to the one-line message of its failed setup (or constructor).
    abandoned : dict
        Module id to the seconds it had spent in execute() when quit left it behind.
    internal : int
        Internal errors between rounds.
    """

    exceptions: Counter = field(default_factory=Counter)
    faults: Counter = field(default_factory=Counter)
    overtime: Counter = field(default_factory=Counter)
    setup_failures: dict[str, str] = field(default_factory=dict)
    abandoned: dict[str, float] = field(default_factory=dict)
    internal: int = 0
    _lock: Any = field(default_factory=threading.Lock, repr=False, compare=False)

    def count(self, kind: str, module_id: str) -> None:
        """Add one to counter ``kind`` (exceptions, faults, overtime) of ``module_id``."""
        with self._lock:
            getattr(self, kind)[module_id] += 1

    def __bool__(self) -> bool:
        return bool(self.exceptions or self.faults or self.overtime or self.setup_failures
                    or self.abandoned or self.internal)


@dataclass
class SystemInfo:
    """What the framework knows about itself, updated every round.

    Attributes
    ----------
    round : int
        Number of the round being run (the first round is 0).
    last_round_ms : float
        Duration of the previous round.
    fps : float
        Rounds per second, exponentially smoothed (factor ``smoothing``).
    modules : dict
        ``ModuleStats`` by module id.
    pools : dict
        Last duration in ms by pool name (``"main"`` for the main pool).
    config : Config
        The system config.
    tally : FaultTally
        Exceptions, reported faults and setup failures of the whole run.
    """

    round: int = 0
    last_round_ms: float = 0.0
    fps: float = 0.0
    smoothing: float = 0.1
    modules: dict[str, ModuleStats] = field(default_factory=dict)
    pools: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    config: Any = None
    tally: FaultTally = field(default_factory=FaultTally)

    def report_fault(self, module_id: str, message: str) -> None:
        """Count a fault a module reported (see :meth:`bvs.Module.fault`)."""
        self.tally.count("faults", module_id)

    def update_round(self, duration_s: float) -> None:
        self.last_round_ms = duration_s * 1000.0
        if duration_s > 0:
            rate = 1.0 / duration_s
            self.fps = rate if self.fps == 0 else (
                self.fps + self.smoothing * (rate - self.fps))

    def as_dict(self) -> dict[str, Any]:
        return {"round": self.round, "last_round_ms": self.last_round_ms, "fps": self.fps,
                "pools": dict(self.pools),
                "modules": {k: v.as_dict() for k, v in self.modules.items()}}

    def stats_line(self) -> str:
        """One line in the original's format: ``Stats[round]: total, [P]pools, [M]modules``."""
        pools = " ".join(f"[P]{k}={v:.3f}" for k, v in self.pools.items())
        mods = " ".join(f"[M]{k}={v.last_ms:.3f}" for k, v in self.modules.items())
        return f"Stats[{self.round}]: {self.last_round_ms:.3f}ms {pools} {mods}"


#: How a run ended (``RunSummary.ended_by``), in the words of the summary line.
_ENDED = {"round limit": "stopped at the round limit", "paused": "paused",
          "not run": "not started", "running": "still running",
          "internal error": "paused by an internal error", "quit": "quit"}


@dataclass
class RunSummary:
    """The outcome of a run (:meth:`bvs.BVS.outcome`): rounds, why it ended, faults.

    Attributes
    ----------
    rounds : int
        Rounds run since the system started.
    ended_by : str
        ``"SHUTDOWN"``, ``"round limit"``, ``"paused"``, a signal name such as
        ``"SIGTERM"``, ``"quit"``, ``"internal error"``, ``"running"`` or ``"not run"``.
    shutdown_by : str or None
        Id of the module (or ``"client"``) that asked for SHUTDOWN.
    shutdown_by_error : bool
        The SHUTDOWN came from ``onError = shutdown`` (or an overrun), not a status.
    exceptions, faults, overtime : dict
        Counts by module id (see :class:`FaultTally`).
    setup_failures : dict
        Module id to the message of its failed setup.
    abandoned : dict
        Module id to the seconds it was in execute() when quit left it behind.
    internal_errors : int
        Internal errors between rounds.
    """

    rounds: int
    ended_by: str
    shutdown_by: str | None = None
    shutdown_by_error: bool = False
    exceptions: dict[str, int] = field(default_factory=dict)
    faults: dict[str, int] = field(default_factory=dict)
    overtime: dict[str, int] = field(default_factory=dict)
    setup_failures: dict[str, str] = field(default_factory=dict)
    abandoned: dict[str, float] = field(default_factory=dict)
    internal_errors: int = 0

    @property
    def ok(self) -> bool:
        """True when nothing went wrong: ``bvs run`` exits 0 exactly then."""
        return not (self.exceptions or self.faults or self.overtime or self.setup_failures
                    or self.abandoned or self.internal_errors or self.shutdown_by_error)

    @property
    def exit_code(self) -> int:
        """0 for a clean run, 1 otherwise."""
        return 0 if self.ok else 1

    def problems(self) -> list[str]:
        """One phrase per kind of fault, e.g. ``"2 module exceptions (calib: 2)"``."""
        def counts(c: dict[str, int]) -> str:
            return ", ".join(f"{k}: {v}" for k, v in c.items())

        out = [f"{plural(sum(c.values()), word)}{after} ({counts(c)})" for c, word, after in (
            (self.exceptions, "module exception", ""),
            (self.overtime, "execute() call", " over maxExecuteTime"),
            (self.faults, "reported fault", "")) if c]
        if self.setup_failures:
            out.append(f"{plural(len(self.setup_failures), 'setup failure')} "
                       f"({', '.join(self.setup_failures)})")
        for mid, seconds in self.abandoned.items():
            out.append(f"module {mid} abandoned in execute() after {seconds:.1f} s")
        if self.internal_errors:
            out.append(plural(self.internal_errors, "internal error"))
        return out

    def line(self) -> str:
        """The one-line summary, e.g. ``bvs: 120 rounds run, stopped by SHUTDOWN from
        calib (onError) after 2 module exceptions (calib: 2)``."""
        if self.ended_by == "SHUTDOWN":
            how = "stopped by SHUTDOWN"
            if self.shutdown_by:
                how += f" from {self.shutdown_by}" + (" (onError)" if self.shutdown_by_error
                                                      else "")
        else:
            how = _ENDED.get(self.ended_by, f"stopped by {self.ended_by}")
        text = f"bvs: {self.rounds} round{'' if self.rounds == 1 else 's'} run, {how}"
        problems = self.problems()
        return text + (" after " + ", ".join(problems) if problems else "")
