"""The ELAS pipeline: stages 1-15 of reference/elas.md in order."""

from __future__ import annotations

import threading
import time
from contextlib import contextmanager, nullcontext

import numba
import numpy as np

from . import dense, grid, postprocess, support, threads, triangulation
from ._workspace import buffer
from .descriptor import descriptor_and_texture
from .params import Params


def _check(left, right):
    for name, img in (("left", left), ("right", right)):
        if not isinstance(img, np.ndarray):
            raise ValueError(f"ELAS {name} image must be a numpy array, got {type(img).__name__}")
        if img.ndim != 2:
            raise ValueError(f"ELAS {name} image must be 2-D grey, got shape {img.shape}")
        if img.dtype != np.uint8:
            raise ValueError(f"ELAS {name} image must be uint8, got {img.dtype}")
    if left.shape != right.shape:
        raise ValueError(f"ELAS images differ in shape: left {left.shape}, right {right.shape}")
    if min(left.shape) < 16:
        raise ValueError(f"ELAS images must be at least 16x16 pixels, got {left.shape}")


def resolve_params(params: Params | str | None = None, **overrides) -> Params:
    """``params`` (a Params, a preset name or None = ROBOTICS) with ``overrides`` applied."""
    if params is None:
        params = Params.robotics()
    elif isinstance(params, str):
        params = Params.preset(params)
    elif not isinstance(params, Params):
        raise ValueError(f"params must be an elas.Params or a preset name, got {params!r}")
    return params.replace(**overrides) if overrides else params


class _Timer:
    def __init__(self, store):
        self.store = store

    @contextmanager
    def __call__(self, name):
        t0 = time.perf_counter()
        yield
        if self.store is not None:
            self.store[name] = self.store.get(name, 0.0) + (time.perf_counter() - t0) * 1e3


_WORKQUEUE_LOCK = threading.Lock()


def _layer_lock():
    """A lock when numba's threading layer cannot take calls from several threads.

    The fallback ``workqueue`` layer aborts on concurrent parallel kernels; ``omp`` and
    ``tbb`` (the usual ones) run them concurrently, so no lock is taken there.
    """
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet in this process
        return _WORKQUEUE_LOCK
    return _WORKQUEUE_LOCK if layer == "workqueue" else nullcontext()


def match(left: np.ndarray, right: np.ndarray, params: Params | str | None = None,
          timings: dict | None = None, **overrides) -> tuple[np.ndarray, np.ndarray]:
    """ELAS disparity maps of a rectified grey stereo pair.

    Implements Geiger, Roser & Urtasun, "Efficient Large-Scale Stereo Matching",
    ACCV 2010: robust support points (sec. 3.1) are triangulated into a piecewise planar
    prior, then every pixel takes the disparity that minimises descriptor SAD plus the
    prior's negative log-likelihood over the plane and grid-vector candidates (sec. 3.2,
    eq. 6), followed by the post-processing of the reference implementation
    (left/right check, speckle removal, gap interpolation, adaptive mean / median).

    Parameters
    ----------
    left, right : (H, W) uint8 arrays
        Rectified grey images; a left pixel (u, v) is at (u - d, v) in the right one.
    params : Params, preset name ("robotics", "middlebury", "thesis") or None (ROBOTICS)
    timings : dict, optional
        Filled with the milliseconds spent per stage.
    **overrides
        Parameters to change, by name (e.g. ``disp_max=128``).

    Returns
    -------
    D1, D2 : float32 arrays
        Left and right disparity maps, -10 where invalid; (H//2, W//2) with
        ``subsampling``.

    Raises
    ------
    ValueError
        If the images are not 2-D uint8 arrays of the same shape, or a parameter is unknown.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> right = rng.integers(0, 256, (60, 80), dtype=np.uint8)
    >>> left = np.roll(right, 4, axis=1)          # every pixel moves 4 px
    >>> d1, d2 = match(left, right, disp_max=16)
    >>> d1.dtype, d1.shape
    (dtype('float32'), (60, 80))
    >>> bool(np.median(d1[d1 >= 0]) == 4)
    True
    """
    _check(left, right)
    p = resolve_params(params, **overrides)
    with _layer_lock(), threads.limit(threads.resolve(p.threads)):
        return _match(left, right, p, _Timer(timings))


