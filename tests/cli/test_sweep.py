"""`bvs sweep` on a tiny dataset against a local Dask cluster started here (--scheduler)."""

from __future__ import annotations

import json

import pytest

from bvs.cli.main import main
from bvs.eval.cache import TMP_MARK
from bvs.eval.engine import loopback_cluster_options
from bvs.testing.scenes import make_dataset

distributed = pytest.importorskip("distributed")

GRIDS = ["--grid", "ground.thesis.block_size=16,32", "--grid", "ground.max_deviation=0.2,0.4"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("cli_sweep") / "ds", frames=(30, 35))


@pytest.fixture(scope="module")
def scheduler():
    """A cluster of its own: scheduler and one worker process on loopback TCP."""
    cluster = distributed.LocalCluster(n_workers=1, **loopback_cluster_options())
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    yield cluster.scheduler_address
    cluster.close()


def _sweep(dataset, out, scheduler, *extra):
    return main(["sweep", str(dataset), "--stereo", "precomputed", *GRIDS, "--quiet",
                 "--no-plots", "--scheduler", scheduler, "--out", str(out), *extra])


def _entries(out):
    """The per-frame result entries (cache/KEY/VIDEO/frame_N.npz), not the disparities."""
    return {p.relative_to(out): p.stat().st_mtime_ns
            for p in (out / "cache").glob("*/*/frame_*.npz")
            if p.parts[-3] != "disparity" and TMP_MARK not in p.name}   # not half-written


