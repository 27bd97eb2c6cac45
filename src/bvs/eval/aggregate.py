"""Per-video and dataset figures (thesis figures 4.14 and 4.15) and ``results.json``.

- Per video: mean and standard deviation (population, ``ddof=0``) over its labelled
  frames; frames where a figure is undefined (NaN, e.g. a label with no accessible
  pixel has no ROC) are left out of that figure.
- ``overall.mean`` (the x̄ row of fig. 4.14): the mean over videos of the per-video means.
- ``overall.std`` (the x̄ row of fig. 4.15): the mean over videos of the per-video
  standard deviations. This is what the thesis prints: averaging its fig. 4.15 columns
  gives 0.0567 (∫ROC) and 0.0985 (∫PR), its x̄ row.
- ``overall.frame_weighted_mean``: the mean over all frames of the dataset.

The thesis' own x̄ row of fig. 4.14 matches neither mean exactly (its ∫ROC column
averages to 0.857 per video and 0.871 per frame against the printed 0.852).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from typing import Any

import numpy as np

from .metrics import METRIC_KEYS

__all__ = ["aggregate", "json_safe"]


def _stats(rows: list[dict[str, float]]) -> tuple[dict[str, float], dict[str, float]]:
    mean, std = {}, {}
    for k in METRIC_KEYS:
        a = np.array([r[k] for r in rows], dtype=np.float64)
        a = a[~np.isnan(a)]
        mean[k] = float(a.mean()) if a.size else float("nan")
        std[k] = float(a.std()) if a.size else float("nan")
    return mean, std


def _nanmean(values: Iterable[float]) -> float:
    a = np.array(list(values), dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(np.nanmean(a)) if a.size else float("nan")


def aggregate(frames: list[tuple[str, dict[str, float]]], videos: list[str],
              config: dict[str, Any]) -> dict[str, Any]:
    """Build the ``results.json`` dict from ``(video, metrics)`` pairs.

    Examples
    --------
    >>> m = dict.fromkeys(METRIC_KEYS, 1.0)
    >>> r = aggregate([("a", m), ("a", {**m, "auc_roc": 0.0}), ("b", m)], ["a", "b"], {})
    >>> r["videos"]["a"]["mean"]["auc_roc"], r["videos"]["a"]["std"]["auc_roc"]
    (0.5, 0.5)
    >>> r["overall"]["mean"]["auc_roc"], r["overall"]["frame_weighted_mean"]["auc_roc"]
    (0.75, 0.6666666666666666)
    """
    out: dict[str, Any] = {"videos": {}}
    per_video = {v: [m for name, m in frames if name == v] for v in videos}
    for v in videos:
        rows = per_video[v]
        mean, std = _stats(rows)
        out["videos"][v] = {"frames": len(rows), "mean": mean, "std": std}
    present = [v for v in videos if per_video[v]]
    out["overall"] = {
        "mean": {k: _nanmean(out["videos"][v]["mean"][k] for v in present) for k in METRIC_KEYS},
        "std": {k: _nanmean(out["videos"][v]["std"][k] for v in present) for k in METRIC_KEYS},
        "frame_weighted_mean": _stats([m for _, m in frames])[0],
    }
    out["config"] = dict(config)
    return out


def json_safe(obj: Any) -> Any:
    """NaN/inf → None (JSON has no NaN), numpy scalars → Python numbers."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
