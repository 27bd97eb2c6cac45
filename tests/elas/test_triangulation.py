"""bvs.elas.triangulation: the integer radial-sweep Delaunay (Subdiv2D / Qhull fallbacks) and the
per-triangle planes."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from bvs.elas import triangulation


def _lattice_points(seed=0, n=400):
    rng = np.random.default_rng(seed)
    # support points: a 5-px lattice with holes, so co-circular quadruples are common
    uu, vv = np.meshgrid(np.arange(5, 400, 5), np.arange(5, 300, 5))
    keep = rng.random(uu.size) < n / uu.size
    d = rng.integers(0, 60, keep.sum())
    return np.stack([uu.ravel()[keep], vv.ravel()[keep], d], axis=1).astype(np.int32)


def _area2(xy, tris):
    a = xy[tris]
    return ((a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1])
            - (a[:, 2, 0] - a[:, 0, 0]) * (a[:, 1, 1] - a[:, 0, 1]))


def _check_delaunay(xy, tris):
    # the triangles tile the convex hull ...
    assert abs(np.abs(_area2(xy, tris)).sum() / 2 - ConvexHull(xy).volume) < 1e-6
    # ... and no point lies strictly inside a triangle's circumcircle
    orient = np.sign(_area2(xy, tris))
    for t, o in zip(tris, orient, strict=True):
        rows = xy[t][None, :, :] - xy[:, None, :]                 # (N, 3, 2): a-p, b-p, c-p
        m = np.concatenate([rows, (rows ** 2).sum(2, keepdims=True)], axis=2)
        assert (o * np.linalg.det(m) <= 1e-6).all()


def test_triangulation_is_delaunay_in_both_images():
    pts = _lattice_points()
    for right in (False, True):
        tris = triangulation.triangulate(pts, right)
        xy = triangulation.uv(pts, right)
        assert tris.shape[1] == 3 and tris.min() >= 0 and tris.max() < len(pts)
        _check_delaunay(xy, tris)


def test_triangulation_with_coincident_right_positions_uses_the_first():
    # (20, 5, 10) and (30, 5, 20) meet at u - d = 10 in the right image
    pts = np.array([[20, 5, 10], [30, 5, 20], [50, 40, 0], [0, 60, 0], [70, 70, 5]])
    tris = triangulation.triangulate(pts, right=True)
    assert 1 not in tris and 0 in tris
    _check_delaunay(triangulation.uv(pts, True), tris)


def test_triangulation_falls_back_to_subdiv_then_qhull(monkeypatch):
    pts = _lattice_points(1)
    monkeypatch.setattr(triangulation, "_sweep", lambda points, right: None)
    _check_delaunay(triangulation.uv(pts), triangulation.triangulate(pts))
    monkeypatch.setattr(triangulation, "_subdiv", lambda xy: None)
    _check_delaunay(triangulation.uv(pts), triangulation.triangulate(pts))


def test_non_integer_positions_use_the_fallback():
    pts = _lattice_points(3).astype(np.float64)
    pts[:, 0] += 0.25
    assert triangulation._sweep(pts, False) is None
    _check_delaunay(triangulation.uv(pts), triangulation.triangulate(pts))


def _coords(pts, tris, right=False):
    xy = triangulation.uv(pts, right)
    return sorted(tuple(sorted(map(tuple, xy[t].tolist()))) for t in tris)


def test_cocircular_square_keeps_the_diagonal_running_up_right():
    # a 5-px square: both splits are Delaunay; the rule keeps (5, 0)-(0, 5) (du * dv < 0)
    for order in ([0, 1, 2, 3], [3, 2, 1, 0], [1, 3, 0, 2]):
        pts = np.array([[0, 0, 0], [5, 0, 0], [0, 5, 0], [5, 5, 0]])[order]
        tris = _coords(pts, triangulation.triangulate(pts))
        assert tris == [((0, 0), (0, 5), (5, 0)), ((0, 5), (5, 0), (5, 5))], tris


def test_cocircular_hole_keeps_the_vertical_diagonal():
    # the four neighbours of a missing lattice point: diagonals (0, -5)-(0, 5) and
    # (-5, 0)-(5, 0) are both axis-parallel; of those the smaller |du| wins
    pts = np.array([[10, 5, 0], [5, 10, 0], [15, 10, 0], [10, 15, 0]])
    tris = _coords(pts, triangulation.triangulate(pts))
    assert tris == [((5, 10), (10, 5), (10, 15)), ((10, 5), (10, 15), (15, 10))], tris


def test_triangulation_does_not_depend_on_the_point_order():
    # co-circular quadruples get one split whatever order the points come in
    for seed in range(4):
        pts = _lattice_points(seed, n=600)
        for right in (False, True):
            ref = _coords(pts, triangulation.triangulate(pts, right), right)
            perm = np.random.default_rng(seed).permutation(len(pts))
            assert _coords(pts[perm], triangulation.triangulate(pts[perm], right), right) == ref


def test_collinear_or_too_few_points_give_no_triangles():
    assert triangulation.triangulate(np.array([[0, 0, 1], [5, 5, 1], [10, 10, 2]])).shape == (0, 3)
    assert triangulation.triangulate(np.array([[0, 0, 1], [5, 5, 1]])).shape == (0, 3)


def test_planes_match_a_linear_solve():
    pts = _lattice_points(2)
    tris = triangulation.triangulate(pts)
    abc = triangulation.planes(pts, tris)
    xy = triangulation.uv(pts)
    a = np.concatenate([xy[tris], np.ones(tris.shape + (1,))], axis=2)
    ref = np.linalg.solve(a, pts[:, 2].astype(np.float64)[tris][..., None])[..., 0]
    np.testing.assert_allclose(abc, ref, rtol=0, atol=1e-9)
