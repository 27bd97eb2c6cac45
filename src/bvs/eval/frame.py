"""One labelled frame: disparity → ground detection → confusion curve → figures,
with an on-disk cache of the per-frame result."""

from __future__ import annotations

import functools
import hashlib
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import ground
from ..dataset import Dataset, DatasetError, layout
from . import cache
from .metrics import METRIC_KEYS, Curve, confusion_curve, frame_metrics

__all__ = ["FrameResult", "Settings", "block_counts", "block_pixels", "evaluate_frame",
           "frame_curve"]

CACHE_VERSION = 1


@dataclass(frozen=True)
class Settings:
    """Everything that decides a frame's result (and its cache key)."""

    stereo: str = "gt"
    block_size: int = ground.DEFAULT_BLOCK_SIZE
    max_deviation: float = float(ground.DEFAULT_MAX_DEVIATION)
    min_valid_fraction: float = ground.DEFAULT_MIN_VALID_FRACTION
    stereo_params: dict[str, Any] = field(default_factory=dict)
    #: registered detector (:mod:`bvs.ground.registry`); the thesis' parameters are the
    #: three fields above, any other's are ``detector_params`` (typed overrides)
    detector: str = "thesis"
    detector_params: dict[str, Any] = field(default_factory=dict)

    def key(self) -> str:
        blob = json.dumps({"v": CACHE_VERSION, **asdict(self)}, sort_keys=True, default=str)
        return hashlib.sha1(blob.encode()).hexdigest()[:16]


@dataclass
class FrameResult:
    """Per-frame outcome; block arrays suffice to rebuild masks and curves."""

    video: str
    frame: int
    metrics: dict[str, float]
    shape: tuple[int, int]
    critical: np.ndarray       # (ny, nx) block critical thresholds
    positives: np.ndarray      # (ny, nx) labelled pixels per block (edge strips included)
    pixels: np.ndarray         # (ny, nx) pixels per block
    cached: bool = False
    block: int = 0             # block edge of ``critical`` (0: the block size asked for)
    fixed: np.ndarray | None = None   # a binned pixel score: packed fixed-threshold mask

    def curve(self) -> Curve:
        return confusion_curve(self.critical, self.positives, self.pixels)

    def prediction(self, threshold: float, block_size: int) -> np.ndarray:
        if self.fixed is not None:   # a pixel score: only its fixed-threshold prediction
            n = self.shape[0] * self.shape[1]
            return np.unpackbits(self.fixed, count=n).astype(bool).reshape(self.shape)
        return ground.expand_blocks(self.critical <= threshold, self.shape,
                                    self.block or block_size)


def block_counts(values: np.ndarray, block_size: int) -> np.ndarray:
    """Sum of ``values`` over each block, the edge strips counted with their adjacent
    block (as :func:`bvs.ground.expand_blocks` assigns them)."""
    v = np.asarray(values)
    if v.dtype == bool:
        v = v.view(np.uint8)
    h, w = v.shape
    row0, ny, nx = ground.block_grid((h, w), block_size)
    rows = np.r_[0, row0 + block_size * np.arange(1, ny)]
    cols = block_size * np.arange(nx)
    acc = np.int64 if np.issubdtype(v.dtype, np.integer) else np.float64
    summed = np.add.reduceat(np.add.reduceat(v, rows, axis=0, dtype=acc), cols, axis=1,
                             dtype=acc)
    return summed.astype(np.float64)


def block_pixels(shape: tuple[int, int], block_size: int) -> np.ndarray:
    """Pixels behind each block, edge strips included (see :func:`block_counts`)."""
    h, w = int(shape[0]), int(shape[1])
    row0, ny, nx = ground.block_grid((h, w), block_size)
    rh = np.full(ny, block_size, np.float64)
    rh[0] += row0
    cw = np.full(nx, block_size, np.float64)
    cw[-1] += w - nx * block_size
    return np.outer(rh, cw)


def frame_curve(score_blocks: np.ndarray, truth: np.ndarray, block_size: int
                ) -> tuple[Curve, np.ndarray, np.ndarray]:
    """Confusion curve of a block-constant score against a pixel label, at block level
    (exactly the pixel-level curve, ~1000x fewer entries)."""
    pos = block_counts(np.asarray(truth, dtype=bool), block_size)
    pix = block_pixels(truth.shape, block_size)
    return confusion_curve(score_blocks, pos, pix), pos, pix


