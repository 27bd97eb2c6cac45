"""The example configs of the base modules run headless (``bvs run ... --no-shell``) on
data generated here: record a stereo pair, calibrate from saved shots, rectify + match."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from bvs.calib import PatternSpec, load_calibration, save_shot
from bvs.calib.synthetic import demo_rig, render_stereo_shots, render_view
from bvs.capture import VideoSink, VideoSource, read_all
from bvs.cli.main import main
from tests.support.cli import bvs_process

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
W, H = 640, 480


def example(folder: Path, name: str) -> str:
    """A copy of ``examples/name`` in ``folder``: relative paths in a config resolve
    against its own folder, so the copy reads and writes there."""
    shutil.copy(EXAMPLES / name, folder / name)
    return str(folder / name)


def write_videos(paths, pairs, segment_duration=0.0):
    sink = VideoSink([str(p) for p in paths], "FFV1", 10, segment_duration=segment_duration)
    sink.open()
    for a, b in pairs:
        sink.write(0, a)
        sink.write(1, b)
    sink.close()


def test_record_stereo_example(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rng = np.random.default_rng(0)
    pairs = [tuple(cv2.GaussianBlur((rng.random((48, 64, 3)) * 255).astype(np.uint8),
                                    (0, 0), 2) for _ in range(2)) for _ in range(5)]
    Path("cams").mkdir()
    write_videos(["cams/a.avi", "cams/b.avi"], pairs)
    # video files stand in for the two cameras (cameraIndex takes URLs / paths)
    rc = main(["run", example(tmp_path, "record_stereo.conf"), "--no-shell",
               "--set", "cameras.cameraIndex=cams/a.avi,cams/b.avi"])
    assert rc == 0
    for node, name in ((0, "left"), (1, "right")):
        # segmentDuration = 1: one-second segments, read back through their playlist
        assert Path(f"recordings/{name}_000.avi").is_file()
        got = read_all(VideoSource([f"recordings/{name}.ffconcat"]))
        assert len(got) == 5
        for fs, pair in zip(got, pairs):
            np.testing.assert_array_equal(fs.images[0], pair[node])


@pytest.fixture(scope="module")
def calib_dir(tmp_path_factory):
    """A folder where calibrate_from_shots.conf ran on rendered shots."""
    d = tmp_path_factory.mktemp("calibrated")
    spec = PatternSpec("chessboard", (9, 6), 0.03)
    for k, (a, b, _) in enumerate(render_stereo_shots(demo_rig((W, H)), spec, 10, seed=21)):
        save_shot(str(d / "calibration" / "shots"), k, [a, b])
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(d)
        assert main(["run", example(d, "calibrate_from_shots.conf"), "--no-shell"]) == 0
    return d


@pytest.fixture
def calibrated(calib_dir, monkeypatch):
    monkeypatch.chdir(calib_dir)
    return load_calibration("calibration/stereoCalibration.yml")


def test_calibrate_from_shots_example(calibrated):
    c = calibrated
    assert c.rms < 0.5
    assert abs(c.baseline - 0.12) < 0.0012
    assert abs(c.camera_matrix_1[0, 0] - 520) < 5.2


def test_rectify_and_match_example(calibrated):
    rig = demo_rig((W, H))
    rng = np.random.default_rng(1)
    ppm, Z = 800.0, 1.5
    tex = cv2.GaussianBlur((rng.random((1440, 1760)) * 255).astype(np.uint8), (0, 0), 1.5)
    A = np.array([[ppm, 0, 880.0], [0, ppm, 720.0], [0, 0, 1]])
    rv, tv = np.zeros(3), np.array([0.0, 0.0, Z])
    r2, t2 = rig.pose2(rv, tv)
    pairs = [(render_view(tex, A, rig.K1, rig.D1, rv, tv, rig.size, rng=rng),
              render_view(tex, A, rig.K2, rig.D2, r2, t2, rig.size, rng=rng))
             for _ in range(3)]
    Path("recordings").mkdir()
    # as record_stereo.conf leaves them: segments and a playlist per camera
    write_videos(["recordings/left.avi", "recordings/right.avi"], pairs, segment_duration=60)
    assert Path("recordings/left.ffconcat").is_file()
    assert main(["run", example(Path.cwd(), "rectify_and_match.conf"), "--no-shell"]) == 0
    files = sorted(Path("disparities").glob("disp_*.tiff"))
    assert [f.name for f in files] == ["disp_00000.tiff", "disp_00001.tiff", "disp_00002.tiff"]
    c = calibrated
    expected = c.P1[0, 0] * c.baseline / Z        # d = f B / Z for the fronto-parallel plane
    for f in files:
        d = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        assert d.dtype == np.float32 and d.shape == (H, W)
        valid = d >= 0
        assert valid.mean() > 0.7
        assert abs(np.median(d[valid]) - expected) < 0.03 * expected


def test_thesis_figure_4_1_style_config(tmp_path, monkeypatch):
    """Figure 4.1's shape (CaptureCV.video -> CalibrationCV -> stereo -> CaptureCV.video_writer)
    with ``mode`` taken from the section names."""
    from bvs.calib import StereoCalibration, save_calibration

    monkeypatch.chdir(tmp_path)
    rng = np.random.default_rng(2)
    right = [cv2.GaussianBlur((rng.random((60, 120, 3)) * 255).astype(np.uint8), (0, 0), 1)
             for _ in range(4)]
    pairs = [(np.roll(r, 6, axis=1), r) for r in right]
    write_videos(["left.avi", "right.avi"], pairs)
    save_calibration("cal/calib.yml", StereoCalibration.identity((120, 60), fx=100.0))
    Path("system.conf").write_text(
        "[bvs]\n"
        "modules = cap(CaptureCV.video)\n"
        "modules += calib(CalibrationCV).in1(cap.out1).in2(cap.out2)\n"
        "modules += stereo(StereoCV).inL(calib.out1).inR(calib.out2)\n"
        "modules += vid(CaptureCV.video_writer).in1(stereo.outL)\n"
        "logStatistics = off\n"
        "[video]\nnumNodes = 2\nvideoFiles = left.avi, right.avi\n"
        "[calib]\ndirectory = cal\ncalibrationFile = calib.yml\n"
        "[stereo]\nnumDisparities = 16\nblockSize = 5\n"
        "[video_writer]\nvideoFiles = disparity.avi\nrecordColor = off\n")
    assert main(["run", "system.conf", "--no-shell"]) == 0
    got = read_all(VideoSource(["disparity.avi"]))
    assert len(got) == 4
    d = cv2.cvtColor(got[-1].images[0], cv2.COLOR_BGR2GRAY)
    assert np.median(d[10:-10, 30:-10]) == 6


def test_sigterm_leaves_a_playable_recording(tmp_path):
    """An endless system (looping video -> recorder) stopped by SIGTERM finalises the file."""
    import signal
    import time

    rng = np.random.default_rng(3)
    frames = [cv2.GaussianBlur((rng.random((48, 64, 3)) * 255).astype(np.uint8), (0, 0), 2)
              for _ in range(4)]
    sink = VideoSink([str(tmp_path / "src.avi")], "FFV1", 10)
    for f in frames:
        sink.write(0, f)
    sink.close()
    (tmp_path / "loop.conf").write_text(
        "[bvs]\nmodules = cap(CaptureCV.video)\nmodules += rec(CaptureCV.recorder).in1(cap.out1)\n"
        "minRoundTime = 0.01\nlogStatistics = off\n"
        "[video]\nvideoFiles = src.avi\nloop = on\n"
        "[recorder]\nmode = record\nvideoFiles = out.avi\n")
    with bvs_process("run", "loop.conf", "--no-shell", cwd=tmp_path) as proc:
        deadline = time.monotonic() + 30
        while not (tmp_path / "out.avi").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.5)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    got = read_all(VideoSource([str(tmp_path / "out.avi")]))
    assert len(got) > 4                               # looped at least once
    for k, fs in enumerate(got):
        np.testing.assert_array_equal(fs.images[0], frames[k % 4])
