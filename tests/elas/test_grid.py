"""bvs.elas.grid (stage 8) against a plain statement of its rule, on random support points."""

from __future__ import annotations

import numpy as np
import pytest

from bvs import elas
from bvs.elas import grid


def _ref_grid(points, w, h, p, right):
    """Python sets: {d-1, d, d+1} per cell, dilated over 3x3 cells; first row and the
    partial bottom row of cells get none, the points of both still count."""
    gs = p.grid_size
    gw, gh, gh_points = max(1, -(-w // gs)), max(1, h // gs), -(-h // gs)
    have = {}
    for u, v, d in points:
        u = u - d if right else u
        if 0 <= u < w and 0 <= v < h:
            cell = have.setdefault((v // gs, u // gs), set())
            cell.update(x for x in (d - 1, d, d + 1) if p.disp_min <= x <= p.disp_max)
    cells = []
    for gv in range(gh):
        for gu in range(gw):
            s = set()
            if gv >= 1:
                for jv in range(gv - 1, min(gh_points, gv + 2)):
                    for ju in range(max(0, gu - 1), min(gw, gu + 2)):
                        s |= have.get((jv, ju), set())
            cells.append(sorted(s))
    return cells, gw, gh


@pytest.mark.parametrize("seed", range(8))
def test_grid_vector_matches_the_set_rule(seed):
    rng = np.random.default_rng(seed)
    w, h = int(rng.integers(30, 120)), int(rng.integers(30, 90))
    # disparity ranges across 64-bit word boundaries, disp_min above 0
    dmin, dmax = [(0, 255), (0, 63), (0, 64), (5, 100), (0, 127), (3, 200), (0, 20), (10, 10)][seed]
    p = elas.Params(disp_min=dmin, disp_max=dmax, grid_size=int(rng.integers(5, 25)))
    n = int(rng.integers(0, 60))
    pts = np.c_[rng.integers(-3, w + 3, n), rng.integers(-3, h + 3, n),
                rng.integers(max(0, dmin - 2), dmax + 3, n)].astype(np.int32)
    for right in (False, True):
        ref, gw, gh = _ref_grid(pts, w, h, p, right)
        cand, counts, gw2, gh2 = grid.grid_vector(pts, w, h, p, right)
        assert (gw2, gh2) == (gw, gh)
        assert [cand[i, :counts[i]].tolist() for i in range(gw * gh)] == ref
