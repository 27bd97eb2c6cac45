"""Figures of the evaluation: per-video ROC/PR curves (thesis figures 4.12, 4.13) and
best/worst examples (figures 4.9, 4.10) with prediction classes (figure 4.8).

matplotlib with the Agg backend (no display needed)."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import ground  # noqa: E402
from ..dataset import Dataset  # noqa: E402
from .frame import FrameResult  # noqa: E402
from .metrics import GRID, mean_pr_curve, mean_roc_curve, resample_pr, resample_roc  # noqa: E402

__all__ = ["CLASS_LEGEND", "classes_with_legend", "example_frames", "figure_title",
           "plot_examples", "plot_roc_pr_grid"]

#: The prediction classes of thesis figure 4.8, their meaning, and the colour the legend
#: text is written in on each swatch (another class colour, so that a ``*_classes.png``
#: holds exactly the four class colours, legend included).
CLASS_LEGEND = (
    ("TP", "accessible, found", "TN"),
    ("FN", "accessible, missed", "TN"),
    ("FP", "obstacle, called free", "FN"),
    ("TN", "obstacle, found", "FN"),
)

_SOURCE_NAMES = {"gt": "ground truth", "precomputed": "precomputed (meta/disparities)",
                 "elas": "ELAS", "sgbm": "OpenCV SGBM"}


def figure_title(config: dict) -> str:
    """``"DATASET: disparity SOURCE, N frames"`` for the figures of ``bvs eval``, from
    the ``config`` of ``results.json``.

    Examples
    --------
    >>> figure_title({"dataset": "/data/flowerbox", "stereo": "elas", "elas_preset": "thesis",
    ...               "frames": 12})
    'flowerbox: disparity ELAS (thesis preset), 12 frames'
    """
    stereo = str(config.get("stereo", "?"))
    source = _SOURCE_NAMES.get(stereo, stereo)
    preset = config.get("elas_preset")   # the matcher's preset (the key predates others)
    if preset and stereo not in ("gt", "precomputed"):
        source += f" ({preset} preset)"
    if config.get("stereo_params"):
        source += " " + ", ".join(f"{k}={v}" for k, v in config["stereo_params"].items())
    name = Path(str(config.get("dataset", ""))).name or str(config.get("dataset", "?"))
    frames = config.get("frames")
    return f"{name}: disparity {source}" + (f", {frames} frames" if frames else "")


def classes_with_legend(classes: np.ndarray) -> np.ndarray:
    """A prediction-class image (:func:`bvs.ground.prediction_classes`) with the legend
    of figure 4.8 drawn in a band below it: one swatch per class in its colour, labelled
    ``TP: accessible, found`` etc. (just ``TP`` where the band is narrow). The image
    rows above the band are the class image unchanged, and the band uses only the four
    class colours (text without anti-aliasing).

    Examples
    --------
    >>> img = classes_with_legend(ground.prediction_classes(np.ones((40, 200)),
    ...                                                     np.ones((40, 200))))
    >>> img.shape[0] > 40, len({tuple(p) for p in img.reshape(-1, 3).tolist()})
    (True, 4)
    """
    h, w = classes.shape[:2]
    colours = ground.PREDICTION_COLOURS
    font = cv2.FONT_HERSHEY_SIMPLEX
    band = max(20, min(40, w // 24))
    scale = cv2.getFontScaleFromHeight(font, int(band * 0.55), 1)
    cell = w // len(CLASS_LEGEND)

    def fits(labels: list[str], s: float) -> bool:
        return all(cv2.getTextSize(t, font, s, 1)[0][0] <= cell - 4 for t in labels)

    long_fits = fits([f"{k}: {text}" for k, text, _ in CLASS_LEGEND], scale)
    while not long_fits and scale > 0.2 and not fits([k for k, _, _ in CLASS_LEGEND], scale):
        scale *= 0.85
    legend = np.empty((band, w, 3), np.uint8)
    for i, (key, text, ink) in enumerate(CLASS_LEGEND):
        x0 = i * cell
        x1 = w if i == len(CLASS_LEGEND) - 1 else x0 + cell
        legend[:, x0:x1] = colours[key]
        label = f"{key}: {text}" if long_fits else key
        size = cv2.getTextSize(label, font, scale, 1)[0]
        org = (x0 + max(1, (x1 - x0 - size[0]) // 2), (band + size[1]) // 2)
        # text drawn on a mask and thresholded: putText may anti-alias whatever the
        # line type (OpenCV 5), and blended pixels would be colours of no class
        mask = np.zeros((band, w), np.uint8)
        cv2.putText(mask, label, org, font, scale, 255, 1, cv2.LINE_8)
        legend[mask > 127] = colours[ink]
    return np.vstack([classes, legend])


def plot_roc_pr_grid(results: list[FrameResult], videos: list[str], path: str | Path,
                     per_row: int = 5, title: str | None = None) -> Path:
    """Per-video mean ROC (top) and PR (bottom) curves with a ±1 std band, one column
    per video, ``per_row`` videos per row of the grid, under ``title`` (see
    :func:`figure_title`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = max(len(videos), 1)
    cols = min(per_row, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(2.6 * cols, 5.0 * rows), squeeze=False)
    by_video: dict[str, list[FrameResult]] = {v: [] for v in videos}
    for r in results:
        by_video.setdefault(r.video, []).append(r)
    for i, v in enumerate(videos):
        ax_roc = axes[2 * (i // cols), i % cols]
        ax_pr = axes[2 * (i // cols) + 1, i % cols]
        curves = [r.curve() for r in by_video[v]]
        roc_m, roc_s = mean_roc_curve([resample_roc(c) for c in curves]) if curves else (
            np.full(GRID.shape, np.nan),) * 2
        pr_m, pr_s = mean_pr_curve([resample_pr(c) for c in curves]) if curves else (
            np.full(GRID.shape, np.nan),) * 2
        for ax, m, s, xl, yl in ((ax_roc, roc_m, roc_s, "FPR", "TPR"),
                                 (ax_pr, pr_m, pr_s, "recall", "precision")):
            ax.fill_between(GRID, np.clip(m - s, 0, 1), np.clip(m + s, 0, 1), color="C0",
                            alpha=0.2, linewidth=0)
            ax.plot(GRID, m, color="C0", linewidth=1.5)
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1.02)
            ax.set_xlabel(xl, fontsize=7)
            ax.set_ylabel(yl, fontsize=7)
            ax.tick_params(labelsize=6)
            ax.grid(alpha=0.3)
        ax_roc.plot([0, 1], [0, 1], color="0.6", linewidth=0.8, linestyle="--")
        ax_roc.set_title(f"({_roman(i + 1)}) {v} ({len(curves)})", fontsize=8)
    for j in range(len(videos), rows * cols):
        axes[2 * (j // cols), j % cols].axis("off")
        axes[2 * (j // cols) + 1, j % cols].axis("off")
    if title:
        sep = " — " if cols >= 3 else "\n"     # a narrow grid gets two lines
        fig.suptitle(f"ROC (top) and PR (bottom) per video{sep}{title}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _roman(n: int) -> str:
    vals = ((10, "x"), (9, "ix"), (5, "v"), (4, "iv"), (1, "i"))
    out = ""
    for v, s in vals:
        while n >= v:
            out += s
            n -= v
    return out


def example_frames(results: list[FrameResult], k: int = 3, key: str = "auc_roc"
                   ) -> tuple[list[FrameResult], list[FrameResult]]:
    """The ``k`` best and ``k`` worst frames by ``key`` (NaN frames skipped; ties by
    video and frame for a stable choice)."""
    scored = [r for r in results if np.isfinite(r.metrics.get(key, np.nan))]
    scored.sort(key=lambda r: (-r.metrics[key], r.video, r.frame))
    best = scored[:k]
    worst = [r for r in scored[::-1] if r not in best][:k]
    return best, worst


def _rgb(bgr: np.ndarray) -> np.ndarray:
    if bgr.ndim == 2:
        return np.repeat(bgr[..., None], 3, axis=2)
    return bgr[..., ::-1]


def plot_examples(results: list[FrameResult], dataset: Dataset, out_dir: str | Path,
                  block_size: int, threshold: float, k: int = 3,
                  title: str | None = None) -> list[Path]:
    """Write ``best.png`` and ``worst.png`` (columns: frames; rows: (i) original with the
    label outlined in red, (ii) ground truth, (iii) prediction, (iv) ROC, (v) PR; under
    ``title``) and for each example ``{best|worst}_{n}_{video}_{frame}_classes.png``
    (figure 4.8 colours: TP green, FN yellow, FP red, TN blue, with the legend drawn below,
    see :func:`classes_with_legend`)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    best, worst = example_frames(results, k)
    written = []
    for tag, chosen in (("best", best), ("worst", worst)):
        if not chosen:
            continue
        fig, axes = plt.subplots(5, len(chosen), figsize=(3.2 * len(chosen), 11.5),
                                 squeeze=False)
        for j, r in enumerate(chosen):
            img = dataset.left(r.video, r.frame)
            truth = dataset.label(r.video, r.frame)
            pred = r.prediction(threshold, block_size)
            outlined = _rgb(img).copy()
            contours, _ = cv2.findContours(truth.astype(np.uint8), cv2.RETR_EXTERNAL,
                                           cv2.CHAIN_APPROX_SIMPLE)
            outlined = np.ascontiguousarray(outlined)
            cv2.drawContours(outlined, contours, -1, (255, 0, 0), 2)
            classes = ground.prediction_classes(pred, truth)
            name = f"{tag}_{j + 1}_{r.video}_{r.frame:05d}_classes.png"
            cv2.imwrite(str(out_dir / name), classes_with_legend(classes))
            written.append(out_dir / name)
            c = r.curve()
            panels = [(outlined, "(i) original"), (truth, "(ii) ground truth"),
                      (pred, "(iii) prediction")]
            for i, (im, panel) in enumerate(panels):
                ax = axes[i, j]
                if im.dtype == bool:
                    ax.imshow(im.astype(np.uint8), cmap="gray", vmin=0, vmax=1)
                else:
                    ax.imshow(im)
                ax.set_title(panel if i else f"{r.video} #{r.frame}\n{panel}", fontsize=8)
                ax.set_xticks([])
                ax.set_yticks([])
            ax = axes[3, j]
            ax.plot(c.fpr, c.tpr, color="C0")
            ax.plot([0, 1], [0, 1], color="0.6", linestyle="--", linewidth=0.8)
            ax.set_title(f"(iv) ROC, ∫ = {r.metrics['auc_roc']:.3f}", fontsize=8)
            ax.set_xlabel("FPR", fontsize=7)
            ax.set_ylabel("TPR", fontsize=7)
            ax = axes[4, j]
            ax.step(c.recall, c.precision, where="pre", color="C1")
            ax.set_title(f"(v) PR, ∫ = {r.metrics['auc_pr']:.3f}", fontsize=8)
            ax.set_xlabel("recall", fontsize=7)
            ax.set_ylabel("precision", fontsize=7)
            for ax in axes[3:, j]:
                ax.set_xlim(0, 1)
                ax.set_ylim(0, 1.02)
                ax.tick_params(labelsize=6)
                ax.grid(alpha=0.3)
        if title:
            fig.suptitle(f"{tag} {len(chosen)} frames by ∫ROC — {title}", fontsize=9)
        fig.tight_layout()
        p = out_dir / f"{tag}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        written.append(p)
    return written
