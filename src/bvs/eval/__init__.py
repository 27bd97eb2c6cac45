"""The thesis evaluation of the accessible-section detection (sections 4.3, 4.4).

- :func:`evaluate` — a whole dataset → ``results.json`` dict (and files in ``out``);
- :func:`evaluate_frame` — one labelled frame → :class:`FrameResult` (cached);
- metrics: :func:`confusion_curve`, :func:`auc_roc`, :func:`auc_pr`, :func:`f_beta`,
  :func:`accuracy`, :func:`frame_metrics`;
- :func:`aggregate`, :func:`table_md`, :func:`table_csv`, :func:`write_report`,
  plots in :mod:`bvs.eval.plots` (imported lazily: matplotlib).
"""

from .aggregate import aggregate, json_safe
from .frame import FrameResult, Settings, block_counts, evaluate_frame, frame_curve
from .metrics import (
    METRIC_KEYS,
    Curve,
    accuracy,
    auc_pr,
    auc_roc,
    confusion_curve,
    f_beta,
    frame_metrics,
)
from .run import evaluate, parse_settings, write_report
from .tables import table_csv, table_md

__all__ = [
    "METRIC_KEYS", "Curve", "FrameResult", "Settings", "accuracy", "aggregate", "auc_pr",
    "auc_roc", "block_counts", "confusion_curve", "evaluate", "evaluate_frame", "f_beta",
    "frame_curve", "frame_metrics", "json_safe", "parse_settings", "table_csv", "table_md",
    "write_report",
]
