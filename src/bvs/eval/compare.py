"""``bvs eval --detector A,B``: several ground detectors on the same frames and disparities.

Each detector is evaluated by :func:`bvs.eval.evaluate` into ``OUT/NAME/`` (its own
results, tables, plots and cache, exactly as a single evaluation); the disparity of each
frame is computed once and shared through ``OUT/cache/disparity``. On top:

- ``comparison.md`` / ``comparison.csv`` / ``comparison.json``: per detector, every figure
  as the mean over videos (the x̄ row) and the standard deviation over videos of the
  per-video means, with the fixed threshold used;
- ``plots/roc_pr_comparison.png``: the ROC and PR curves of all detectors overlaid (per
  detector, the mean over videos of the per-video mean curves).
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..dataset import DatasetError
from ..ground import registry
from .aggregate import json_safe
from .frame import FrameResult
from .metrics import GRID, METRIC_KEYS, mean_pr_curve, mean_roc_curve, resample_pr, resample_roc
from .run import evaluate
from .tables import COLUMNS

__all__ = ["compare", "comparison", "comparison_csv", "comparison_md", "plot_comparison"]


def compare(dataset: str | os.PathLike, out: str | os.PathLike | None,
            detectors: list[str], *, detector_params: dict[str, dict[str, Any]] | None = None,
            plots: bool = True, cache: bool = True, return_frames: bool = False,
            **kwargs: Any) -> dict[str, Any]:
    """Evaluate every detector of ``detectors`` on the same frames and disparities.

    Parameters
    ----------
    dataset, out
        As :func:`bvs.eval.evaluate`; each detector writes to ``out/NAME``.
    detectors : list of str
        Registered detector names (:func:`bvs.ground.registry.names`), each once.
    detector_params : dict, optional
        ``{NAME: {PARAM: value}}`` typed parameters (as :func:`parse_settings` returns).
    **kwargs
        The other :func:`bvs.eval.evaluate` arguments (``stereo``, ``block_size``, ...).

    Returns
    -------
    dict
        ``detectors`` (name → the ``results.json`` of that detector), ``comparison``
        (:func:`comparison`) and, with ``return_frames``, ``frames`` (name → list).
    """
    names = [registry.get(n).name for n in detectors]
    if not names:
        raise DatasetError("no detector to evaluate")
    if len(set(names)) != len(names):
        raise DatasetError(f"a detector is named twice: {', '.join(names)}")
    params = dict(detector_params or {})
    out_dir = Path(out) if out is not None else None
    shared = out_dir / "cache" / "disparity" if out_dir is not None and cache else None
    results: dict[str, Any] = {}
    frames: dict[str, list[FrameResult]] = {}
    from .engine import session

    workers = kwargs.pop("workers", 1)   # one cluster for all detectors (bvs.eval.engine)
    with session(workers, kwargs.pop("scheduler", None), kwargs.pop("client", None)) as c:
        for n in names:
            res = evaluate(dataset, out_dir / n if out_dir is not None else None, detector=n,
                           detector_params=params.get(n), disparity_dir=shared, plots=plots,
                           cache=cache, return_frames=True, workers=workers, client=c,
                           **kwargs)
            frames[n] = res.pop("frames")
            results[n] = res
    comp = comparison(results)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "comparison.md").write_text(comparison_md(comp))
        (out_dir / "comparison.csv").write_text(comparison_csv(comp))
        (out_dir / "comparison.json").write_text(
            json.dumps(json_safe(comp), indent=2, ensure_ascii=False) + "\n")
        if plots:
            plot_comparison(frames, out_dir / "plots" / "roc_pr_comparison.png",
                            title=_title(results))
    res_all: dict[str, Any] = {"detectors": results, "comparison": comp}
    if return_frames:
        res_all["frames"] = frames
    return res_all


def comparison(results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per detector: ``mean`` (over videos, the x̄ row), ``std`` (population standard
    deviation of the per-video means), ``threshold`` and ``frames``.

    Examples
    --------
    >>> m = {k: 0.5 for k in METRIC_KEYS}
    >>> r = {"videos": {"a": {"mean": m}, "b": {"mean": {**m, "auc_roc": 0.7}}},
    ...      "overall": {"mean": {**m, "auc_roc": 0.6}},
    ...      "config": {"fixed_threshold": 0.4, "frames": 4}}
    >>> c = comparison({"x": r})["x"]
    >>> round(c["mean"]["auc_roc"], 3), round(c["std"]["auc_roc"], 3), c["threshold"]
    (0.6, 0.1, 0.4)
    """
    out: dict[str, Any] = {}
    for name, res in results.items():
        std = {}
        for k in METRIC_KEYS:
            a = np.array([v["mean"][k] for v in res["videos"].values()], dtype=np.float64)
            a = a[np.isfinite(a)]
            std[k] = float(a.std()) if a.size else float("nan")
        cfg = res.get("config", {})
        out[name] = {"mean": dict(res["overall"]["mean"]), "std": std,
                     "threshold": cfg.get("fixed_threshold"), "frames": cfg.get("frames")}
    return out