def _both(fn, a, b, concurrent):
    """``(fn(a), fn(b))``; with ``concurrent`` the second runs in a helper thread meanwhile.

    For the serial stages (triangulation, planes, grid vector, rasterisation: kernels
    that release the GIL and are not parallel), so that a second core shortens them too.
    """
    if not concurrent:
        return fn(a), fn(b)
    box = {}

    def run():
        try:
            box["out"] = fn(b)
        except BaseException as e:  # noqa: BLE001 - re-raised in the calling thread
            box["err"] = e

    helper = threading.Thread(target=run, name="elas-side", daemon=True)
    helper.start()
    try:
        first = fn(a)
    finally:
        helper.join()
    if "err" in box:
        raise box["err"]
    return first, box["out"]


def _side(pts, w, h, p, right_side, tri_buf):
    """Triangles, planes, grid vector and triangle map of one image (None: no triangles)."""
    st = {}
    t = _Timer(st)
    with t("triangulation"):
        tris = triangulation.triangulate(pts, right_side)
    if len(tris) == 0:
        return None, st
    with t("planes"):
        abc = triangulation.planes(pts, tris, right_side)
    with t("grid vector"):
        gvec = grid.grid_vector(pts, w, h, p, right_side)
    with t("rasterisation"):
        tri_map = dense.rasterize(triangulation.uv(pts, right_side), tris, w, h, tri_buf,
                                  sub=2 if p.subsampling else 1)
    return (abc, gvec, tri_map), st


def _match(left, right, p, t):
    h, w = left.shape
    concurrent = numba.get_num_threads() > 1
    with t("descriptor"):
        desc_l, tex_l = descriptor_and_texture(
            left, (buffer("desc_l", (h, w, 16), np.uint8), buffer("tex_l", (h, w), np.int32)))
        desc_r, tex_r = descriptor_and_texture(
            right, (buffer("desc_r", (h, w, 16), np.uint8), buffer("tex_r", (h, w), np.int32)))
    with t("support points"):
        g = support.candidate_grid(desc_l, desc_r, tex_l, tex_r, p)
        g = support.remove_inconsistent(g, p)
        g = support.remove_redundant(g, p)
        pts = support.grid_to_points(g, p.candidate_stepsize)
        if p.add_corners:
            pts = support.add_corners(pts, w, h)
    sub = 2 if p.subsampling else 1

    def invalid():  # made only when needed: filling a full-size map costs ~1 ms
        return (np.full((h // sub, w // sub), -10.0, np.float32),
                np.full((h // sub, w // sub), -10.0, np.float32))

    if len(pts) < 3:
        return invalid()
    bufs = [buffer(f"tri_map_{k}", (h, w), np.int32) for k in (0, 1)]
    sides = _both(lambda k: _side(pts, w, h, p, bool(k), bufs[k]), 0, 1, concurrent)
    if t.store is not None:
        for _, st in sides:
            for k, v in st.items():
                t.store[k] = t.store.get(k, 0.0) + v
    if sides[0][0] is None or sides[1][0] is None:
        return invalid()
    maps = []
    for right_side, ((abc, gvec, tri_map), _) in zip((False, True), sides, strict=True):
        with t("dense matching"):
            raw = buffer(f"raw_{int(right_side)}", (h // sub, w // sub), np.float32)
            if right_side:
                maps.append(dense.dense_match(desc_r, desc_l, tex_r, tri_map, abc, gvec, p,
                                              right=True, out=raw))
            else:
                maps.append(dense.dense_match(desc_l, desc_r, tex_l, tri_map, abc, gvec, p,
                                              out=raw))
    d1, d2 = maps
    with t("left/right check"):
        d1, d2 = postprocess.left_right_check(d1, d2, p.lr_threshold, p.subsampling)
    both = not p.postprocess_only_left
    with t("speckle removal"):
        # one map after the other: each is labelled in bands, one per thread (a parallel
        # kernel, so not run from two threads at once: the workqueue layer would abort)
        d1 = postprocess.remove_speckles(d1, p.speckle_sim_threshold, p.speckle_size)
        if both:
            d2 = postprocess.remove_speckles(d2, p.speckle_sim_threshold, p.speckle_size)
    out = []
    for i, d in enumerate((d1, d2)):
        if i == 1 and not both:
            out.append(d)
            continue
        with t("gap interpolation"):
            d = postprocess.interpolate_gaps(d, p.ipol_gap_width, p.add_corners)
        if p.filter_adaptive_mean:
            with t("adaptive mean"):
                d = postprocess.adaptive_mean(d, p.amean_near, p.amean_far)
        if p.filter_median:
            with t("median"):
                d = postprocess.median(d)
        out.append(d)
    return out[0], out[1]
