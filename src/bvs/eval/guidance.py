"""``bvs eval --guidance``: the guidance (:func:`bvs.guide.advise`) measured on known answers.

For every labelled frame, in frame order, two advice sequences are computed with the
same camera (the dataset's ``calib.yml``) and the same advise settings:

* the **reference**: ground-truth disparity (``meta/gt_disparity``) and the ground-truth
  accessible section (``meta/section``);
* the **estimate**: the chosen disparity source (``--stereo``) and ground detector
  (``--detector``) at its operating threshold;
* and, to show what the accessible section alone tells, the **ground-only** advice: the
  estimate with the disparity kept only on the detected accessible pixels, so that
  nothing above the ground (an overhanging sign) can end the free path.

Consecutive frames are smoothed as the Guide module does (``previous``); a gap in the
labelled frames (every 5th frame in the thesis layout) starts a new sequence.

Metrics (per video and overall, pooled over the frames of all videos; "blocked" is the
positive class):

* ``blocked_precision`` = TP / (TP + FP) (false alarms lower it) and ``blocked_recall`` =
  TP / (TP + FN) (missed obstacles lower it); NaN without any predicted / reference
  blocked frame;
* ``heading_median_deg``, ``heading_p90_deg``: median and 90th percentile of
  ``|heading_est - heading_ref|`` over all frames;
* ``free_rel_median``: median of ``|free_est - free_ref| / free_ref`` over the frames with
  ``free_ref > 0``;
* alert latency: for each *alert* (a run of consecutive blocked reference frames), the
  frames from its first frame to the first blocked estimate within it;
  ``latency_median_frames`` and ``latency_max_frames`` over the alerts caught,
  ``alerts`` and ``missed_alerts`` (no blocked estimate during the whole run);
* ``ground_only_recall``: ``blocked_recall`` of the ground-only advice.
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..dataset import Dataset, DatasetError, layout
from .aggregate import json_safe

__all__ = ["GUIDANCE_KEYS", "ORACLE", "AdviceRecord", "alert_latencies", "blocked_agreement",
           "evaluate_guidance", "guidance_for", "guidance_json", "guidance_metrics",
           "guidance_table_md", "guidance_text", "write_guidance"]

log = logging.getLogger("bvs.eval")

#: ``detector`` name of the oracle: the ground-truth section as the estimate's section.
ORACLE = "labels"

#: The figures of every video and of ``overall``, in table order.
GUIDANCE_KEYS = ("frames", "blocked_ref", "blocked_precision", "blocked_recall",
                 "heading_median_deg", "heading_p90_deg", "free_rel_median", "alerts",
                 "missed_alerts", "latency_median_frames", "latency_max_frames",
                 "ground_only_recall")
_TITLES = {"frames": "frames", "blocked_ref": "blocked (ref)", "blocked_precision":
           "P(blocked)", "blocked_recall": "R(blocked)", "heading_median_deg":
           "|Δheading| med °", "heading_p90_deg": "|Δheading| p90 °", "free_rel_median":
           "free dist. rel. err. med", "alerts": "alerts", "missed_alerts": "missed",
           "latency_median_frames": "latency med (frames)", "latency_max_frames":
           "latency max", "ground_only_recall": "R(blocked) ground only"}


@dataclass(frozen=True)
class AdviceRecord:
    """The advice of one frame as the evaluation compares it (reference vs estimate)."""

    video: str
    frame: int
    ref_free: float
    ref_heading: float
    ref_blocked: bool
    est_free: float
    est_heading: float
    est_blocked: bool
    ground_only_free: float = float("nan")
    ground_only_blocked: bool = False


def blocked_agreement(ref: np.ndarray, est: np.ndarray) -> dict[str, float]:
    """Confusion counts, precision and recall of "blocked" (the positive class).

    Examples
    --------
    >>> r = blocked_agreement(np.array([0, 1, 1, 1, 0]), np.array([0, 0, 1, 1, 1]))
    >>> r["tp"], r["fp"], r["fn"], r["precision"], r["recall"]
    (2, 1, 1, 0.6666666666666666, 0.6666666666666666)
    """
    ref, est = np.asarray(ref, bool), np.asarray(est, bool)
    tp, fp = int((ref & est).sum()), int((~ref & est).sum())
    fn, tn = int((ref & ~est).sum()), int((~ref & ~est).sum())
    return {"tp": tp, "fp": fp, "fn": fn, "tn": tn,
            "precision": tp / (tp + fp) if tp + fp else float("nan"),
            "recall": tp / (tp + fn) if tp + fn else float("nan")}


def alert_latencies(frames, ref_blocked, est_blocked) -> tuple[list[int], int]:
    """Alert latencies in frames, and the number of alerts missed.

    An alert is a run of blocked reference frames (consecutive in ``frames``); its
    latency is ``frame of the first blocked estimate in the run - first frame of the
    run`` (0 when the estimate is blocked at once). A run without any blocked estimate is
    missed.

    Examples
    --------
    >>> alert_latencies(range(10), [0, 1, 1, 1, 0, 0, 1, 1, 0, 0],
    ...                 [0, 0, 0, 1, 0, 0, 0, 0, 0, 1])
    ([2], 1)
    """
    frames = [int(f) for f in frames]
    ref, est = list(map(bool, ref_blocked)), list(map(bool, est_blocked))
    lat, missed = [], 0
    i, n = 0, len(frames)
    while i < n:
        if not ref[i]:
            i += 1
            continue
        j = i          # the run goes on while the reference stays blocked, frame by frame
        while j + 1 < n and ref[j + 1] and frames[j + 1] == frames[j] + 1:
            j += 1
        hit = next((k for k in range(i, j + 1) if est[k]), None)
        if hit is None:
            missed += 1
        else:
            lat.append(frames[hit] - frames[i])
        i = j + 1
    return lat, missed


def guidance_metrics(records: list[AdviceRecord]) -> dict[str, float]:
    """The figures of :data:`GUIDANCE_KEYS` over ``records`` (one video's, in frame order,
    or several videos' one after the other; alerts never span two videos).

    Examples
    --------
    >>> recs = [AdviceRecord("v", k, 10 - 2 * k, 0.0, k >= 4, 10 - 2 * k, 4.0, k >= 5)
    ...         for k in range(6)]
    >>> m = guidance_metrics(recs)
    >>> m["blocked_recall"], m["blocked_precision"], m["heading_median_deg"]
    (0.5, 1.0, 4.0)
    >>> m["alerts"], m["latency_median_frames"], m["free_rel_median"]
    (1, 1.0, 0.0)
    """
    nan = float("nan")
    out: dict[str, float] = dict.fromkeys(GUIDANCE_KEYS, nan)
    out["frames"] = len(records)
    if not records:
        return out
    ref_b = np.array([r.ref_blocked for r in records])
    est_b = np.array([r.est_blocked for r in records])
    agree = blocked_agreement(ref_b, est_b)
    out["blocked_ref"] = int(ref_b.sum())
    out["blocked_precision"], out["blocked_recall"] = agree["precision"], agree["recall"]
    dh = np.abs(np.array([r.est_heading - r.ref_heading for r in records]))
    out["heading_median_deg"] = float(np.median(dh))
    out["heading_p90_deg"] = float(np.percentile(dh, 90))
    ref_f = np.array([r.ref_free for r in records])
    est_f = np.array([r.est_free for r in records])
    ok = ref_f > 0
    if ok.any():
        out["free_rel_median"] = float(np.median(np.abs(est_f[ok] - ref_f[ok]) / ref_f[ok]))
    lat: list[int] = []
    missed = 0
    start = 0
    for k in range(1, len(records) + 1):   # per video: alerts never cross videos
        if k == len(records) or records[k].video != records[start].video:
            seg = records[start:k]
            la, mi = alert_latencies([r.frame for r in seg], [r.ref_blocked for r in seg],
                                     [r.est_blocked for r in seg])
            lat += la
            missed += mi
            start = k
    out["alerts"] = len(lat) + missed
    out["missed_alerts"] = missed
    if lat:
        out["latency_median_frames"] = float(np.median(lat))
        out["latency_max_frames"] = float(max(lat))
    go = np.array([r.ground_only_blocked for r in records])
    if not all(np.isnan(r.ground_only_free) for r in records):
        out["ground_only_recall"] = blocked_agreement(ref_b, go)["recall"]
    return out


# -- computing the advice ----------------------------------------------------------------

def _camera(root: Path, shape: tuple[int, int]):
    """The dataset's camera, scaled when its maps are smaller than the calibration."""
    import cv2

    from ..guide import Camera

    path = layout.calib_path(root)
    if not path.is_file():
        raise DatasetError(f"{path}: --guidance needs the dataset's calibration file "
                           "(focal length, baseline, principal point)")
    cam = Camera.from_calibration(path)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        width = fs.getNode("image_width").real()        # 0 when absent
        size = fs.getNode("image_size")
        if not width and size.isSeq() and size.size() >= 1:
            width = size.at(0).real()
    finally:
        fs.release()
    if width and abs(width - shape[1]) > 0.5:      # maps at another resolution
        cam = cam.scaled(shape[1] / float(width))
    return cam


def _video_records(job: tuple) -> list[AdviceRecord]:
    """The advice records of one video (frames in order): the pool's work item."""
    from ..ground import registry
    from ..guide import advise
    from .detectors import shared_disparity

    (root, video, frames, stereo, stereo_params, detector, det_params, disparity_dir,
     advise_kw) = job
    root = Path(root)
    ds = Dataset(root)
    det = None if detector == ORACLE else registry.get(detector)
    threshold = None if det is None else det.threshold(det.resolve(det_params))
    camera = None
    ref_prev = est_prev = go_prev = None
    state = None
    out = []
    for k, frame in enumerate(frames):
        fresh = k == 0 or frame != frames[k - 1] + 1   # smoothing needs consecutive frames
        if fresh:
            ref_prev = est_prev = go_prev = state = None
        try:
            gt = ds.gt_disparity(video, frame)
            label = ds.label(video, frame)
            disp = shared_disparity(ds, video, frame, stereo, dict(stereo_params),
                                    disparity_dir)
        except (OSError, ValueError) as exc:
            raise DatasetError(f"{root}: video {video!r} frame {frame}: "
                               f"{type(exc).__name__}: {exc}") from None
        if camera is None:
            camera = _camera(root, gt.shape)
        if det is None:                        # the oracle: the ground-truth section
            mask = label
        else:
            run = det.run(disp, det_params, camera=camera if det.needs_camera else None,
                          state=state)
            state = run.state
            mask = run.score <= threshold
        ref = advise(gt, label, camera, previous=ref_prev, **advise_kw)
        est = advise(disp, mask, camera, previous=est_prev, **advise_kw)
        ground_only = np.where(mask, disp, -1.0).astype(np.float32)
        go = advise(ground_only, mask, camera, previous=go_prev, **advise_kw)
        ref_prev, est_prev, go_prev = ref, est, go
        out.append(AdviceRecord(video, int(frame), ref.free_distance_m, ref.heading_deg,
                                ref.blocked, est.free_distance_m, est.heading_deg,
                                est.blocked, go.free_distance_m, go.blocked))
    return out


def evaluate_guidance(dataset: str | os.PathLike, out: str | os.PathLike | None = None, *,
                      stereo: str = "gt", stereo_params: dict[str, Any] | None = None,
                      detector: str = "thesis", detector_params: dict[str, Any] | None = None,
                      videos: list[str] | None = None, workers: int = 1,
                      progress: bool = True, disparity_dir: str | os.PathLike | None = None,
                      corridor_width: float = 0.8, stop_distance: float = 1.5,
                      max_range: float = 10.0) -> dict[str, Any]:
    """Guidance metrics of a dataset: the estimate's advice against the reference's.

    Parameters
    ----------
    dataset : path
        Dataset in the thesis layout with ``calib.yml``, ``meta/gt_disparity`` and
        ``meta/section`` (``bvs sim`` writes all three).
    out : path, optional
        Writes ``guidance.json``, ``guidance.md`` and ``guidance_frames.csv`` there.
    stereo, stereo_params : disparity source of the estimate and its typed parameters
        (as :func:`bvs.eval.evaluate`).
    detector, detector_params : a detector of :mod:`bvs.ground.registry` and its
        parameters (overrides of its defaults; for the thesis' ``block_size``,
        ``max_deviation``, ``min_valid_fraction``), used at its operating threshold;
        :data:`ORACLE` (``"labels"``) takes the ground-truth section instead, so that
        only the disparity differs from the reference.
    videos : list of str, optional
        Only these videos.
    workers : int
        Processes (one video each).
    progress : bool
        Show a tqdm progress bar (videos).
    disparity_dir : path, optional
        Where the estimate's disparities are kept and reused
        (:func:`bvs.eval.detectors.shared_disparity`).
    corridor_width, stop_distance, max_range : :func:`bvs.guide.advise` settings.

    Returns
    -------
    dict
        ``videos`` (per video: :data:`GUIDANCE_KEYS`), ``overall`` (pooled) and ``config``.
    """
    from ..ground import registry

    root = Path(dataset)
    ds = Dataset(root, videos)
    names = ds.videos
    det_params = dict(detector_params or {})
    if detector != ORACLE:
        registry.get(detector).resolve(det_params)   # unknown names fail before any work
    advise_kw = dict(corridor_width=float(corridor_width), stop_distance=float(stop_distance),
                     max_range=float(max_range))
    jobs = [(str(root), v, ds.labelled(v), stereo, dict(stereo_params or {}), detector,
             det_params, str(disparity_dir) if disparity_dir else None, advise_kw)
            for v in names]
    jobs = [j for j in jobs if j[2]]
    if not jobs:
        raise DatasetError(f"{root}: no labelled frames for --guidance")
    from .engine import run_tasks  # the one engine of bvs eval (Dask for workers > 1)

    done, _ = run_tasks(_video_records, [(j,) for j in jobs],
                        labels=[{"video": j[1]} for j in jobs], workers=workers,
                        progress=progress, desc="bvs eval --guidance", unit="video")
    by_video: dict[str, list[AdviceRecord]] = {j[1]: r for j, r in zip(jobs, done, strict=True)}
    order = [j[1] for j in jobs]
    records = [r for v in order for r in by_video[v]]
    res = {
        "videos": {v: guidance_metrics(by_video[v]) for v in order},
        "overall": guidance_metrics(records),
        "config": {"stereo": stereo, "stereo_params": dict(stereo_params or {}),
                   "detector": detector, "detector_params": det_params,
                   "dataset": str(root.resolve()), **advise_kw,
                   "reference": "ground-truth disparity and ground-truth labels",
                   "smoothing": "previous advice on consecutive labelled frames",
                   "pooling": "overall: all frames (and alerts) of all videos"},
        "records": records,
    }
    if out is not None:
        write_guidance(res, out)
    return res


def guidance_for(root: str | os.PathLike, out: str | os.PathLike | None, settings: Any,
                 videos: list[str], workers: int = 1, progress: bool = True,
                 disparity_dir: str | os.PathLike | None = None) -> dict[str, Any]:
    """The guidance part of :func:`bvs.eval.evaluate` (``guidance=True``): the estimate
    uses the evaluation's ``Settings`` (disparity source, detector and its parameters);
    writes the guidance reports to ``out`` and returns their JSON content."""
    from .detectors import detector_params

    params = detector_params(settings.detector, settings)
    res = evaluate_guidance(root, out, stereo=settings.stereo,
                            stereo_params=settings.stereo_params, detector=settings.detector,
                            detector_params=params, videos=videos, workers=workers,
                            progress=progress, disparity_dir=disparity_dir)
    return guidance_json(res)


# -- reports -----------------------------------------------------------------------------

def _fmt(v: Any) -> str:
    """A table cell: integers as such, other numbers with 3 significant digits, NaN/None –."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "–"
    if isinstance(v, (int, np.integer)) or float(v).is_integer():
        return str(int(v))
    return f"{float(v):.3g}"


def guidance_table_md(res: dict[str, Any]) -> str:
    """The guidance figures as a Markdown table (one row per video, then overall)."""
    cols = list(GUIDANCE_KEYS)
    lines = ["| video | " + " | ".join(_TITLES[k] for k in cols) + " |",
             "|---|" + "---:|" * len(cols)]
    rows = list(res["videos"].items()) + [("**overall**", res["overall"])]
    for name, m in rows:
        lines.append(f"| {name} | " + " | ".join(_fmt(m[k]) for k in cols) + " |")
    cfg = res.get("config", {})
    lines.append("")
    lines.append(f"Estimate: disparity {cfg.get('stereo')}, detector {cfg.get('detector')}; "
                 "reference: ground-truth disparity and labels; corridor "
                 f"{cfg.get('corridor_width')} m, stop distance {cfg.get('stop_distance')} m, "
                 f"max range {cfg.get('max_range')} m (docs/guidance.md, Evaluation).")
    return "\n".join(lines) + "\n"


def guidance_text(res: dict[str, Any], out: str | os.PathLike | None = None) -> str:
    """A few lines of the overall guidance figures, as ``bvs eval --guidance`` prints them."""
    m = res["overall"]
    where = f" (per video: {Path(out) / 'guidance.md'})" if out is not None else ""
    return (f"guidance{where}: {_fmt(m['frames'])} frames, {_fmt(m['blocked_ref'])} blocked "
            f"in the reference; blocked precision {_fmt(m['blocked_precision'])}, recall "
            f"{_fmt(m['blocked_recall'])} (ground only {_fmt(m['ground_only_recall'])}); "
            f"|Δheading| median {_fmt(m['heading_median_deg'])}°, p90 "
            f"{_fmt(m['heading_p90_deg'])}°; free distance median rel. error "
            f"{_fmt(m['free_rel_median'])}; {_fmt(m['alerts'])} alerts, "
            f"{_fmt(m['missed_alerts'])} missed, latency median "
            f"{_fmt(m['latency_median_frames'])} frames")


def guidance_json(res: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready part of a guidance result (without the per-frame records)."""
    return json_safe({k: v for k, v in res.items() if k != "records"})


def write_guidance(res: dict[str, Any], out: str | os.PathLike) -> list[Path]:
    """Write ``guidance.json``, ``guidance.md`` and ``guidance_frames.csv`` to ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "guidance.json", out / "guidance.md", out / "guidance_frames.csv"]
    paths[0].write_text(json.dumps(guidance_json(res), indent=2, ensure_ascii=False) + "\n")
    paths[1].write_text(guidance_table_md(res))
    fields = list(asdict(res["records"][0])) if res.get("records") else [
        f for f in AdviceRecord.__dataclass_fields__]
    lines = [",".join(fields)]
    for r in res.get("records", []):
        lines.append(",".join(str(v) for v in asdict(r).values()))
    paths[2].write_text("\n".join(lines) + "\n")
    return paths