@functools.cache
def code_fingerprint(stereo: str) -> str:
    """Hash of the source code a cached frame result depends on, so that results made
    by an older ELAS or metric are recomputed, not reused (the detector's own files:
    :func:`bvs.eval.detectors.detector_fingerprint`, in the stamp)."""
    packages = [Path(__file__).parent]
    from ..stereo import registry

    if stereo in registry.names():   # the matcher's code, as its registry entry names it
        import importlib

        for name in registry.get(stereo).packages:
            packages.append(Path(importlib.import_module(name).__file__).parent)
    h = hashlib.sha1(stereo.encode())
    for pkg in packages:
        for src in sorted(pkg.glob("*.py")):
            h.update(src.read_bytes())
    return h.hexdigest()[:16]


def _stamp(paths: list[Path], stereo: str = "", detector: str = "thesis") -> str:
    from .detectors import detector_fingerprint

    parts = [code_fingerprint(stereo), detector_fingerprint(detector)]
    for p in paths:
        try:
            st = os.stat(p)
            parts.append(f"{p.name}:{st.st_size}:{st.st_mtime_ns}")
        except OSError:
            parts.append(f"{p.name}:-")
    return "|".join(parts)


def _inputs(root: Path, video: str, frame: int, stereo: str) -> list[Path]:
    paths = [layout.label_path(root, video, frame)]
    if stereo == "gt":
        paths.append(layout.gt_disparity_path(root, video, frame))
    elif stereo == "precomputed":
        paths.append(layout.disparity_path(root, video, frame))
    else:
        paths += [layout.left_path(root, video, frame), layout.right_path(root, video, frame)]
    return paths


def cache_path(cache_dir: Path, video: str, frame: int) -> Path:
    """The cache entry of one frame (see :mod:`bvs.eval.cache`)."""
    return cache.entry_path(cache_dir, video, frame)


def _load_cached(path: Path, stamp: str, video: str, frame: int) -> FrameResult | None:
    z = cache.load_entry(path, stamp, len(METRIC_KEYS))
    if z is None:
        return None
    metrics = dict(zip(METRIC_KEYS, (float(x) for x in z["metrics"]), strict=True))
    fixed = z.get("fixed")
    return FrameResult(video, frame, metrics, tuple(int(x) for x in z["shape"]),
                       z["critical"], z["positives"], z["pixels"], cached=True,
                       block=int(z.get("block", 0)), fixed=fixed if fixed is not None and
                       fixed.size else None)


def _save(path: Path, res: FrameResult, stamp: str) -> None:
    cache.save_entry(path, stamp, metrics=np.array([res.metrics[k] for k in METRIC_KEYS]),
                     shape=np.array(res.shape), critical=res.critical,
                     positives=res.positives, pixels=res.pixels, block=np.array(res.block),
                     fixed=res.fixed if res.fixed is not None else np.zeros(0, np.uint8))


def evaluate_frame(root: str | os.PathLike, video: str, frame: int, settings: Settings,
                   cache_dir: str | os.PathLike | None = None,
                   disparity_dir: str | os.PathLike | None = None) -> FrameResult:
    """Evaluate one labelled frame (thesis 4.3), using and filling the cache if given;
    ``disparity_dir`` keeps the disparity for other detectors (a comparison)."""
    from .detectors import camera_for, detector_params, score_frame, shared_disparity

    root = Path(root)
    stamp = _stamp(_inputs(root, video, frame, settings.stereo), settings.stereo,
                   settings.detector)
    cpath = cache_path(Path(cache_dir), video, frame) if cache_dir is not None else None
    if cpath is not None:
        hit = _load_cached(cpath, stamp, video, frame)
        if hit is not None:
            return hit
    ds = Dataset(root)
    truth = ds.label(video, frame)
    disparity = shared_disparity(ds, video, frame, settings.stereo, settings.stereo_params,
                                 disparity_dir)
    if disparity.shape != truth.shape:
        raise DatasetError(f"{layout.label_path(root, video, frame)}: label is "
                           f"{truth.shape[1]}x{truth.shape[0]} but the {settings.stereo} "
                           f"disparity is {disparity.shape[1]}x{disparity.shape[0]}")
    s = score_frame(settings.detector, detector_params(settings.detector, settings),
                    disparity, truth, camera_for(root, settings.detector))
    curve = confusion_curve(s["critical"], s["positives"], s["pixels"])
    res = FrameResult(video, frame, frame_metrics(curve, s["threshold"]),
                      (int(truth.shape[0]), int(truth.shape[1])), s["critical"],
                      s["positives"], s["pixels"], block=s["block"], fixed=s["fixed"])
    if cpath is not None:
        _save(cpath, res, stamp)
    return res
