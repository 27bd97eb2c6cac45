"""bvs.elas.compile_pending: cold numba cache (a first call compiles) or not."""

from __future__ import annotations

import os
import subprocess
import sys

from bvs import elas


def test_pending_with_an_empty_cache_dir(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty")}
    code = "from bvs import elas; print(elas.compile_pending())"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True, timeout=120).stdout
    assert out.strip() == "True"


def test_not_pending_once_compiled_here():
    import numpy as np

    rng = np.random.default_rng(0)
    right = rng.integers(0, 256, (60, 100), dtype=np.uint8)
    left = np.ascontiguousarray(np.roll(right, 5, axis=1))
    elas.match(left, right, disp_max=16)        # compiles or loads the kernels it uses
    assert not elas.compile_pending()
    assert len(elas.cache.kernels()) >= 10


def test_pending_counts_ready_kernels(monkeypatch):
    from bvs.elas import cache

    ks = cache.kernels()
    monkeypatch.setattr(cache, "_on_disk", lambda k: False)
    fresh = [type("K", (), {"signatures": []})() for _ in ks]
    monkeypatch.setattr(cache, "kernels", lambda: fresh)
    assert cache.compile_pending()
    for k in fresh[: len(fresh) // 2 + 1]:
        k.signatures = ["compiled"]
    assert not cache.compile_pending()
