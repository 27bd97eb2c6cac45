"""bvs.elas.matching: the two images' serial stages run side by side when threads > 1."""

from __future__ import annotations

import importlib
import threading

import numpy as np
import pytest

from bvs import elas

M = importlib.import_module("bvs.elas.matching")


def test_both_runs_the_second_in_a_helper_thread():
    names = []

    def fn(k):
        names.append((k, threading.current_thread().name))
        return k * 10

    assert M._both(fn, 1, 2, concurrent=True) == (10, 20)
    assert dict(names)[2] == "elas-side" and dict(names)[1] != "elas-side"
    names.clear()
    assert M._both(fn, 1, 2, concurrent=False) == (10, 20)
    assert all(n != "elas-side" for _, n in names)


def test_both_reraises_the_helpers_error():
    def fn(k):
        if k == 2:
            raise ValueError("side 2 failed")
        return k

    with pytest.raises(ValueError, match="side 2 failed"):
        M._both(fn, 1, 2, concurrent=True)


@pytest.mark.parametrize("preset", ["robotics", "thesis", "middlebury"])
def test_concurrent_sides_give_the_sequential_maps(preset):
    rng = np.random.default_rng(5)
    right = rng.integers(0, 256, (80, 120), dtype=np.uint8)
    left = np.ascontiguousarray(np.roll(right, 6, axis=1))
    seq = elas.match(left, right, preset, disp_max=24, threads=1)
    par = elas.match(left, right, preset, disp_max=24, threads=2)
    for a, b in zip(seq, par, strict=True):
        np.testing.assert_array_equal(a, b)
