"""Observing a running system from outside the rounds: taps and the JSON description.

A :class:`Tap` watches one output of one module (``system.tap("elas", "outL")``). It
reads the value that output *committed*, like a reader in another pool would: between
two rounds, while no pool runs, the control calls every tap (``Control.observers``),
and the tap keeps a reference to the output's live slot -- value, sequence number and
metadata as one tuple. No value is copied on the round thread (the numpy arrays sent are
read-only already), no connection, reader or cross-pool flag changes, so the data flow
and the results are the same with and without taps. Taps are attached and removed as
commands (:meth:`bvs.control.Control.submit`), i.e. between rounds.

Any thread may then read :meth:`Tap.latest` or block in :meth:`Tap.wait_next`; that is
where the costly work (rendering, encoding, saving) belongs: the GUI
(:mod:`bvs.web.gui`), a notebook or a script.

:func:`describe_system` is the JSON-able description of a system that
:meth:`bvs.BVS.system_description` returns (graph, pools, options, statistics).
"""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING, Any, NamedTuple

from .connector import type_name
from .errors import BVSError
from .suggest import did_you_mean

if TYPE_CHECKING:
    from .connector import Meta, OutputPort
    from .framework import BVS

__all__ = ["Sample", "Tap", "TapTimeout", "describe_system"]


class TapTimeout(BVSError):
    """A tap could not be attached in time: a module is still in execute()."""


class Sample(NamedTuple):
    """One committed value of a tapped output."""

    round: int
    """Round the value was sent in."""
    value: Any
    """The value itself (the object the module sent; arrays are read-only)."""
    seq: int
    """Sequence number of the value on its output (1, 2, ...)."""
    stamp: int | None
    """Capture stamp in ns since the Unix epoch (see :class:`bvs.connector.Meta`)."""


_EMPTY = (None, None)


class Tap:
    """An observer of one output's committed values; make it with :meth:`bvs.BVS.tap`.

    Parameters
    ----------
    system : BVS
        The system.
    module_id, output : str
        The module and the name of its output connector.
    timeout : float, optional
        Seconds to wait for the attachment (it happens between rounds; a module stuck
        in execute() delays it). None waits as long as it takes.

    Examples
    --------
    >>> import bvs
    >>> text = '''
    ... [bvs]
    ... modules = counter(Counter)
    ... '''
    >>> with bvs.BVS(config=bvs.Config.from_string(text), log=False) as system:
    ...     tap = system.tap("counter", "out")
    ...     _ = system.step(3)
    ...     tap.latest()
    (2, 2)
    """

    def __init__(self, system: BVS, module_id: str, output: str,
                 timeout: float | None = 10.0) -> None:
        instance = system.module(module_id)  # BVSError naming the loaded modules
        port = instance.outputs.get(output)
        if port is None:
            raise BVSError(f"module {module_id!r} has no output {output!r}; outputs: "
                           f"{', '.join(instance.outputs) or 'none'}"
                           f"{did_you_mean(output, list(instance.outputs))}")
        self.system = system
        self.module_id = module_id
        self.output = output
        self.port: OutputPort = port
        self._control = system.control
        self._sample: Sample | None = None
        self._version = 0
        self._cond = threading.Condition()
        self._waiting = 0
        self.closed = False
        fut = self._control.submit(self._attach)
        try:
            fut.result(timeout)
        except TimeoutError:
            if fut.cancel():  # still queued: withdrawn, nothing attached
                stuck = ", ".join(m for m, _ in self._control.in_execute()) or "none"
                raise TapTimeout(f"tap {module_id}.{output}: not attached within "
                                 f"{timeout:g} s; modules in execute(): {stuck}") from None
            fut.result()      # it was being applied: attached after all

    # -- the round side: between rounds, no pool running ---------------------------------

    def _attach(self) -> None:
        self._capture()
        self._control.observers.append(self._capture)
        self.port.taps += 1  # Output.active: a module may build the output only when read

    def _detach(self) -> None:
        try:
            self._control.observers.remove(self._capture)
        except ValueError:
            return
        self.port.taps = max(0, self.port.taps - 1)

    def _capture(self) -> None:
        """Keep the output's current value (called by the control between rounds)."""
        port = self.port
        version = port.version
        if version == self._version:
            return
        self._version = version
        meta: Meta | None = port.meta
        rnd = meta.round if meta is not None else self._control.info.round
        self._sample = Sample(rnd, port.value, version, meta.stamp if meta is not None else None)
        if self._waiting:
            with self._cond:
                self._cond.notify_all()

    # -- the observer side: any thread ----------------------------------------------------

    def latest(self) -> tuple[int, Any] | tuple[None, None]:
        """``(round, value)`` of the last committed value; ``(None, None)`` before the first."""
        s = self._sample
        return _EMPTY if s is None else (s.round, s.value)

    def sample(self) -> Sample | None:
        """The last committed value with its round, sequence number and stamp (or None)."""
        return self._sample

    @property
    def seq(self) -> int:
        """Sequence number of the last committed value (0 before the first)."""
        s = self._sample
        return 0 if s is None else s.seq

    def wait_next(self, timeout: float | None = None, after: int | None = None) -> \
            tuple[int, Any] | None:
        """Wait for a value newer than the one now committed; return ``(round, value)``.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait at most (None: forever).
        after : int, optional
            Wait for a value with a sequence number above this one instead (e.g. the
            :attr:`seq` of the value the caller handled last); returns at once when the
            committed value is newer already.

        Returns
        -------
        tuple or None
            ``(round, value)``, or None on timeout or when the tap is closed.
        """
        s = self.sample_after(self.seq if after is None else after, timeout)
        return None if s is None else (s.round, s.value)

    def sample_after(self, seq: int, timeout: float | None = None) -> Sample | None:
        """The first committed :class:`Sample` with a sequence number above ``seq``, or
        None after ``timeout`` seconds or when the tap is closed."""
        with self._cond:
            self._waiting += 1
            try:
                ok = self._cond.wait_for(
                    lambda: self.closed or (self._sample is not None
                                            and self._sample.seq > seq), timeout)
            finally:
                self._waiting -= 1
        s = self._sample
        return s if ok and not self.closed and s is not None and s.seq > seq else None

    def close(self, timeout: float | None = 10.0) -> None:
        """Stop observing (between rounds); wakes every :meth:`wait_next`. Idempotent.

        Returns after ``timeout`` seconds at most; the detachment then happens at the next
        barrier (a module is stuck in execute())."""
        if self.closed:
            return
        self.closed = True
        with self._cond:
            self._cond.notify_all()
        if self._control.stopped and not self._control.busy:
            self._detach()
            return
        try:
            self._control.submit(self._detach).result(timeout)
        except TimeoutError:
            pass  # a module is stuck in execute(): the detach stays queued for the barrier

    def __enter__(self) -> Tap:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<Tap {self.module_id}.{self.output} seq={self.seq}>"


