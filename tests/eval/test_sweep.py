"""`bvs sweep` on a tiny dataset against a local Dask cluster started in the test."""

from __future__ import annotations

import json
import shutil

import pytest

from bvs import eval as beval
from bvs.cli.main import main
from bvs.errors import ConfigError
from bvs.eval.sweep import expand_grids, sweep
from bvs.testing.scenes import make_dataset

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("sweep") / "ds", videos=("walk", "alley"),
                        frames=(30, 35))


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                       dashboard_address=":0")
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


GRIDS = ["ground.thesis.block_size=16,32", "ground.thesis.max_deviation=0.2,0.4"]


def _table(res):
    return [(r["params"], r["mean"]) for r in res["rows"]]


def test_sweep_ranks_every_combination_as_bvs_eval_would(dataset, tmp_path, client):
    res = sweep(dataset, tmp_path / "s", grids=GRIDS, stereo="gt", client=client,
                progress=False)
    assert len(res["rows"]) == 4 and not res["failures"]
    accs = [r["mean"]["acc_fixed"] for r in res["rows"]]
    assert accs == sorted(accs, reverse=True) and res["best"] == res["rows"][0]
    for r in res["rows"]:
        one = beval.evaluate(dataset, None, stereo="gt", progress=False,
                             block_size=int(r["params"]["ground.thesis.block_size"]),
                             max_deviation=float(r["params"]["ground.thesis.max_deviation"]))
        assert r["mean"] == one["overall"]["mean"]
    assert (tmp_path / "s" / "sweep.md").read_text().count("\n| ") == 5
    assert (tmp_path / "s" / "plots" / "sweep_ground_thesis_block_size.png").is_file()


def test_interrupted_sweep_resumes_to_the_same_table(dataset, tmp_path, client):
    full = sweep(dataset, tmp_path / "a", grids=GRIDS, stereo="gt", client=client,
                 progress=False, plots=False)
    # an interrupted run: only part of the cache was written
    entries = sorted((tmp_path / "a" / "cache").rglob("frame_*.npz"))
    kept = entries[::2]
    for e in kept:
        target = tmp_path / "b" / e.relative_to(tmp_path / "a")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(e, target)
    resumed = sweep(dataset, tmp_path / "b", grids=GRIDS, stereo="gt", client=client,
                    progress=False, plots=False)
    assert _table(resumed) == _table(full)
    assert json.loads((tmp_path / "b" / "sweep.json").read_text())["best"]["params"] == \
        full["best"]["params"]


def test_a_failed_task_is_reported_and_the_rest_goes_on(dataset, tmp_path, client,
                                                        monkeypatch):
    import bvs.eval.sweep as sweep_mod

    real = sweep_mod._task

    def flaky(root, video, frame, *rest):
        if (video, frame) == ("walk", 35):
            raise OSError("disk gone")
        return real(root, video, frame, *rest)

    monkeypatch.setattr(sweep_mod, "_task", flaky)
    res = sweep(dataset, tmp_path / "f", grids=["ground.thesis.block_size=16,32"],
                stereo="gt", client=client, progress=False, plots=False)
    assert len(res["failures"]) == 2
    assert {(f["video"], f["frame"]) for f in res["failures"]} == {("walk", 35)}
    assert {f["params"][0] for f in res["failures"]} == {"ground.thesis.block_size=16",
                                                           "ground.thesis.block_size=32"}
    assert all("disk gone" in f["error"] for f in res["failures"])
    assert all(r["frames"] == 3 and r["failed"] == 1 for r in res["rows"])
    assert "2 failed tasks" in (tmp_path / "f" / "sweep.md").read_text()


def test_grid_errors():
    with pytest.raises(ConfigError, match="expected SECTION.NAME=V1,V2"):
        expand_grids(["nonsense"])
    with pytest.raises(ConfigError, match="swept twice"):
        expand_grids(["ground.block_size=16", "ground.block_size=32"])


def test_cli_local_cluster(dataset, tmp_path):
    out = tmp_path / "cli"
    rc = main(["sweep", str(dataset), "--detector", "refined", "--stereo", "gt",
               "--grid", "ground.refined.threshold=1,2", "--workers", "1", "--quiet",
               "--no-plots", "--out", str(out)])
    assert rc == 0
    res = json.loads((out / "sweep.json").read_text())
    assert res["detector"] == "refined" and len(res["rows"]) == 2
