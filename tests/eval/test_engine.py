"""bvs.eval.engine: the Dask task engine of bvs eval and bvs sweep."""

from __future__ import annotations

import shutil

import pytest

from bvs import eval as beval
from bvs.dataset import DatasetError, layout
from bvs.errors import ConfigError
from bvs.eval.engine import TaskFailure, loopback_cluster_options, run_tasks
from bvs.eval.frame import Settings, evaluate_frame
from bvs.testing.scenes import make_dataset

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("engine") / "ds", frames=(30, 35))


@pytest.fixture(scope="module")
def client():
    # worker processes, as a real cluster: tasks and results cross a pickle
    cluster = distributed.LocalCluster(n_workers=2, **loopback_cluster_options())
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def broken(dataset, tmp_path_factory):
    """The dataset with frame walk/35's precomputed disparity unreadable."""
    root = tmp_path_factory.mktemp("engine_broken") / "ds"
    shutil.copytree(dataset, root)
    layout.disparity_path(root, "walk", 35).write_bytes(b"not an npz")
    return root


def _jobs(root, settings_list):
    tasks = [(v, f) for v in ("walk", "alley") for f in (30, 35)]
    jobs = [(str(root), v, f, s) for s in settings_list for v, f in tasks]
    labels = [{"video": v, "frame": f, "params": [f"ground.block_size={s.block_size}"]}
              for s in settings_list for v, f in tasks]
    return jobs, labels


def test_cluster_gives_the_figures_of_the_synchronous_path(dataset, tmp_path, client):
    sync = beval.evaluate(dataset, tmp_path / "sync", stereo="precomputed", workers=1,
                          progress=False, plots=False, return_frames=True)
    dask = beval.evaluate(dataset, tmp_path / "dask", stereo="precomputed", client=client,
                          progress=False, plots=False, return_frames=True)
    assert dask["overall"] == sync["overall"] and dask["videos"] == sync["videos"]
    assert [(r.video, r.frame) for r in dask["frames"]] == \
        [(r.video, r.frame) for r in sync["frames"]]
    assert not any(r.cached for r in dask["frames"])   # computed on the workers
    # the workers wrote the per-frame cache: a rerun reads every frame from it
    again = beval.evaluate(dataset, tmp_path / "dask", stereo="precomputed", client=client,
                           progress=False, plots=False, return_frames=True)
    assert all(r.cached for r in again["frames"]) and again["overall"] == sync["overall"]


def test_results_come_back_in_job_order(dataset, client):
    jobs, labels = _jobs(dataset, [Settings(stereo="precomputed", block_size=b)
                                   for b in (16, 32)])
    on_dask, fail_dask = run_tasks(evaluate_frame, jobs, labels=labels, client=client,
                                   progress=False)
    here, fail_here = run_tasks(evaluate_frame, jobs, labels=labels, progress=False)
    assert not fail_dask and not fail_here
    assert [(r.video, r.frame, r.metrics) for r in on_dask] == \
        [(r.video, r.frame, r.metrics) for r in here]
    assert [r.video for r in here[:4]] == ["walk", "walk", "alley", "alley"]


@pytest.mark.parametrize("where", ["here", "dask"])
def test_a_failing_frame_is_reported_and_the_rest_complete(broken, client, where):
    settings = [Settings(stereo="precomputed", block_size=b) for b in (16, 32)]
    jobs, labels = _jobs(broken, settings)
    results, failures = run_tasks(evaluate_frame, jobs, labels=labels, keep_going=True,
                                  progress=False, client=client if where == "dask" else None)
    assert [f.index for f in sorted(failures, key=lambda f: f.index)] == [1, 5]
    assert all(isinstance(f, TaskFailure) for f in failures)
    assert {(f.label["video"], f.label["frame"]) for f in failures} == {("walk", 35)}
    assert sorted(f.label["params"][0] for f in failures) == ["ground.block_size=16",
                                                              "ground.block_size=32"]
    lines = sorted(f.describe() for f in failures)
    assert lines[0].startswith("video walk, frame 35, params ground.block_size=16: ")
    assert all(r is None for i, r in enumerate(results) if i in (1, 5))
    assert all(r is not None for i, r in enumerate(results) if i not in (1, 5))


def test_without_keep_going_the_failure_is_raised_naming_the_frame(broken, client):
    with pytest.raises(DatasetError, match="'walk' frame 35"):
        beval.evaluate(broken, None, stereo="precomputed", client=client, progress=False)
    with pytest.raises(DatasetError, match="'walk' frame 35"):
        beval.evaluate(broken, None, stereo="precomputed", workers=1, progress=False)


def test_a_scheduler_address_needs_a_protocol(dataset):
    with pytest.raises(ConfigError, match="tcp://HOST:PORT"):
        run_tasks(evaluate_frame, [(str(dataset), "walk", 30, Settings())],
                  scheduler="localhost:8786", progress=False)


def test_bvs_eval_scheduler_option(dataset, tmp_path, client):
    import json

    from bvs.cli.main import main

    args = [str(dataset), "--stereo", "precomputed", "--quiet", "--no-plots"]
    assert main(["eval", *args, "--workers", "1", "--out", str(tmp_path / "here")]) == 0
    with distributed.get_task_stream(client=client) as stream:
        assert main(["eval", *args, "--scheduler", client.scheduler.address,
                     "--out", str(tmp_path / "there")]) == 0
    assert len(stream.data) == 4                      # the 4 frames ran on that cluster
    here, there = (json.loads((tmp_path / d / "results.json").read_text())
                   for d in ("here", "there"))
    assert there["overall"] == here["overall"] and there["videos"] == here["videos"]


def test_a_comparison_runs_all_detectors_on_one_cluster(dataset, tmp_path, monkeypatch):
    from bvs.calib.calibfile import StereoCalibration, save_calibration
    from bvs.eval.compare import compare

    root = tmp_path / "ds"
    shutil.copytree(dataset, root)
    save_calibration(layout.calib_path(root), StereoCalibration.identity((256, 192), 220.0,
                                                                         0.12))
    here = compare(root, tmp_path / "here", ["thesis", "normals"], stereo="precomputed",
                   workers=1, progress=False, plots=False)
    opened = []
    real = distributed.LocalCluster

    def counted(*args, **kwargs):
        opened.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(distributed, "LocalCluster", counted)
    there = compare(root, tmp_path / "there", ["thesis", "normals"], stereo="precomputed",
                    workers=2, progress=False, plots=False)
    assert len(opened) == 1 and opened[0]["n_workers"] == 2   # once for both detectors
    assert opened[0]["host"] == "127.0.0.1" and opened[0]["dashboard_address"] is None
    assert there["comparison"] == here["comparison"]