# -- the JSON description ---------------------------------------------------------------


def jsonable(value: Any, depth: int = 0) -> Any:
    """``value`` as JSON can carry it: numbers, strings, lists, dicts; others as ``str``."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if depth < 4 and isinstance(value, list | tuple | set | frozenset):
        return [jsonable(v, depth + 1) for v in value]
    if depth < 4 and isinstance(value, dict):
        return {str(k): jsonable(v, depth + 1) for k, v in value.items()}
    item = getattr(value, "item", None)  # numpy scalars
    if callable(item) and getattr(value, "ndim", 1) == 0:
        return jsonable(item(), depth + 1)
    return str(value)


def _option(opt: Any, value: Any) -> dict[str, Any]:
    return {"name": opt.name, "type": opt.type_name(), "value": jsonable(value),
            "default": jsonable(opt.default), "doc": opt.doc,
            "choices": jsonable(list(opt.choices)) if opt.choices else None,
            "mutable": bool(opt.mutable), "min": opt.min, "max": opt.max}


def describe_system(system: BVS) -> dict[str, Any]:
    """The system as JSON-able data: modules, connections, pools, options, statistics.

    Read from any thread while rounds run: it copies the containers it walks, and each
    number is one round's or the next's.

    Returns
    -------
    dict
        ``{"round", "state", "running", "stopped", "parallelism", "modules": [{"id",
        "library", "section", "pool", "inputs": {name: {"type", "doc", "source"}},
        "outputs": {name: {"type", "doc", "readers", "seq"}}, "options": [{"name",
        "type", "value", "default", "doc", "choices", "mutable", "min", "max"}]}],
        "connections": [{"from", "output", "to", "input", "cross_pool"}],
        "pools": {name: [module ids]}, "statistics": {...}}``.
    """
    info = system.info
    modules, connections = [], []
    pools: dict[str, list[str]] = {}
    for h in list(system.modules.values()):
        inst = h.instance
        inputs = {}
        for name, port in list(inst.inputs.items()):
            src = port.source
            source = f"{src.module.id}.{src.name}" if src is not None and src.module else None
            inputs[name] = {"type": type_name(port.type), "doc": port.doc, "source": source}
            if src is not None and src.module is not None:
                connections.append({"from": src.module.id, "output": src.name,
                                    "to": h.spec.id, "input": name,
                                    "cross_pool": bool(port.cross_pool)})
        outputs = {name: {"type": type_name(p.type), "doc": p.doc,
                          "readers": [f"{r.module.id}.{r.name}" for r in list(p.readers)
                                      if r.module is not None], "seq": p.version}
                   for name, p in list(inst.outputs.items())}
        options = [_option(o, inst.__dict__.get(o.attr, o.default))
                   for o in type(inst).declared_options()]
        modules.append({"id": h.spec.id, "library": h.spec.library, "section": inst.section,
                        "pool": h.pool, "inputs": inputs, "outputs": outputs,
                        "options": options})
        pools.setdefault(h.pool, []).append(h.spec.id)
    control = system.control
    return {"round": info.round, "state": control.state.value, "running": system.running,
            "stopped": system.stopped, "parallelism": system.parallelism,
            "modules": modules, "connections": connections, "pools": pools,
            "statistics": statistics(system)}


def statistics(system: BVS) -> dict[str, Any]:
    """Round, rounds per second, per-module and per-pool times and counters (JSON-able)."""
    info = system.info
    mods = {}
    for mid, s in list(info.modules.items()):
        d = s.as_dict()
        d["mean_ms"] = s.total_ms / s.rounds if s.rounds else 0.0
        mods[mid] = jsonable(d)
    slowest = max(mods, key=lambda m: mods[m]["last_ms"], default=None)
    tally = info.tally
    return {"round": info.round, "last_round_ms": info.last_round_ms, "fps": info.fps,
            "pools": {k: v for k, v in list(info.pools.items())}, "modules": mods,
            "slowest": slowest, "state": system.control.state.value,
            "running": system.running, "stopped": system.stopped,
            "in_execute": [[m, s] for m, s in system.in_execute(0.5)],
            "faults": {"exceptions": dict(tally.exceptions), "faults": dict(tally.faults),
                       "overtime": dict(tally.overtime), "internal": tally.internal}}
