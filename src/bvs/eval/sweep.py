"""``bvs sweep``: a detector evaluated at every combination of parameter grids, on Dask.

Each ``--grid "SECTION.NAME=v1,v2,..."`` (the ``--set`` grammar, a list value) is one
axis; every combination is evaluated on every labelled frame (one Dask task per
combination and frame) on a local cluster (``workers`` processes) or on an existing one
(``scheduler="tcp://HOST:PORT"``). Tasks use the per-frame cache of ``bvs eval``
(``OUT/cache``, keyed by the settings; on a path all workers share), so a rerun or an
interrupted sweep recomputes only what is missing. A failed task is logged with its
frame and parameters and left out; the others go on.

Output: ``sweep.md`` / ``sweep.csv`` / ``sweep.json`` (every combination with the x̄ of
every figure, ranked by ``metric``; the best setting) and ``plots/sweep_PARAM.png`` (each
figure against each swept parameter: every combination as a point, the best per value
as a line).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import ground
from ..dataset import Dataset, DatasetError, require
from ..errors import ConfigError
from ..parameters import split_assignment
from .aggregate import aggregate, json_safe
from .cache import clean_stale
from .frame import Settings, evaluate_frame
from .metrics import METRIC_KEYS
from .run import _detector_settings, parse_settings
from .sources import sources
from .tables import COLUMNS

__all__ = ["RANK_ALIASES", "expand_grids", "rank_key", "sweep", "sweep_md"]

log = logging.getLogger("bvs.eval")

#: Short names of ``--rank`` (the fixed-threshold figures for F and accuracy).
RANK_ALIASES = {"auc": "auc_roc", "roc": "auc_roc", "ap": "auc_pr", "pr": "auc_pr",
                "f05": "f05_fixed", "f1": "f1_fixed", "accuracy": "acc_fixed",
                "acc": "acc_fixed"}


def rank_key(name: str) -> str:
    """The :data:`bvs.eval.metrics.METRIC_KEYS` key of a ``--rank`` name (or alias).

    Examples
    --------
    >>> rank_key("auc"), rank_key("f05_best")
    ('auc_roc', 'f05_best')
    """
    key = RANK_ALIASES.get(name, name)
    if key not in METRIC_KEYS:
        raise ConfigError(f"--rank {name!r}: one of {', '.join((*RANK_ALIASES, *METRIC_KEYS))}")
    return key


def expand_grids(grids: list[str]) -> tuple[list[str], list[list[str]]]:
    """The axes (``SECTION.NAME``) and, per combination, its ``--set`` texts.

    Examples
    --------
    >>> expand_grids(["ground.thesis.block_size=16,32", "ground.max_deviation=0.3"])
    (['ground.thesis.block_size', 'ground.max_deviation'], [['ground.thesis.block_size=16', \
'ground.max_deviation=0.3'], ['ground.thesis.block_size=32', 'ground.max_deviation=0.3']])
    """
    axes, values = [], []
    for text in grids:
        try:
            section, key, raw = split_assignment(text, "--grid")
        except ConfigError:
            raise ConfigError(f"--grid {text!r}: expected SECTION.NAME=V1,V2,... (e.g. "
                              "ground.thesis.block_size=16,32,64)") from None
        name = f"{section}.{key}"
        if name in axes:
            raise ConfigError(f"--grid {text!r}: {name} is swept twice")
        vals = [str(v).strip() for v in (raw if isinstance(raw, list) else [raw])]
        axes.append(name)
        values.append(vals)
    combos = [[f"{a}={v}" for a, v in zip(axes, combo, strict=True)]
              for combo in itertools.product(*values)]
    return axes, combos


def settings_for(detector: str, stereo: str, kwargs: dict[str, Any]) -> Settings:
    """The eval ``Settings`` of one combination (typed values from :func:`parse_settings`)."""
    kw = dict(kwargs)
    return Settings(
        stereo=stereo,
        block_size=int(kw.pop("block_size", ground.DEFAULT_BLOCK_SIZE)),
        max_deviation=ground.max_deviation(
            kw.pop("max_deviation", float(ground.DEFAULT_MAX_DEVIATION)),
            kw.pop("max_deviation_degrees", 0.0)),
        min_valid_fraction=float(kw.pop("min_valid_fraction",
                                        ground.DEFAULT_MIN_VALID_FRACTION)),
        stereo_params=dict(kw.pop("stereo_params", {})),
        **_detector_settings(detector, kw.pop("detector_params", None)))


def _task(root: str, video: str, frame: int, settings: Settings, cache_dir: str | None,
          disparity_dir: str | None):
    return evaluate_frame(root, video, frame, settings, cache_dir, disparity_dir)


def sweep(dataset: str | os.PathLike, out: str | os.PathLike, *, detector: str = "thesis",
          grids: list[str], assignments: list[str] | None = None, stereo: str = "elas",
          metric: str = "acc_fixed", videos: list[str] | None = None, workers: int = 1,
          scheduler: str | None = None, client: Any = None, cache: bool = True,
          progress: bool = True, plots: bool = True) -> dict[str, Any]:
    """Evaluate ``detector`` at every combination of ``grids`` and rank them by ``metric``.

    Parameters
    ----------
    dataset, out : path
        The dataset (thesis layout) and the output folder (tables, plots, ``cache/``).
    detector : str
        A registered detector (:mod:`bvs.ground.registry`).
    grids : list of str
        ``SECTION.NAME=V1,V2,...``: ``ground.NAME.PARAM``, ``ground.PARAM`` (thesis) or the
        matcher's ``elas.NAME`` etc.
    assignments : list of str, optional
        Fixed ``--set`` texts applied to every combination (the grid wins).
    metric : str
        Ranking key, one of :data:`bvs.eval.metrics.METRIC_KEYS` or :data:`RANK_ALIASES`
        (the x̄ over videos).
    workers, scheduler, client
        A local Dask cluster of ``workers`` processes, or the cluster at ``scheduler``, or
        an existing ``distributed.Client``.

    Returns
    -------
    dict
        ``axes``, ``rows`` (ranked: ``params``, ``mean``, ``frames``, ``failed``), ``best``,
        ``metric``, ``failures`` (frame, parameters and error of every failed task).
    """
    metric = rank_key(metric)
    if stereo not in sources():
        raise DatasetError(f"unknown stereo source {stereo!r}; one of {', '.join(sources())}")
    axes, combos = expand_grids(grids)
    if not axes:
        raise ConfigError("bvs sweep needs at least one --grid")
    root = Path(dataset)
    require(root, stereo, videos)
    ds = Dataset(root, videos)
    tasks = [(v, f) for v in ds.videos for f in ds.labelled(v)]
    if not tasks:
        raise DatasetError(f"{root}: no labelled frames")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if cache:
        clean_stale(out / "cache")   # temporary files of an interrupted run
    plan = []
    for combo in combos:
        kwargs = parse_settings(list(assignments or []) + combo, stereo)
        s = settings_for(detector, stereo, kwargs)
        blob = json.dumps(s.stereo_params, sort_keys=True, default=str).encode()
        disp = out / "cache" / "disparity" / f"{stereo}-{hashlib.sha1(blob).hexdigest()[:8]}"
        plan.append((combo, s, out / "cache" / s.key() if cache else None,
                     disp if cache else None))
    frames, failures = _run(root, tasks, plan, workers, scheduler, client, progress)
    rows = []
    for i, (combo, _s, _, _) in enumerate(plan):
        got = frames.get(i, [])
        res = aggregate([(r.video, r.metrics) for r in got], ds.videos, {})
        rows.append({"params": {t.partition("=")[0]: t.partition("=")[2] for t in combo},
                     "mean": res["overall"]["mean"], "frames": len(got),
                     "failed": len(tasks) - len(got)})
    rows.sort(key=lambda r: -np.nan_to_num(r["mean"][metric], nan=-np.inf))
    result = {"dataset": str(root.resolve()), "detector": detector, "stereo": stereo,
              "metric": metric, "axes": axes, "rows": rows, "best": rows[0],
              "failures": failures, "frames_per_setting": len(tasks)}
    (out / "sweep.json").write_text(json.dumps(json_safe(result), indent=2,
                                               ensure_ascii=False) + "\n")
    (out / "sweep.md").write_text(sweep_md(result))
    (out / "sweep.csv").write_text(_csv(result))
    if plots:
        plot_sweep(result, out / "plots")
    return result


def _run(root: Path, tasks: list[tuple[str, int]], plan: list[tuple], workers: int,
         scheduler: str | None, client: Any, progress: bool):
    """Every (combination, frame) task on the engine (:mod:`bvs.eval.engine`); failures
    are collected with their frame and parameters, the rest goes on."""
    from .engine import run_tasks

    jobs, labels, which = [], [], []
    for i, (combo, s, cdir, ddir) in enumerate(plan):
        for v, f in tasks:   # absolute paths: the workers may run on other machines
            jobs.append((str(root.resolve()), v, f, s,
                         str(Path(cdir).resolve()) if cdir else None,
                         str(Path(ddir).resolve()) if ddir else None))
            labels.append({"video": v, "frame": f, "params": list(combo)})
            which.append(i)
    # _task looked up here, not bound at import: tests replace it
    results, failed = run_tasks(_task, jobs, labels=labels, workers=workers,
                                scheduler=scheduler, client=client, keep_going=True,
                                progress=progress, desc="bvs sweep", unit="task")
    frames: dict[int, list] = {}
    for i, r in zip(which, results, strict=True):
        if r is not None:
            frames.setdefault(i, []).append(r)
    for rs in frames.values():
        rs.sort(key=lambda r: (r.video, r.frame))
    failures = [{**f.label, "error": f.error} for f in sorted(failed, key=lambda f: f.index)]
    return frames, failures


def sweep_md(result: dict[str, Any]) -> str:
    """The ranked table in Markdown, best first."""
    axes, metric = result["axes"], result["metric"]
    head = ["#", *axes, *COLUMNS.values(), "frames"]
    lines = [f"# bvs sweep: {result['detector']} on {Path(result['dataset']).name}, "
             f"disparity {result['stereo']}", "",
             f"Ranked by {COLUMNS[metric]} ({metric}), x̄ over videos. Best: "
             + ", ".join(f"{k}={v}" for k, v in result["best"]["params"].items()), "",
             "| " + " | ".join(head) + " |", "|" + "|".join(["---:"] * len(head)) + "|"]
    for i, r in enumerate(result["rows"], 1):
        cells = [str(i), *[r["params"][a] for a in axes]]
        cells += ["–" if r["mean"][k] is None or not np.isfinite(r["mean"][k])
                  else f"{r['mean'][k]:.3f}" for k in METRIC_KEYS]
        cells.append(str(r["frames"]) + (f" ({r['failed']} failed)" if r["failed"] else ""))
        lines.append("| " + " | ".join(cells) + " |")
    if result["failures"]:
        lines += ["", f"{len(result['failures'])} failed tasks (see sweep.json):", ""]
        lines += [f"- video {f['video']} frame {f['frame']} ({' '.join(f['params'])}): "
                  f"{f['error']}" for f in result["failures"]]
    return "\n".join(lines) + "\n"


def _csv(result: dict[str, Any]) -> str:
    lines = [",".join(["rank", *result["axes"], *METRIC_KEYS, "frames", "failed"])]
    for i, r in enumerate(result["rows"], 1):
        lines.append(",".join([str(i), *[r["params"][a] for a in result["axes"]],
                               *[repr(float(r["mean"][k])) for k in METRIC_KEYS],
                               str(r["frames"]), str(r["failed"])]))
    return "\n".join(lines) + "\n"


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def plot_sweep(result: dict[str, Any], folder: Path) -> list[Path]:
    """One figure per swept parameter: every figure against its values."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for axis in result["axes"]:
        values = list(dict.fromkeys(r["params"][axis] for r in result["rows"]))
        numeric = all(_number(v) is not None for v in values)
        order = sorted(values, key=_number) if numeric else values
        pos = {v: (_number(v) if numeric else i) for i, v in enumerate(order)}
        fig, axes = plt.subplots(2, 4, figsize=(12, 5.5), squeeze=False)
        for ax, key in zip(axes.ravel(), METRIC_KEYS, strict=True):
            xs = [pos[r["params"][axis]] for r in result["rows"]]
            ys = [r["mean"][key] for r in result["rows"]]
            ax.scatter(xs, ys, s=12, color="C0", alpha=0.6)
            best = [max((r["mean"][key] for r in result["rows"]
                         if r["params"][axis] == v), default=np.nan) for v in order]
            ax.plot([pos[v] for v in order], best, color="C1", linewidth=1.2)
            ax.set_title(COLUMNS[key], fontsize=8)
            ax.tick_params(labelsize=7)
            if not numeric:
                ax.set_xticks(range(len(order)), order, fontsize=7)
            ax.grid(alpha=0.3)
        fig.suptitle(f"bvs sweep: {axis} ({result['detector']}, {result['stereo']})",
                     fontsize=9)
        fig.tight_layout()
        path = folder / f"sweep_{axis.replace('.', '_')}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths
