"""bvs.eval.cache: unreadable entries heal, writes are atomic, stale temp files go."""

from __future__ import annotations

import logging
import os
import time

import numpy as np
import pytest

from bvs import eval as beval
from bvs.cli.main import main
from bvs.eval import cache
from bvs.testing.scenes import make_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("cache") / "ds", videos=("walk",))


def _entries(out):
    return sorted((out / "cache").rglob("frame_*.npz"))


def _first_run(dataset, out):
    res = beval.evaluate(dataset, out, stereo="gt", progress=False, plots=False,
                         return_frames=True)
    assert not any(r.cached for r in res["frames"])
    entries = [p for p in _entries(out) if cache.TMP_MARK not in p.name]
    assert len(entries) == 3
    return res, entries


def _garbage(path):
    path.write_bytes(b"this is not an npz file at all" * 10)


def _truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _empty(path):
    path.write_bytes(b"")


def _wrong_arrays(path):
    np.savez(path, stamp=np.array("x"), metrics=np.zeros(3))   # no block arrays


def _wrong_metrics(path):
    with np.load(path) as z:
        arrays = dict(z)
    arrays["metrics"] = arrays["metrics"][:3]                  # right stamp, wrong length
    with open(path, "wb") as f:
        np.savez(f, **arrays)


@pytest.mark.parametrize("damage", [_garbage, _truncate, _empty, _wrong_arrays, _wrong_metrics])
def test_unreadable_entry_is_a_miss_that_is_deleted_and_recomputed(dataset, tmp_path, damage,
                                                                    caplog):
    out = tmp_path / "out"
    first, entries = _first_run(dataset, out)
    damage(entries[0])
    with caplog.at_level(logging.WARNING, logger="bvs.eval"):
        res = beval.evaluate(dataset, out, stereo="gt", progress=False, plots=False,
                             return_frames=True)
    assert [r.cached for r in res["frames"]] == [False, True, True]
    assert any("unreadable" in r.getMessage() and entries[0].name in r.getMessage()
               for r in caplog.records)
    assert res["overall"] == first["overall"]
    # the entry was rewritten and is good again
    again = beval.evaluate(dataset, out, stereo="gt", progress=False, plots=False,
                           return_frames=True)
    assert all(r.cached for r in again["frames"])


def test_damaged_cache_gives_no_traceback_from_the_cli(dataset, tmp_path, capsys):
    out = tmp_path / "out"
    _, entries = _first_run(dataset, out)
    for p in entries:
        _truncate(p)
    rc = main(["eval", str(dataset), "--stereo", "gt", "--quiet", "--no-plots", "--workers",
               "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0
    assert "Traceback" not in err


def test_load_entry_misses(tmp_path):
    p = cache.entry_path(tmp_path, "v", 3)
    assert p == tmp_path / "v" / "frame_00003.npz"
    assert cache.load_entry(p, "s", 8) is None                 # missing: plain miss
    blocks = np.zeros((2, 3))
    assert cache.save_entry(p, "s", metrics=np.zeros(8), shape=np.array([64, 96]),
                            critical=blocks, positives=blocks, pixels=blocks)
    assert cache.load_entry(p, "s", 8)["critical"].shape == (2, 3)
    assert cache.load_entry(p, "other stamp", 8) is None       # other inputs: kept
    assert p.is_file()
    assert cache.load_entry(p, "s", 7) is None                 # malformed: deleted
    assert not p.exists()


def test_save_is_atomic_and_leaves_no_temporary_file(tmp_path, monkeypatch):
    p = cache.entry_path(tmp_path, "v", 1)
    blocks = np.ones((2, 2))
    kw = dict(metrics=np.zeros(8), shape=np.array([4, 4]), critical=blocks, positives=blocks,
              pixels=blocks)
    assert cache.save_entry(p, "old", **kw)
    before = p.read_bytes()

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(cache.os, "replace", crash)
    assert not cache.save_entry(p, "new", **kw)                # warned, not raised
    assert p.read_bytes() == before                            # old entry intact
    assert [q.name for q in p.parent.iterdir()] == [p.name]    # temp file removed


def test_unwritable_cache_is_skipped(dataset, tmp_path, monkeypatch):
    def crash(*args, **kwargs):
        raise PermissionError("read-only")

    monkeypatch.setattr(cache.os, "replace", crash)
    res = beval.evaluate(dataset, tmp_path / "out", stereo="gt", progress=False, plots=False)
    assert res["videos"]["walk"]["frames"] == 3


def test_stale_temporary_files_are_cleaned(dataset, tmp_path):
    out = tmp_path / "out"
    _, entries = _first_run(dataset, out)
    folder = entries[0].parent
    dead = cache.temp_path(folder / "frame_00030.npz", pid=2**22 + 12345)   # no such pid
    dead.write_bytes(b"half written")
    old = cache.temp_path(folder / "frame_00035.npz", pid=os.getpid())     # alive but old
    old.write_bytes(b"half written")
    hour_ago = time.time() - cache.STALE_SECONDS - 10
    os.utime(old, (hour_ago, hour_ago))
    live = cache.temp_path(folder / "frame_00040.npz", pid=os.getpid())    # being written
    live.write_bytes(b"in progress")
    res = beval.evaluate(dataset, out, stereo="gt", progress=False, plots=False,
                         return_frames=True)
    assert all(r.cached for r in res["frames"])
    assert not dead.exists() and not old.exists()
    assert live.exists()
    assert cache.clean_stale(out / "cache", now=time.time() + 2 * cache.STALE_SECONDS) == 1
    assert not live.exists()
