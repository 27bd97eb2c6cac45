"""Any registered ground detector in the evaluation (:mod:`bvs.ground.registry`).

- :func:`ground_params`: the ``ground`` section of ``--set``: the thesis' parameters by
  their bare names (``ground.block_size``) and every detector's as
  ``ground.NAME.PARAM`` (``ground.refined.cell``); :func:`split_ground` sorts typed values
  by detector.
- :func:`score_frame`: one frame's score → the weighted entries of its confusion curve.
  A block score (the thesis' fast path) gives one entry per block, exactly as before; a
  pixel score is binned (:func:`bin_scores`: steps of 1 % of the operating threshold up
  to 10 times it, 5 % geometric steps above), exact at the operating threshold, with the
  prediction at that threshold kept as a packed bit mask for the examples.
- :func:`shared_disparity`: the disparity of a frame, computed once and kept under the
  output's cache for the other detectors of a comparison.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..dataset import Dataset, DatasetError, layout
from ..ground import registry
from ..parameters import Param, ParamSet

__all__ = ["bin_scores", "detector_fingerprint", "detector_params", "ground_params",
           "score_frame", "shared_disparity", "split_ground"]


def ground_params() -> ParamSet:
    """The ``ground`` section of ``bvs eval --set``: thesis parameters by their bare names,
    and ``NAME.PARAM`` (also ``NAME.alias``) for every registered detector."""
    params: list[Param] = list(registry.get("thesis").params)
    for name in registry.names():
        for p in registry.get(name).params:
            params.append(Param(f"{name}.{p.name}", p.type, p.default, p.doc,
                                alias=f"{name}.{p.alias}" if p.alias else None,
                                low=p.low, high=p.high))
    return ParamSet("ground parameter", tuple(params))


def split_ground(values: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """``{"block_size": 16, "refined.cell": 8}`` → ``{"thesis": {...}, "refined": {...}}``.

    Examples
    --------
    >>> split_ground({"block_size": 16, "refined.cell": 8, "thesis.max_deviation": 0.3})
    {'thesis': {'block_size': 16, 'max_deviation': 0.3}, 'refined': {'cell': 8}}
    """
    out: dict[str, dict[str, Any]] = {}
    for key, value in values.items():
        name, _, param = key.rpartition(".")
        out.setdefault(name or "thesis", {})[param] = value
    return out


def detector_params(name: str, settings: Any) -> dict[str, Any]:
    """The complete parameters of detector ``name`` under eval ``Settings``: the thesis'
    from its three fields, the others' from ``detector_params``."""
    det = registry.get(name)
    if name == "thesis":
        return det.resolve({"block_size": settings.block_size,
                            "max_deviation": settings.max_deviation,
                            "min_valid_fraction": settings.min_valid_fraction})
    return det.resolve(getattr(settings, "detector_params", None) or {})


@functools.cache
def detector_fingerprint(name: str) -> str:
    """Hash of the detector's own source files (its registry entry's ``sources``)."""
    h = hashlib.sha1(name.encode())
    for src in registry.get(name).sources():
        h.update(src.read_bytes())
    return h.hexdigest()[:16]


def bin_scores(score: np.ndarray, threshold: float) -> tuple[np.ndarray, float]:
    """Score values rounded up to bins: steps of ``t/100`` up to ``10·t``, then 5 %
    geometric steps; ``inf`` stays. Returns the binned map and the binned threshold;
    ``binned <= t_binned`` exactly where ``score <= threshold``.

    Examples
    --------
    >>> b, t = bin_scores(np.array([0.0, 0.1, 0.1001, 0.5, 7.0, np.inf]), 0.1)
    >>> (b <= t).tolist(), float(t)
    ([True, True, False, False, False, False], 0.1)
    """
    s = np.asarray(score, dtype=np.float64)
    t = float(threshold) if threshold > 0 else 1e-3
    step = t / 100.0
    k = np.ceil(np.where(np.isfinite(s), s, 0) / step)
    k = np.where((s <= threshold) & (k > 100), 100, k)
    k = np.where((s > threshold) & (k <= 100), 101, k)
    out = k * step
    far = s > 10 * t
    if far.any():
        g = np.ceil(np.log(s[far] / (10 * t)) / np.log(1.05))
        out[far] = 10 * t * 1.05 ** g
    out[np.isposinf(s)] = np.inf
    return out, 100 * step


