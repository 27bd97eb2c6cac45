"""Per-frame evaluation measures of thesis 4.3 (equations 4.5–4.11).

A prediction at threshold ``t`` marks a pixel accessible when its critical threshold
(the score, :func:`bvs.ground.critical_threshold`) is ``<= t``. Sweeping ``t`` over
every distinct score value gives the confusion counts ``TP(t), FP(t)`` exactly (no
binning), from which:

- ROC (eq. 4.5, 4.6): ``TPR = TP / (TP + FN)``, ``FPR = FP / (FP + TN)``.
  Equation 4.5 of the thesis prints ``TP / (TP + FP)`` as the second form of the
  TPR; that is the precision (eq. 4.8). The TPR is ``#TP / #positives = TP/(TP+FN)``,
  the recall of eq. 4.7, which is what is used here.
- PR: precision ``TP / (TP + FP)`` (eq. 4.8) over recall ``TP / (TP + FN)`` (eq. 4.7).
  Where nothing is predicted (``TP + FP = 0``) the precision is taken as 1.
- ``∫ROC``: trapezoidal rule over the ROC points from (0, 0) to (1, 1). This equals
  ``sklearn.metrics.roc_auc_score`` exactly (ties make diagonal segments in both).
- ``∫PR``: step rule ``Σ (R_k - R_{k-1}) · P_k`` (the right end of each recall step),
  i.e. the average precision; equals ``sklearn.metrics.average_precision_score``.
  The trapezoidal rule on PR points interpolates linearly between operating points,
  which is not achievable and is optimistic (:func:`auc_pr` with ``rule="trapezoid"``).
- ``F_β`` (eq. 4.9) with β = 0.5 and 1; 0 where ``TP = 0``.
- accuracy (eq. 4.11).

"best" values (``F̂0.5``, ``F̂1``, best accuracy) are each the maximum over all
thresholds of that frame (thesis fig. 4.14: "the average of the maximum score
threshold over each frame"); "fixed" values are at the fixed threshold (π/8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "METRIC_KEYS", "Curve", "accuracy", "auc_pr", "auc_roc", "confusion_curve", "f_beta",
    "frame_metrics", "mean_pr_curve", "mean_roc_curve", "resample_pr", "resample_roc",
]

#: The eight per-frame figures, in the column order of thesis figures 4.14 and 4.15.
METRIC_KEYS = ("auc_roc", "auc_pr", "f05_best", "f05_fixed", "f1_best", "f1_fixed",
               "acc_best", "acc_fixed")


@dataclass(frozen=True)
class Curve:
    """Confusion counts for every operating point of one frame.

    ``thresholds[k]`` is the ``k``-th distinct score (ascending); point ``k + 1`` is the
    prediction ``score <= thresholds[k]``, point 0 predicts nothing. ``tp``/``fp`` have
    ``len(thresholds) + 1`` entries; ``positives``/``negatives`` are the label totals.
    """

    thresholds: np.ndarray
    tp: np.ndarray
    fp: np.ndarray
    positives: float
    negatives: float

    @property
    def tpr(self) -> np.ndarray:
        """TP / (TP + FN), the recall (eq. 4.5 corrected, 4.7); NaN without positives."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.tp / self.positives

    recall = tpr

    @property
    def fpr(self) -> np.ndarray:
        """FP / (FP + TN) (eq. 4.6); NaN without negatives."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.fp / self.negatives

    @property
    def precision(self) -> np.ndarray:
        """TP / (TP + FP) (eq. 4.8); 1 where nothing is predicted."""
        pred = self.tp + self.fp
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(pred > 0, self.tp / np.where(pred > 0, pred, 1), 1.0)

    def index_at(self, threshold: float) -> int:
        """Operating point of the prediction ``score <= threshold``."""
        return int(np.searchsorted(self.thresholds, threshold, side="right"))


def confusion_curve(score: np.ndarray, truth: np.ndarray,
                    weight: np.ndarray | None = None) -> Curve:
    """Exact confusion counts for all thresholds of a score map.

    Parameters
    ----------
    score : ndarray
        Lower = more accessible (a pixel is predicted positive when ``score <= t``);
        ``+inf`` allowed (positive only at ``t = inf``, closing the curves at (1, 1)).
    truth : ndarray of bool, same shape
        Ground truth, or for aggregated input (``weight`` given) the positive count.
    weight : ndarray, optional
        Pixel count behind each score entry; then ``truth`` holds the positive counts
        (used on block-level data, see :func:`bvs.eval.frame.block_counts`).

    Examples
    --------
    >>> c = confusion_curve(np.array([0.1, 0.2, 0.2, 0.9]), np.array([1, 1, 0, 0], bool))
    >>> c.thresholds.tolist(), c.tp.tolist(), c.fp.tolist()
    ([0.1, 0.2, 0.9], [0.0, 1.0, 2.0, 2.0], [0.0, 0.0, 1.0, 2.0])
    """
    s = np.asarray(score, dtype=np.float64).ravel()
    if weight is None:
        pos_w = np.asarray(truth, dtype=bool).ravel().astype(np.float64)
        tot_w = np.ones_like(s)
    else:
        pos_w = np.asarray(truth, dtype=np.float64).ravel()
        tot_w = np.asarray(weight, dtype=np.float64).ravel()
    if s.shape != pos_w.shape or s.shape != tot_w.shape:
        raise ValueError(f"score and truth differ in size: {s.shape} vs {pos_w.shape}")
    if np.isnan(s).any():
        raise ValueError("score contains NaN")
    u, inv = np.unique(s, return_inverse=True)
    pos = np.bincount(inv, weights=pos_w, minlength=len(u))
    neg = np.bincount(inv, weights=tot_w, minlength=len(u)) - pos
    tp = np.concatenate(([0.0], np.cumsum(pos)))
    fp = np.concatenate(([0.0], np.cumsum(neg)))
    return Curve(u, tp, fp, float(tp[-1]), float(fp[-1]))


def auc_roc(curve: Curve) -> float:
    """∫ROC by the trapezoidal rule; NaN when the frame has no positives or negatives."""
    if curve.positives <= 0 or curve.negatives <= 0:
        return float("nan")
    return float(np.trapezoid(curve.tpr, curve.fpr))


def auc_pr(curve: Curve, rule: str = "step") -> float:
    """∫PR: ``rule="step"`` (average precision, default) or ``"trapezoid"``."""
    if curve.positives <= 0:
        return float("nan")
    r, p = curve.recall, curve.precision
    if rule == "step":
        return float(np.sum(np.diff(r) * p[1:]))
    if rule == "trapezoid":
        return float(np.trapezoid(p, r))
    raise ValueError(f"unknown integration rule {rule!r}: step or trapezoid")


def f_beta(curve: Curve, beta: float) -> np.ndarray:
    """F_β (eq. 4.9) at every operating point; 0 where TP = 0, NaN without positives."""
    if curve.positives <= 0:
        return np.full(curve.tp.shape, np.nan)
    p, r = curve.precision, curve.recall
    b2 = beta * beta
    den = b2 * p + r
    with np.errstate(invalid="ignore", divide="ignore"):
        f = (1 + b2) * p * r / np.where(den > 0, den, 1)
    return np.where(curve.tp > 0, f, 0.0)


def accuracy(curve: Curve) -> np.ndarray:
    """(TP + TN) / all (eq. 4.11) at every operating point."""
    total = curve.positives + curve.negatives
    return (curve.tp + (curve.negatives - curve.fp)) / total


def _nanmax(a: np.ndarray) -> float:
    return float("nan") if np.all(np.isnan(a)) else float(np.nanmax(a))


def frame_metrics(curve: Curve, fixed_threshold: float = np.pi / 8) -> dict[str, float]:
    """The eight figures of thesis fig. 4.14 for one frame (keys :data:`METRIC_KEYS`).

    Examples
    --------
    >>> c = confusion_curve(np.array([0.1, 0.2, 0.5, 0.9]), np.array([1, 1, 0, 0], bool))
    >>> m = frame_metrics(c, 0.3)
    >>> m["auc_roc"], m["f1_fixed"], m["acc_fixed"]
    (1.0, 1.0, 1.0)
    """
    k = curve.index_at(fixed_threshold)
    f05, f1, acc = f_beta(curve, 0.5), f_beta(curve, 1.0), accuracy(curve)
    return {
        "auc_roc": auc_roc(curve),
        "auc_pr": auc_pr(curve),
        "f05_best": _nanmax(f05),
        "f05_fixed": float(f05[k]),
        "f1_best": _nanmax(f1),
        "f1_fixed": float(f1[k]),
        "acc_best": float(np.max(acc)),
        "acc_fixed": float(acc[k]),
    }


# -- curves on a common grid (for per-video averages, figures 4.12/4.13) ---------------------

GRID = np.linspace(0.0, 1.0, 101)


def resample_roc(curve: Curve, grid: np.ndarray = GRID) -> np.ndarray:
    """TPR at the FPR values ``grid`` (linear between operating points, the upper value
    at vertical steps); NaN without positives or negatives."""
    if curve.positives <= 0 or curve.negatives <= 0:
        return np.full(grid.shape, np.nan)
    fpr, tpr = curve.fpr, curve.tpr
    # np.interp needs increasing x: at repeated FPR keep the largest TPR (the step top)
    keep = np.r_[fpr[1:] != fpr[:-1], True]
    return np.interp(grid, fpr[keep], tpr[keep])


def resample_pr(curve: Curve, grid: np.ndarray = GRID) -> np.ndarray:
    """Interpolated precision ``max{P_k : R_k >= r}`` at the recalls ``grid``."""
    if curve.positives <= 0:
        return np.full(grid.shape, np.nan)
    r, p = curve.recall, curve.precision
    best = np.maximum.accumulate(p[::-1])[::-1]          # max precision at recall >= R_k
    idx = np.searchsorted(r, grid, side="left")
    out = np.zeros(grid.shape)
    inside = idx < len(r)
    out[inside] = best[idx[inside]]
    return out


def mean_roc_curve(curves: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Vertical average (and std) of resampled ROC curves."""
    a = np.array(curves, dtype=np.float64).reshape(len(curves), -1)
    return _nanmean_std(a)


def mean_pr_curve(curves: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Average (and std) of resampled interpolated-precision curves."""
    a = np.array(curves, dtype=np.float64).reshape(len(curves), -1)
    return _nanmean_std(a)


def _nanmean_std(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if a.size == 0 or np.all(np.isnan(a)):
        n = a.shape[1] if a.ndim == 2 else 0
        return np.full(n, np.nan), np.full(n, np.nan)
    with np.errstate(invalid="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmean(a, axis=0), np.nanstd(a, axis=0)
