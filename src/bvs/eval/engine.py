"""The one task engine of ``bvs eval`` and ``bvs sweep``: independent tasks on Dask.

A task is a picklable ``(function, args)`` pair, e.g. one labelled frame at one setting
(:func:`bvs.eval.frame.evaluate_frame`). :func:`run_tasks` runs a list of them

- in this process, one after the other, when ``workers <= 1`` (or there is one task) and
  no cluster is named: no Dask start-up for small work, and the same code path in tests;
- on a local Dask cluster (``distributed.LocalCluster``: ``workers`` processes of one
  thread each, on the loopback interface, no dashboard), started and closed here;
- on an existing cluster: ``scheduler="tcp://HOST:PORT"`` or a ``distributed.Client``.

The tasks' files (dataset, per-frame cache) must then lie on a path every worker sees
under the same name: callers pass absolute paths. The per-frame cache is what makes a
rerun, or a run after an interruption, resume: each finished task has written its entry.

With ``keep_going`` a failed task becomes a :class:`TaskFailure` naming its label (frame,
parameters) and the others go on; without it the first failure is raised as it was (a
:class:`bvs.dataset.DatasetError` naming the frame, say) after the rest are cancelled.
One tqdm bar counts every task.
"""

from __future__ import annotations

import contextlib
import logging
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError

__all__ = ["TaskFailure", "cluster", "run_tasks", "session"]

log = logging.getLogger("bvs.eval")


@dataclass
class TaskFailure:
    """A task that raised: its position, its label (e.g. ``video``, ``frame``, ``params``)
    and the error as ``"Type: message"`` (``detail``: the traceback)."""

    index: int
    label: dict[str, Any]
    error: str
    detail: str = field(default="", repr=False)

    def describe(self) -> str:
        """One line: the label's fields, then the error."""
        where = ", ".join(f"{k} {_text(v)}" for k, v in self.label.items())
        return f"{where}: {self.error}" if where else self.error