def test_sweep_on_a_cluster_ranks_every_combination(dataset, tmp_path, scheduler, capsys):
    out = tmp_path / "s"
    assert main(["sweep", str(dataset), "--stereo", "precomputed", *GRIDS, "--quiet",
                 "--scheduler", scheduler, "--rank", "auc", "--out", str(out),
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["metric"] == "auc_roc" and res["axes"] == ["ground.thesis.block_size",
                                                          "ground.max_deviation"]
    assert len(res["rows"]) == 4 and not res["failures"]
    assert {(r["params"]["ground.thesis.block_size"], r["params"]["ground.max_deviation"])
            for r in res["rows"]} == {("16", "0.2"), ("16", "0.4"), ("32", "0.2"),
                                      ("32", "0.4")}
    aucs = [r["mean"]["auc_roc"] for r in res["rows"]]
    assert aucs == sorted(aucs, reverse=True) and res["best"] == res["rows"][0]
    assert all(r["frames"] == 4 and r["failed"] == 0 for r in res["rows"])
    # the block size changes ∫ROC: the ranking is not the grid order by accident
    assert len({round(a, 12) for a in aucs}) > 1
    md = (out / "sweep.md").read_text()
    assert "Best: ground.thesis.block_size=" in md and md.count("\n| ") == 5
    for axis in ("ground_thesis_block_size", "ground_max_deviation"):
        assert (out / "plots" / f"sweep_{axis}.png").stat().st_size > 0
    # the workers wrote the per-frame cache: one folder per setting, 4 frames each
    keys = {p.parent.parent.name for p in _entries(out)}
    assert len(keys) == 4 and len(_entries(out)) == 16


@pytest.fixture(scope="module")
def threads():
    """A TCP cluster whose worker is a thread of this process: a failure injected here
    (monkeypatch) reaches its tasks."""
    cluster = distributed.LocalCluster(
        n_workers=1, **loopback_cluster_options(processes=False, protocol="tcp"))
    yield cluster.scheduler_address
    cluster.close()


def test_interrupted_sweep_resumes_to_the_same_table(dataset, tmp_path, threads, capsys,
                                                     monkeypatch):
    import bvs.eval.sweep as sweep_mod

    real = sweep_mod._task

    def broken(root, video, frame, *rest):
        if (video, frame) == ("walk", 35):
            raise OSError("disk gone")
        return real(root, video, frame, *rest)

    out = tmp_path / "run"
    monkeypatch.setattr(sweep_mod, "_task", broken)   # the interruption: 4 tasks fail
    assert _sweep(dataset, out, threads) == 1           # the rest went on, exit non-zero
    first = capsys.readouterr().out
    assert first.count("- video walk frame 35 (ground.thesis.block_size=") == 4
    assert "ground.max_deviation=0.4): OSError: disk gone" in first
    assert "4 failed tasks" in first
    done = _entries(out)
    assert len(done) == 12                              # every task but the failed ones
    monkeypatch.setattr(sweep_mod, "_task", real)       # resume
    assert _sweep(dataset, out, threads) == 0
    resumed = (out / "sweep.md").read_text()
    after = _entries(out)
    assert len(after) == 16
    assert all(after[p] == t for p, t in done.items())  # reused, not recomputed
    assert _sweep(dataset, tmp_path / "fresh", threads) == 0
    assert resumed == (tmp_path / "fresh" / "sweep.md").read_text()
    assert json.loads((out / "sweep.json").read_text())["rows"] == \
        json.loads((tmp_path / "fresh" / "sweep.json").read_text())["rows"]


def test_sweep_killed_mid_way_resumes_to_the_same_table(tmp_path):
    import os
    import signal
    import subprocess
    import time

    from tests.support.cli import popen_bvs, run_bvs

    root = make_dataset(tmp_path / "ds", frames=tuple(range(30, 38)))   # 16 frames
    args = ["sweep", root, "--stereo", "precomputed", "--grid",
            "ground.thesis.block_size=8,16,32", "--grid", "ground.max_deviation=0.2,0.3,0.4",
            "--workers", "1", "--quiet", "--no-plots"]
    out = tmp_path / "run"
    log = (tmp_path / "stderr.txt").open("w")
    proc = popen_bvs(*args, "--out", out, stdout=subprocess.DEVNULL, stderr=log)
    try:
        deadline = time.monotonic() + 120
        while proc.poll() is None and len(_entries(out) if out.exists() else ()) < 20:
            assert time.monotonic() < deadline, "bvs sweep wrote no cache entries"
            time.sleep(0.005)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)          # interrupted: 20 or so of 144 done
    finally:
        proc.wait(timeout=60)
        log.close()
    done = _entries(out)
    why = f"exit {proc.returncode}, {len(done)} entries: {(tmp_path / 'stderr.txt').read_text()}"
    if proc.returncode != 0:   # killed mid-way (it may also have finished before the kill)
        assert proc.returncode == -signal.SIGKILL and len(done) >= 20, why
        assert not (out / "sweep.md").exists(), why
    # resume in a fresh process too: the cache stamp hashes the bvs.eval sources, which
    # this test session read when it started (others may edit them in a shared tree)
    res = run_bvs(*args, "--out", out, timeout=300)
    assert res.returncode == 0, res.stderr
    after = _entries(out)
    assert len(after) == 144 and all(after[p] == t for p, t in done.items())
    assert not list((out / "cache").rglob(f"*{TMP_MARK}*"))     # the killed run's cleared
    assert main([*map(str, args), "--out", str(tmp_path / "fresh")]) == 0
    assert (out / "sweep.md").read_text() == (tmp_path / "fresh" / "sweep.md").read_text()


def test_sweep_says_where_it_wrote(tmp_path, monkeypatch, capsys):
    import bvs.eval.sweep as sweep_mod

    monkeypatch.setattr(sweep_mod, "sweep", lambda *a, **k: {"failures": []})
    monkeypatch.setattr(sweep_mod, "sweep_md", lambda res: "# table\n")
    out = tmp_path / "s"
    assert main(["sweep", str(tmp_path), "--detector", "thesis", "--grid",
                 "ground.thesis.block_size=16,32", "--out", str(out)]) == 0
    got = capsys.readouterr()
    assert got.out == "# table\n"
    assert got.err.strip().splitlines()[-1] == (
        f"bvs sweep: sweep.md, sweep.csv and sweep.json in {out}/; a plot per parameter in "
        f"{out}/plots")
