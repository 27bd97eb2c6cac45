"""bvs.elas.threads: the TBB threading layer and the per-match thread count."""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from bvs import elas
from bvs.elas import threads


@pytest.fixture(autouse=True)
def _no_reservation():
    threads.reserve(0)
    yield
    threads.reserve(0)


def _pair():
    rng = np.random.default_rng(3)
    right = rng.integers(0, 256, (60, 100), dtype=np.uint8)
    return np.ascontiguousarray(np.roll(right, 5, axis=1)), right


def _layer_after_a_match(env: dict[str, str]) -> str:
    """numba's threading layer in a fresh process after one ELAS match under ``env``."""
    code = ("import numpy as np, numba; from bvs import elas; "
            "r = np.random.default_rng(0).integers(0, 256, (40, 60), dtype=np.uint8); "
            "elas.match(np.roll(r, 3, 1), r, disp_max=8); print(numba.threading_layer())")
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True, timeout=300).stdout.strip()


def _need_tbb() -> None:
    try:  # the pip package has no Python module, only the library under sys.prefix/lib
        importlib.metadata.distribution("tbb")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("the tbb package is not installed")


def test_layer_is_tbb_when_installed():
    _need_tbb()
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    assert _layer_after_a_match(env) == "tbb"


def test_tbb_chosen_by_the_user_is_loadable():
    _need_tbb()
    assert _layer_after_a_match({**os.environ, "NUMBA_THREADING_LAYER": "tbb"}) == "tbb"


def test_users_layer_choice_wins():
    env = {**os.environ, "NUMBA_THREADING_LAYER": "workqueue"}
    assert _layer_after_a_match(env) == "workqueue"


def test_resolve_uses_free_cores_and_clamps(monkeypatch):
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 8)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    assert threads.free_cores() == 4 and threads.resolve(0) == 4
    threads.reserve(1)
    assert threads.reserved() == 1 and threads.resolve(0) == 3
    threads.reserve(10)
    assert threads.resolve(0) == 1                      # never below one
    assert threads.resolve(2) == 2 and threads.resolve(50) == 8   # explicit, clamped
    with pytest.raises(ValueError, match="reserve"):
        threads.reserve(-1)


def test_match_runs_with_the_requested_threads_and_restores_the_count(monkeypatch):
    seen = []
    real = threads.limit

    def spy(n):
        seen.append(n)
        return real(n)

    monkeypatch.setattr(threads, "limit", spy)
    before = numba.get_num_threads()
    left, right = _pair()
    one = elas.match(left, right, disp_max=16, threads=1)
    assert seen == [1] and numba.get_num_threads() == before
    both = elas.match(left, right, disp_max=16, threads=0)
    assert seen[-1] == threads.resolve(0)
    for a, b in zip(one, both, strict=True):          # the maps do not depend on it
        np.testing.assert_array_equal(a, b)


def test_threads_parameter_is_validated():
    with pytest.raises(ValueError, match="threads"):
        elas.Params(threads=-1)


def _fresh(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True, timeout=300).stdout.strip()


def test_importing_the_package_or_the_registry_loads_no_numba():
    # `bvs stereo --help` lists the presets: it must not wait for numba
    out = _fresh("import sys, bvs.elas, bvs.stereo.registry as r; r.get('elas').presets; "
                 "from bvs.elas import PARAMETERS, Params, COMPILE_MESSAGE; "
                 "print('numba' in sys.modules)")
    assert out == "False"


def test_a_kernel_module_imported_alone_still_chooses_tbb():
    _need_tbb()
    code = ("import numpy as np, numba; from bvs.elas import postprocess; "
            "d = np.random.default_rng(0).random((40, 60)).astype(np.float32); "
            "postprocess.remove_speckles(d, 1.0, 5); print(numba.threading_layer())")
    assert _fresh(code) == "tbb"


def test_match_is_the_function_after_any_import_order():
    out = _fresh("import bvs.elas.matching, bvs.elas.dense; from bvs import elas; "
                 "from bvs.elas import match; print(callable(elas.match), match is elas.match)")
    assert out == "True True"
