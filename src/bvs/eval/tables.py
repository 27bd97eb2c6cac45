"""``table.md`` and ``table.csv`` in the column layout of thesis figures 4.14 and 4.15.

Columns, in the thesis' order: Name | ∫ROC | ∫PR | F̂0.5 | F0.5 | F̂1 | F1 |
Accuracy (best) | Accuracy (fixed). A hat (and "best") is the best threshold of each
frame, no hat (and "fixed") the fixed threshold. The thesis prints both accuracy columns
as "Accuracy"; here they are told apart. Rows: one per video, then
x̄ (mean over videos); the means table adds the frame-weighted mean below it.
Means are printed with 3 decimals (fig. 4.14), standard deviations with 4 (fig. 4.15).
"""

from __future__ import annotations

import csv
import io
import math
import unicodedata
from typing import Any

from .metrics import METRIC_KEYS

__all__ = ["COLUMNS", "HEADER", "overall_table", "table_csv", "table_md"]

#: Column title of each ``results.json`` key, in the thesis' column order.
COLUMNS = {"auc_roc": "∫ROC", "auc_pr": "∫PR", "f05_best": "F̂0.5", "f05_fixed": "F0.5",
           "f1_best": "F̂1", "f1_fixed": "F1", "acc_best": "Accuracy (best)",
           "acc_fixed": "Accuracy (fixed)"}
assert tuple(COLUMNS) == METRIC_KEYS

HEADER = ("Name", *COLUMNS.values())


def _fmt(x: Any, digits: int) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}f}"


def _rows(results: dict[str, Any], stat: str) -> list[tuple[str, dict[str, Any]]]:
    rows = [(name, v[stat]) for name, v in results["videos"].items()]
    rows.append(("x̄", results["overall"][stat]))
    if stat == "mean":
        rows.append(("x̄ (frame-weighted)", results["overall"]["frame_weighted_mean"]))
    return rows


def _width(text: str) -> int:
    """Display width: combining marks (the hat of F̂, the bar of x̄) take no column."""
    return sum(not unicodedata.combining(c) for c in text)


def _pad(text: str, width: int, right: bool = True) -> str:
    fill = " " * max(0, width - _width(text))
    return fill + text if right else text + fill


def _md_table(rows: list[tuple[str, dict[str, Any]]], digits: int | list[int]) -> list[str]:
    per_row = digits if isinstance(digits, list) else [digits] * len(rows)
    width = max([_width(HEADER[0])] + [_width(n) for n, _ in rows])
    widths = [max(_width(h), max(per_row, default=3) + 2) for h in HEADER[1:]]
    lines = ["| " + " | ".join([_pad(HEADER[0], width, right=False)]
                               + [_pad(h, w) for h, w in zip(HEADER[1:], widths, strict=True)])
             + " |",
             "|" + "|".join(["-" * (width + 2)] + ["-" * (w + 1) + ":" for w in widths]) + "|"]
    for (name, vals), d in zip(rows, per_row, strict=True):
        cells = [_pad(_fmt(vals.get(k), d), w)
                 for k, w in zip(METRIC_KEYS, widths, strict=True)]
        lines.append("| " + " | ".join([_pad(name, width, right=False), *cells]) + " |")
    return lines


def table_md(results: dict[str, Any]) -> str:
    """Both tables as Markdown (figure 4.14 means, figure 4.15 standard deviations)."""
    cfg = results.get("config", {})
    t = cfg.get("max_deviation")
    fixed = f"t = {t:.4f} rad" if isinstance(t, float) else "the fixed threshold"
    lines = [f"# Accessible section evaluation: {cfg.get('dataset', '')}", "",
             f"Disparity: `{cfg.get('stereo', '?')}`, block size {cfg.get('block_size', '?')},"
             f" fixed threshold {fixed}. F̂ and Accuracy (best): best threshold per"
             " frame; F and Accuracy (fixed): fixed threshold. ∫ROC: trapezoidal"
             " rule; ∫PR: step rule (average precision).", "",
             "## Per-video means (thesis figure 4.14)", ""]
    lines += _md_table(_rows(results, "mean"), 3)
    lines += ["", "## Per-video standard deviations (thesis figure 4.15)", "",
              "x̄ is the mean of the per-video standard deviations, as in the thesis.", ""]
    lines += _md_table(_rows(results, "std"), 4)
    counts = ", ".join(f"{n}: {v['frames']}" for n, v in results["videos"].items())
    lines += ["", f"Labelled frames per video: {counts}.", ""]
    return "\n".join(lines)


def overall_table(results: dict[str, Any]) -> str:
    """The x̄ rows (mean over videos of the means and of the standard deviations) as a
    Markdown table, what ``bvs eval`` prints at the end.

    Examples
    --------
    >>> r = {"overall": {"mean": dict.fromkeys(METRIC_KEYS, 0.5),
    ...                  "std": dict.fromkeys(METRIC_KEYS, 0.25)}}
    >>> print(overall_table(r).splitlines()[2][:40])
    | x̄ (mean) |  0.500 |  0.500 |  0.500 |
    """
    rows = [("x̄ (mean)", results["overall"]["mean"]), ("x̄ (std)", results["overall"]["std"])]
    return "\n".join(_md_table(rows, [3, 4])) + "\n"


def table_csv(results: dict[str, Any]) -> str:
    """One CSV: ``table`` (mean/std), ``name``, ``frames`` and the eight columns in the
    thesis' order under their ``results.json`` keys; full precision."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["table", "name", "frames", *METRIC_KEYS])
    total = sum(v["frames"] for v in results["videos"].values())
    for stat in ("mean", "std"):
        for name, vals in _rows(results, stat):
            frames = results["videos"][name]["frames"] if name in results["videos"] else total
            w.writerow([stat, name, frames, *("" if vals.get(k) is None else repr(vals[k])
                                              for k in METRIC_KEYS)])
    return buf.getvalue()
