"""``bvs.eval.evaluate``: the thesis evaluation (section 4.3) of a whole dataset."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import ground
from ..dataset import Dataset, DatasetError, require
from .aggregate import aggregate, json_safe
from .cache import clean_stale
from .frame import FrameResult, Settings, evaluate_frame
from .metrics import METRIC_KEYS
from .sources import sources
from .tables import table_csv, table_md

__all__ = ["evaluate", "parse_settings", "write_report"]

log = logging.getLogger("bvs.eval")

def parse_settings(assignments: list[str] | None, stereo: str = "gt") -> dict[str, Any]:
    """Turn ``--set`` texts into typed :func:`evaluate` keyword arguments.

    ``ground.NAME`` (:data:`bvs.ground.PARAMETERS`, either spelling) and the section of
    the ``stereo`` matcher (``elas.NAME``, ``sgbm.NAME``; see
    :mod:`bvs.stereo.registry`, going to ``stereo_params``), in the grammar and with the
    value parser of the config (:func:`bvs.parameters.parse_assignments`).

    Examples
    --------
    >>> parse_settings(["ground.blockSize=16", "elas.disp_max=128"], "elas")
    {'block_size': 16, 'stereo_params': {'disp_max': 128}}
    """
    from ..parameters import parse_assignments
    from ..stereo import registry
    from .detectors import ground_params, split_ground

    sections = {"ground": ground_params()}
    if stereo in registry.names():
        method = registry.get(stereo)
        sections[method.section] = method.params
        unavailable = registry.unavailable_sections(method)
    else:
        unavailable = {sec: f"{sec} parameters are for a stereo matcher as --stereo, not "
                       f"--stereo {stereo}" for sec in registry.sections()}
    typed = parse_assignments(assignments or (), sections, unavailable)
    by_detector = split_ground(typed.pop("ground"))
    out: dict[str, Any] = dict(by_detector.pop("thesis", {}))
    if by_detector:
        out["detector_params"] = by_detector
    params = next(iter(typed.values()), {})
    if params:
        out["stereo_params"] = params
    return out


def _announce_compile(stereo: str) -> None:
    """One line when the matcher compiles first (ELAS with a cold numba cache)."""
    from ..stereo import registry

    method = registry.get(stereo) if stereo in registry.names() else None
    if method is not None and method.compile_pending is not None and method.compile_pending():
        log.info("%s", method.compile_message)


def _check_search_range(ds: Dataset, task: tuple[str, int], stereo: str,
                        params: dict[str, Any]) -> None:
    """Warn when an OpenCV matcher's numDisparities stops short of the first frame's
    disparities (a quick estimate; :func:`bvs.stereo.search.search_range_warning`)."""
    from ..stereo import registry

    method = registry.get(stereo) if stereo in registry.names() else None
    if method is None or "numDisparities" not in method.params.names():
        return
    from ..stereo.search import search_range_warning

    full = {**method.params.defaults(), **params}
    video, frame = task
    warning = search_range_warning(ds.left(video, frame, grey=True),
                                   ds.right(video, frame, grey=True), full["minDisparity"],
                                   full["numDisparities"], method.section)
    if warning:
        log.warning("%s (video %s frame %d)", warning, video, frame)


def _default_preset(stereo: str) -> str | None:
    """The preset the matcher ran with (its registry default), None for the others."""
    from ..stereo import registry

    return registry.get(stereo).default_preset if stereo in registry.names() else None


def _worker(args: tuple) -> FrameResult:
    try:
        return evaluate_frame(*args)
    except DatasetError:
        raise
    except (OSError, ValueError) as exc:   # unreadable file, bad array: name the frame
        raise DatasetError(f"{args[0]}: video {args[1]!r} frame {args[2]}: "
                           f"{type(exc).__name__}: {exc}") from None


def evaluate(dataset: str | os.PathLike, out: str | os.PathLike | None = None, *,
             stereo: str = "gt", block_size: int = ground.DEFAULT_BLOCK_SIZE,
             max_deviation: float = ground.DEFAULT_MAX_DEVIATION,
             max_deviation_degrees: float | None = None,
             min_valid_fraction: float = ground.DEFAULT_MIN_VALID_FRACTION,
             stereo_params: dict[str, Any] | None = None, videos: list[str] | None = None,
             workers: int = 1, progress: bool = True, cache: bool = True,
             plots: bool = True, return_frames: bool = False, detector: str = "thesis",
             detector_params: dict[str, Any] | None = None,
             disparity_dir: str | os.PathLike | None = None,
             guidance: bool = False, scheduler: str | None = None,
             client: Any = None) -> dict[str, Any]:
    """Evaluate the ground detection on every labelled frame of a dataset (thesis 4.3).

    Parameters
    ----------
    dataset : path
        Dataset folder in the thesis layout (:mod:`bvs.dataset.layout`); checked first,
        failing fast with the ``bvs dataset check`` messages.
    out : path, optional
        Output folder: ``results.json``, ``table.md``, ``table.csv``, ``frames.csv``
        (per-frame figures), ``plots/roc_pr_grid.png``, ``examples/`` and the per-frame
        ``cache/``.
        Without it nothing is written (and nothing cached).
    stereo : str
        Disparity source: a matcher of :mod:`bvs.stereo.registry` (``elas`` with its
        default preset, the thesis' StereoELAS settings; ``sgbm``, ``sgbm3way``, ``bm``,
        ...), ``precomputed`` (``meta/disparities``) or ``gt`` (``meta/gt_disparity``).
    block_size, max_deviation, min_valid_fraction : ground detection settings
        (:func:`bvs.ground.detect`); ``max_deviation`` is also the fixed threshold of
        F0.5, F1 and accuracy. ``max_deviation_degrees`` overrides it when > 0.
    stereo_params : dict, optional
        Typed parameters of the matcher (its registry entry's ``params``, e.g.
        :class:`bvs.elas.Params` names for ELAS); text is parsed by
        :func:`parse_settings`.
    videos : list of str, optional
        Only these videos (default: all of the dataset).
    workers : int
        Processes of a local Dask cluster; 1 runs in this process
        (:mod:`bvs.eval.engine`).
    scheduler, client : optional
        Run on an existing Dask cluster instead (``tcp://HOST:PORT`` or a
        ``distributed.Client``); the dataset and ``out`` must then be on a path every
        worker sees under the same name.
    progress : bool
        Show a tqdm progress bar.
    cache : bool
        Reuse per-frame results under ``out/cache/`` (keyed by the settings and the
        input files' size and time); re-plotting then recomputes nothing.
    plots : bool
        Write the plots and examples.
    return_frames : bool
        Also return the :class:`FrameResult` list under the key ``"frames"``.
    detector : str
        A detector of :mod:`bvs.ground.registry` (default the thesis'); the thesis takes
        the three settings above, any other ``detector_params`` (typed, by its parameter
        names; its operating threshold is then the fixed threshold).
    detector_params : dict, optional
        Parameters of ``detector``, or ``{NAME: {...}}`` by detector (as
        :func:`parse_settings` returns them; the entry of ``detector`` is used).
    disparity_dir : path, optional
        Keep each frame's disparity there (and reuse it) for the other detectors of a
        comparison (:func:`bvs.eval.compare.compare`); not with ``cache=False``.
    guidance : bool
        Also compare the guidance advice with the ground truth's
        (:mod:`bvs.eval.guidance`; ``bvs eval --guidance``), under the key ``guidance``
        and in ``guidance.md`` / ``guidance.json`` / ``guidance_frames.csv``; the
        disparities are then kept under ``out/cache/disparity`` for it.

    Returns
    -------
    dict
        The ``results.json`` content (``videos``, ``overall``, ``config``).
    """
    if stereo not in sources():
        raise DatasetError(f"unknown stereo source {stereo!r}; one of {', '.join(sources())}")
    max_deviation = ground.max_deviation(max_deviation, max_deviation_degrees)
    g = {p.name: p for p in ground.PARAMETERS}      # typed values only: text is parsed
    settings = Settings(stereo=stereo,                # by parse_settings / the CLI
                        block_size=g["block_size"].typed(block_size, "block_size"),
                        max_deviation=g["max_deviation"].typed(max_deviation,
                                                               "max_deviation"),
                        min_valid_fraction=g["min_valid_fraction"].typed(
                            min_valid_fraction, "min_valid_fraction"),
                        stereo_params=dict(stereo_params or {}),
                        **_detector_settings(detector, detector_params))
    if settings.block_size < 2:
        raise DatasetError(f"ground.block_size must be >= 2, got {block_size}")
    root = Path(dataset)
    require(root, stereo, videos)
    ds = Dataset(root, videos)
    names = ds.videos
    tasks = [(n, f) for n in names for f in ds.labelled(n)]
    if not tasks:
        raise DatasetError(f"{root}: no labelled frames")
    out_dir = Path(out) if out is not None else None
    cache_dir = (out_dir / "cache" / settings.key()) if (out_dir is not None and cache) else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    if cache_dir is not None:
        clean_stale(cache_dir.parent)   # temporary files of crashed runs
    if guidance and disparity_dir is None and out_dir is not None:
        disparity_dir = out_dir / "cache" / "disparity"   # matched once for both parts
    disparity_dir = Path(disparity_dir, settings.stereo) if disparity_dir and cache else None
    jobs = [(str(root.resolve()), v, f, settings,   # absolute: workers may run elsewhere
             str(cache_dir.resolve()) if cache_dir else None,
             str(disparity_dir.resolve()) if disparity_dir else None) for v, f in tasks]
    _announce_compile(stereo)
    _check_search_range(ds, tasks[0], stereo, settings.stereo_params)
    results = _run(jobs, workers, progress, scheduler, client)
    order = {t: i for i, t in enumerate(tasks)}
    results.sort(key=lambda r: order[(r.video, r.frame)])
    hits = sum(r.cached for r in results)
    if hits:
        log.info("%d of %d frames from the cache", hits, len(results))
    config = {
        **_detector_config(settings),
        "stereo": stereo, "block_size": settings.block_size,
        "max_deviation": settings.max_deviation,
        "max_deviation_degrees": float(np.rad2deg(settings.max_deviation)),
        "min_valid_fraction": settings.min_valid_fraction,
        "fixed_threshold": _fixed_threshold(settings),
        "stereo_params": settings.stereo_params,
        "elas_preset": _default_preset(stereo),
        "dataset": str(root.resolve()), "videos": names, "frames": len(results),
        "threshold_sweep": "every distinct critical-threshold value",
        "auc_roc_rule": "trapezoid", "auc_pr_rule": "step (average precision)",
        "best": "maximum over thresholds per frame, each figure separately",
        "std": "population (ddof=0) over frames; overall.std = mean of per-video std",
        "tpr": "TP/(TP+FN) (thesis eq. 4.5 misprints TP/(TP+FP))",
    }
    res = aggregate([(r.video, r.metrics) for r in results], names, config)
    if guidance:
        from .guidance import guidance_for

        res["guidance"] = guidance_for(root, out_dir, settings, names, workers, progress,
                                       disparity_dir)
    if out_dir is not None:
        write_report(res, results, ds, out_dir, plots=plots)
    if return_frames:
        res["frames"] = results
    return res


def _detector_settings(name: str, params: dict[str, Any] | None) -> dict[str, Any]:
    """The ``Settings`` fields of a detector: its name and checked typed parameters."""
    from ..ground import registry

    det = registry.get(name)
    params = dict(params or {})
    if name in params or any(isinstance(v, dict) for v in params.values()):
        params = params.get(name, {})          # the by-detector form of parse_settings
    if name == "thesis":
        if params:
            raise DatasetError("the thesis detector's parameters are evaluate()'s "
                               "block_size, max_deviation and min_valid_fraction")
        return {}
    det.resolve(params)                         # unknown names and types fail here
    return {"detector": det.name, "detector_params": params}


def _fixed_threshold(settings: Settings) -> float:
    from ..ground import registry
    from .detectors import detector_params

    det = registry.get(settings.detector)
    return det.threshold(detector_params(settings.detector, settings))


def _detector_config(settings: Settings) -> dict[str, Any]:
    from .detectors import detector_params

    return {"detector": settings.detector,
            "detector_params": detector_params(settings.detector, settings)}


def _run(jobs: list[tuple], workers: int, progress: bool, scheduler: str | None = None,
         client: Any = None) -> list[FrameResult]:
    from .engine import run_tasks

    results, _ = run_tasks(_worker, [(j,) for j in jobs],
                           labels=[{"video": j[1], "frame": j[2]} for j in jobs],
                           workers=workers, scheduler=scheduler, client=client,
                           progress=progress, desc="bvs eval", unit="frame")
    return results


def write_report(results: dict[str, Any], frames: list[FrameResult], dataset: Dataset,
                 out: str | os.PathLike, plots: bool = True) -> None:
    """Write ``results.json``, ``table.md``, ``table.csv``, ``frames.csv`` and (``plots``)
    the figures."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clean = json_safe({k: v for k, v in results.items() if k != "frames"})
    (out / "results.json").write_text(json.dumps(clean, indent=2, ensure_ascii=False) + "\n")
    (out / "table.md").write_text(table_md(clean))
    (out / "table.csv").write_text(table_csv(clean))
    lines = ["video,frame," + ",".join(METRIC_KEYS)]
    lines += [f"{r.video},{r.frame}," + ",".join(repr(float(r.metrics[k])) for k in METRIC_KEYS)
              for r in frames]
    (out / "frames.csv").write_text("\n".join(lines) + "\n")
    if plots:
        from .plots import figure_title, plot_examples, plot_roc_pr_grid

        cfg = results["config"]
        title = figure_title(cfg)
        plot_roc_pr_grid(frames, cfg["videos"], out / "plots" / "roc_pr_grid.png",
                         title=title)
        plot_examples(frames, dataset, out / "examples", cfg["block_size"],
                      cfg["fixed_threshold"], title=title)