def score_frame(name: str, params: dict[str, Any], disparity: np.ndarray, truth: np.ndarray,
                camera: Any = None) -> dict[str, Any]:
    """Score one frame with a detector and reduce it to confusion-curve entries.

    Returns a dict with ``critical`` (scores, 2-D), ``positives`` and ``pixels`` (labelled
    and total pixels behind each), ``threshold`` (the operating threshold, binned for
    pixel scores), ``block`` (block edge of a block score, else 0) and ``fixed`` (packed
    prediction at the threshold for pixel scores, else None).
    """
    from .frame import block_counts, block_pixels

    det = registry.get(name)
    out = det.run(disparity, params, camera=camera)
    t = det.threshold(params)
    if out.blocks is not None:
        b = out.blocks.block_size
        return {"critical": out.blocks.values, "positives": block_counts(truth, b),
                "pixels": block_pixels(truth.shape, b), "threshold": t, "block": b,
                "fixed": None}
    binned, tb = bin_scores(out.pixels, t)
    u, inv = np.unique(binned.ravel(), return_inverse=True)
    pos = np.bincount(inv, weights=np.asarray(truth, bool).ravel(), minlength=len(u))
    pix = np.bincount(inv, minlength=len(u)).astype(np.float64)
    return {"critical": u[None, :], "positives": pos[None, :], "pixels": pix[None, :],
            "threshold": tb, "block": 0, "fixed": np.packbits(out.pixels <= t)}


def camera_for(root: Path, name: str) -> Any:
    """The dataset's camera (``calib.yml``) when detector ``name`` needs one, else None."""
    if not registry.get(name).needs_camera:
        return None
    from ..guide import Camera

    path = layout.calib_path(root)
    if not path.is_file():
        raise DatasetError(f"{path}: detector {name} needs the camera, but the dataset has "
                           "no calibration file")
    return Camera.from_calibration(path)


def _matcher_stamp(root: Path, video: str, frame: int, stereo: str,
                   params: dict[str, Any]) -> str:
    from ..stereo import registry as stereo_registry

    h = hashlib.sha1(repr((stereo, sorted(params.items()))).encode())
    if stereo in stereo_registry.names():
        for pkg in stereo_registry.get(stereo).packages:
            for src in sorted(Path(importlib.import_module(pkg).__file__).parent.glob("*.py")):
                h.update(src.read_bytes())
        paths = [layout.left_path(root, video, frame), layout.right_path(root, video, frame)]
    elif stereo == "gt":
        paths = [layout.gt_disparity_path(root, video, frame)]
    else:
        paths = [layout.disparity_path(root, video, frame)]
    for p in paths:
        try:
            st = os.stat(p)
            h.update(f"{p.name}:{st.st_size}:{st.st_mtime_ns}".encode())
        except OSError:
            h.update(f"{p.name}:-".encode())
    return h.hexdigest()


def shared_disparity(ds: Dataset, video: str, frame: int, stereo: str,
                     params: dict[str, Any], folder: str | os.PathLike | None) -> np.ndarray:
    """The frame's disparity from ``stereo``, read from / written to ``folder`` (one
    ``.npz`` per frame with a stamp of the inputs and the matcher code) when given."""
    from .sources import disparity_for

    if folder is None or stereo == "gt":
        return disparity_for(ds, video, frame, stereo, params)
    path = Path(folder, video, f"frame_{int(frame):05d}.npz")
    stamp = _matcher_stamp(Path(ds.root), video, frame, stereo, params)
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["stamp"]) == stamp:
                return np.asarray(z["disparity"])
    except (OSError, ValueError, KeyError, EOFError):
        pass
    d = disparity_for(ds, video, frame, stereo, params)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp.npz")
        np.savez(tmp, stamp=np.array(stamp), disparity=d)
        os.replace(tmp, path)
    except OSError:
        pass   # an unwritable folder only costs the recomputation
    return d
