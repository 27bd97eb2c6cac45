"""System information (thesis 3.2.6): round counter, timings and counters.

Modules read it through ``self.info``; clients through ``BVS.info``. Only the
control writes it, between rounds or from the thread that owns an entry.
"""

from __future__ import annotations

import threading
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any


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
