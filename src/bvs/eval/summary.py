"""What ``bvs eval`` reports at the end: the x̄ table, or a JSON summary for scripts."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..text import plural
from .aggregate import json_safe
from .tables import COLUMNS, overall_table

__all__ = ["summary", "summary_text"]

#: Files ``bvs eval --out OUT`` writes, relative to OUT (plots only without --no-plots).
OUTPUT_FILES = {"results": "results.json", "table_md": "table.md", "table_csv": "table.csv",
                "frames_csv": "frames.csv", "roc_pr_grid": "plots/roc_pr_grid.png",
                "examples": "examples"}


def summary(results: dict[str, Any], out: str | os.PathLike | None = None,
            plots: bool = True) -> dict[str, Any]:
    """The results summary of ``bvs eval --json``: plain JSON data (NaN → null).

    Keys: ``dataset``, ``stereo``, ``frames``, ``videos`` (per video: ``frames``,
    ``mean``, ``std``), ``overall`` (``mean`` and ``std`` are the x̄ rows, plus
    ``frame_weighted_mean``), ``columns`` (the table title of each figure key),
    ``config`` and ``files`` (paths written, when ``out`` is given).

    Examples
    --------
    >>> from bvs.eval.metrics import METRIC_KEYS
    >>> m = dict.fromkeys(METRIC_KEYS, 0.5)
    >>> r = {"videos": {"a": {"frames": 2, "mean": m, "std": m}},
    ...      "overall": {"mean": m, "std": m, "frame_weighted_mean": m},
    ...      "config": {"dataset": "/d", "stereo": "gt", "frames": 2}}
    >>> s = summary(r)
    >>> s["frames"], s["columns"]["acc_best"], "files" in s
    (2, 'Accuracy (best)', False)
    """
    cfg = results.get("config", {})
    out_data: dict[str, Any] = {
        "dataset": cfg.get("dataset"),
        "stereo": cfg.get("stereo"),
        "frames": cfg.get("frames"),
        "videos": results["videos"],
        "overall": results["overall"],
        "columns": dict(COLUMNS),
        "config": cfg,
    }
    if out is not None:
        names = OUTPUT_FILES if plots else {k: v for k, v in OUTPUT_FILES.items()
                                            if k not in ("roc_pr_grid", "examples")}
        out_data["files"] = {k: str(Path(out) / v) for k, v in names.items()}
    return json_safe(out_data)


def summary_text(results: dict[str, Any], out: str | os.PathLike | None = None) -> str:
    """The x̄ table (mean and standard deviation rows) and one line saying where the
    full tables are, as ``bvs eval`` prints them at the end."""
    cfg = results.get("config", {})
    where = f"; per-video tables in {Path(out) / 'table.md'}" if out is not None else ""
    frames = cfg.get("frames")
    frames = plural(frames, "frame") if isinstance(frames, int) else "? frames"
    head = (f"{frames} in {plural(len(results['videos']), 'video')}, "
            f"disparity {cfg.get('stereo', '?')}{where}")
    return overall_table(json_safe(results)) + head