def _text(value: Any) -> str:
    if isinstance(value, dict):
        return " ".join(f"{k}={v}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return " ".join(str(v) for v in value)
    return str(value)


def _error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def loopback_cluster_options(**overrides: Any) -> dict[str, Any]:
    """Keyword arguments of ``distributed.LocalCluster`` for a cluster on loopback only:
    worker processes of one thread, no dashboard, and the scheduler's HTTP routes (health)
    on a free loopback port instead of 8787 on every interface.

    Examples
    --------
    >>> loopback_cluster_options(processes=False)["host"]
    '127.0.0.1'
    """
    options: dict[str, Any] = dict(
        threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
        silence_logs=logging.WARNING)
    options.update(overrides)
    return options


@contextlib.contextmanager
def cluster(workers: int = 1, scheduler: str | None = None,
            client: Any = None) -> Iterator[Any]:
    """A ``distributed.Client``: ``client`` as given, one connected to ``scheduler``, or
    one on a local cluster of ``workers`` processes started here (closed on exit).

    Parameters
    ----------
    workers : int
        Processes of the local cluster (one thread each).
    scheduler : str, optional
        Address of a running scheduler, ``tcp://HOST:PORT``.
    client : distributed.Client, optional
        An open client; used as is and left open.
    """
    if client is not None:
        yield client
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:   # a dependency, but name it if an install lacks it
        raise ConfigError(f"bvs.eval.engine: Dask is missing ({exc}); pip install "
                          "'dask[distributed]'") from None
    if scheduler:
        if "://" not in scheduler:
            raise ConfigError(f"--scheduler {scheduler!r}: expected tcp://HOST:PORT")
        try:
            c = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        try:
            yield c
        finally:
            c.close()
        return
    local = LocalCluster(n_workers=max(1, int(workers)), **loopback_cluster_options())
    try:
        c = Client(local)
        try:
            yield c
        finally:
            c.close()
    finally:
        local.close()


@contextlib.contextmanager
def session(workers: int = 1, scheduler: str | None = None,
            client: Any = None) -> Iterator[Any]:
    """One cluster for several :func:`run_tasks` calls (the detectors of a comparison):
    a client as :func:`cluster` makes it, or None when the calls run in this process
    (``workers <= 1`` and no cluster named)."""
    if client is None and not scheduler and workers <= 1:
        yield None
        return
    with cluster(workers, scheduler, client) as c:
        yield c


def run_tasks(fn: Callable[..., Any], jobs: Sequence[tuple], *,
              labels: Sequence[dict[str, Any]] | None = None, workers: int = 1,
              scheduler: str | None = None, client: Any = None, keep_going: bool = False,
              progress: bool = True, desc: str = "bvs eval", unit: str = "frame"
              ) -> tuple[list[Any], list[TaskFailure]]:
    """Run ``fn(*job)`` for every job, in this process or on Dask.

    Parameters
    ----------
    fn : callable
        A module-level (picklable) function.
    jobs : sequence of tuple
        Its arguments, one tuple per task (picklable; absolute paths for a cluster).
    labels : sequence of dict, optional
        What each task is, for its failure report (e.g. ``{"video": "walk", "frame": 30,
        "params": [...]}``); default ``{"task": i}``.
    workers : int
        Processes of a local cluster; ``<= 1`` (or a single task) runs here, unless
        ``scheduler`` or ``client`` names a cluster.
    scheduler, client
        An existing cluster (see :func:`cluster`).
    keep_going : bool
        Collect failures and go on; otherwise the first failure is raised.
    progress : bool
        Show a tqdm bar over all tasks.
    desc, unit : str
        The bar's text.

    Returns
    -------
    results : list
        ``fn``'s result per job, in job order (None for a failed one).
    failures : list of TaskFailure
        In the order they happened (empty without ``keep_going``).
    """
    from tqdm import tqdm

    labels = list(labels) if labels is not None else [{"task": i} for i in range(len(jobs))]
    if len(labels) != len(jobs):
        raise ValueError(f"run_tasks: {len(labels)} labels for {len(jobs)} jobs")
    results: list[Any] = [None] * len(jobs)
    failures: list[TaskFailure] = []
    bar = None   # made once the workers are up: their start-up is not the first task's

    def new_bar() -> Any:
        nonlocal bar
        bar = tqdm(total=len(jobs), unit=unit, desc=desc, disable=not progress)
        return bar

    def failed(i: int, exc: BaseException, detail: str) -> None:
        f = TaskFailure(i, labels[i], _error(exc), detail)
        log.error("task failed: %s", f.describe())
        failures.append(f)

    try:
        if client is None and not scheduler and (workers <= 1 or len(jobs) <= 1):
            new_bar()
            for i, job in enumerate(jobs):
                try:
                    results[i] = fn(*job)
                except Exception as exc:   # noqa: BLE001 (reported; the rest goes on)
                    if not keep_going:
                        raise
                    failed(i, exc, traceback.format_exc())
                bar.update()
        elif jobs:
            n = min(int(workers), len(jobs))
            with cluster(n, scheduler, client) as c:
                _on_dask(c, fn, jobs, results, keep_going, failed, new_bar())
    finally:
        if bar is not None:
            bar.close()
    return results, failures


def _on_dask(client: Any, fn: Callable[..., Any], jobs: Sequence[tuple], results: list,
             keep_going: bool, failed: Callable, bar: Any) -> None:
    from distributed import as_completed

    # pure=False: a task's result depends on files (the cache), never reuse a key
    futures = [client.submit(fn, *job, pure=False) for job in jobs]
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        for fut in as_completed(futures):
            i = index[fut.key]
            try:
                results[i] = fut.result()
            except Exception as exc:   # noqa: BLE001 (a task's error, a lost worker)
                if not keep_going:
                    raise
                failed(i, exc, traceback.format_exc())
            fut.release()   # free the worker's copy as soon as it is collected
            bar.update()
    finally:
        client.cancel([f for f in futures if not f.done()])