def _cell(mean: Any, std: Any) -> str:
    if mean is None or not np.isfinite(mean):
        return "–"
    return f"{mean:.3f} ± {std:.3f}" if std is not None and np.isfinite(std) else f"{mean:.3f}"


def comparison_md(comp: dict[str, Any]) -> str:
    """The comparison table in Markdown: one row per detector, ``mean ± std`` over videos."""
    head = ["Detector", "t", *COLUMNS.values()]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + ["---:"] * (len(head) - 1))
             + "|"]
    for name, c in comp.items():
        t = c.get("threshold")
        cells = [name, f"{t:.4g}" if t is not None else "–"]
        cells += [_cell(c["mean"][k], c["std"][k]) for k in METRIC_KEYS]
        lines.append("| " + " | ".join(cells) + " |")
    note = ("Mean over videos ± standard deviation of the per-video means; t: the fixed "
            "threshold of F0.5, F1 and Accuracy (fixed), in the detector's score units.")
    return "\n".join(lines) + "\n\n" + note + "\n"


def comparison_csv(comp: dict[str, Any]) -> str:
    """The comparison as CSV: ``detector,threshold,KEY_mean,KEY_std,...``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["detector", "threshold", *[f"{k}_{s}" for k in METRIC_KEYS
                                           for s in ("mean", "std")]])
    for name, c in comp.items():
        w.writerow([name, c.get("threshold"),
                     *[repr(float(c[s][k])) for k in METRIC_KEYS for s in ("mean", "std")]])
    return buf.getvalue()


def _title(results: dict[str, Any]) -> str:
    cfg = next(iter(results.values())).get("config", {})
    return f"{Path(str(cfg.get('dataset', ''))).name}, disparity {cfg.get('stereo', '?')}"


def mean_curves(frames: list[FrameResult]) -> tuple[np.ndarray, np.ndarray]:
    """Mean over videos of the per-video mean ROC (TPR on :data:`GRID`) and PR curves."""
    by_video: dict[str, list[FrameResult]] = {}
    for r in frames:
        by_video.setdefault(r.video, []).append(r)
    rocs, prs = [], []
    for rs in by_video.values():
        curves = [r.curve() for r in rs]
        rocs.append(mean_roc_curve([resample_roc(c) for c in curves])[0])
        prs.append(mean_pr_curve([resample_pr(c) for c in curves])[0])
    return mean_roc_curve(rocs)[0], mean_pr_curve(prs)[0]


def plot_comparison(frames: dict[str, list[FrameResult]], path: str | os.PathLike,
                    title: str | None = None) -> Path:
    """ROC (left) and PR (right) of every detector overlaid, ∫ROC in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax_roc, ax_pr) = plt.subplots(1, 2, figsize=(9.0, 4.2))
    for i, (name, rs) in enumerate(frames.items()):
        roc, pr = mean_curves(rs)
        auc = np.nanmean([r.metrics["auc_roc"] for r in rs]) if rs else np.nan
        ax_roc.plot(GRID, roc, color=f"C{i}", linewidth=1.6, label=f"{name} (∫ROC {auc:.3f})")
        ax_pr.plot(GRID, pr, color=f"C{i}", linewidth=1.6, label=name)
    ax_roc.plot([0, 1], [0, 1], color="0.6", linewidth=0.8, linestyle="--")
    for ax, xl, yl in ((ax_roc, "FPR", "TPR"), (ax_pr, "recall", "precision")):
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    ax_roc.legend(fontsize=8, loc="lower right")
    ax_roc.set_title("ROC (mean over videos)", fontsize=9)
    ax_pr.set_title("PR (mean over videos)", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_cli(args: Any, names: list[str], kwargs: dict[str, Any]) -> int:
    """``bvs eval --detector A,B``: :func:`compare`, then the comparison table (or with
    ``--json`` the comparison and every detector's summary) on stdout."""
    from ..cli.jsonout import emit, stdout_to_stderr
    from .summary import summary

    params = kwargs.pop("detector_params", None) or {}
    with stdout_to_stderr(args.json):
        res = compare(args.dataset, args.out, names, detector_params=params,
                      stereo=args.stereo, workers=args.workers, videos=args.videos,
                      cache=not args.no_cache, plots=not args.no_plots,
                      progress=not args.quiet, **kwargs)
    if args.json:
        emit(json_safe({"comparison": res["comparison"],
                        "detectors": {n: summary(r, Path(args.out) / n,
                                                 plots=not args.no_plots)
                                      for n, r in res["detectors"].items()}}))
    else:
        print(comparison_md(res["comparison"]), end="")
        print(f"per-detector tables in {Path(args.out)}/NAME/table.md; comparison in "
              f"{Path(args.out) / 'comparison.md'}")
    return 0
