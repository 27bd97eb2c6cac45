"""CalibrationCV module: live auto-shot calibration, reuse of the file, saved shots."""

import logging

import cv2
import numpy as np
import pytest

import bvs
from bvs.calib import PatternSpec, StereoCalibration, detect, load_calibration, save_calibration
from bvs.calib.synthetic import demo_rig, render_stereo_shots
from bvs.connector import OutputPort
from bvs.errors import BVSError, ModuleConfigError
from bvs.modules.CalibrationCV import CalibrationCV
from bvs.testing import listen
from tests.support.cli import run_bvs

W, H = 640, 480
SPEC = PatternSpec("chessboard", (9, 6), 0.03)


@pytest.fixture(scope="module")
def shots():
    return render_stereo_shots(demo_rig((W, H)), SPEC, 10, seed=11)


def feeder(mod, n=2):
    ports = [OutputPort(f"src{i}", np.ndarray) for i in range(n)]
    for i, p in enumerate(ports, start=1):
        mod.inputs[f"in{i}"].source = p
    return ports


def make(tmp_path, **kw):
    opts = dict(pattern="chessboard", gridX=9, gridY=6, gridBlobSize=0.03,
                directory=str(tmp_path / "cal"), numDetections=8, autoShotDelay=1e-9)
    opts.update(kw)
    return CalibrationCV("calib", **opts)


def test_live_calibration_saves_and_reuses(tmp_path, shots, caplog):
    mod = make(tmp_path, saveImages=True)
    assert {"in1", "in2", "inShot"} <= set(mod.inputs)
    assert {"out1", "out2", "outPreview"} <= set(mod.outputs)
    src = feeder(mod)
    listen(mod, "outPreview")        # the preview is drawn only when someone reads it
    mod.setup()
    with caplog.at_level(logging.INFO, logger="bvs.calib"):
        for a, b, _ in shots:
            src[0].send(a)
            src[1].send(b)
            assert mod.execute() == bvs.Status.OK
            if mod.calib is not None:
                break
    assert mod.calib is not None, "calibration did not finish on 10 shots"
    path = tmp_path / "cal" / "stereoCalibration.yml"
    assert path.exists()
    assert len(list((tmp_path / "cal" / "shots").glob("shot_*_1.png"))) == 8
    assert any("stereo RMS" in r.getMessage() for r in caplog.records)
    c = load_calibration(path)
    assert c.rms < 0.5 and abs(c.baseline - 0.12) < 0.0012
    assert mod.outPreview.value is not None and mod.outPreview.value.shape == (H, W, 3)
    mod.teardown()

    # a second run reuses the file and rectifies at once
    again = make(tmp_path)
    src = feeder(again)
    again.setup()
    assert again.calib is not None
    a, b, _ = shots[-1]
    src[0].send(a)
    src[1].send(b)
    assert again.execute() == bvs.Status.OK
    ra, rb = again.out1.value, again.out2.value
    da, db = detect(ra, SPEC), detect(rb, SPEC)
    assert da is not None and db is not None
    assert np.abs(da.image_points[:, 1] - db.image_points[:, 1]).max() < 0.5

    # wrong frame size: an error naming the file, not silent garbage
    src[0].send(cv2.resize(a, (320, 240)))
    src[1].send(cv2.resize(b, (320, 240)))
    with pytest.raises(BVSError, match="stereoCalibration.yml.*640x480.*320x240"):
        again.execute()


def test_calibrate_from_saved_shots_then_shutdown(tmp_path, shots):
    from bvs.calib import save_shot

    d = tmp_path / "myshots"
    for k, (a, b, _) in enumerate(shots):
        save_shot(str(d), k, [a, b])
    mod = make(tmp_path, useSavedImages=True, shotDirectory=str(d))
    mod.setup()
    assert mod.execute() == bvs.Status.SHUTDOWN
    report = mod.report
    assert mod.execute() == bvs.Status.SHUTDOWN     # drain round: no second calibration
    assert mod.report is report
    c = load_calibration(tmp_path / "cal" / "stereoCalibration.yml")
    assert abs(c.camera_matrix_1[0, 0] - 520) < 5.2 and c.rms < 0.5
    assert len(mod.report.kept) >= 8


def test_saved_shots_missing_is_an_error(tmp_path):
    mod = make(tmp_path, useSavedImages=True)
    with pytest.raises(BVSError, match="shots"):    # in setup(), before round 0
        mod.setup()


def test_require_calibration(tmp_path):
    mod = make(tmp_path, requireCalibration=True)
    with pytest.raises(BVSError, match="stereoCalibration.yml.*not found"):
        mod.setup()


def test_manual_shots(tmp_path, shots):
    mod = make(tmp_path, autoShotDelay=0, numDetections=3)
    src = feeder(mod)
    mod.setup()
    a, b, _ = shots[0]
    for _ in range(2):
        src[0].send(a)
        src[1].send(b)
        mod.execute()
    assert len(mod.shots) == 0                       # no request, no shot
    mod.set_option("takeShot", True)
    assert mod.takeShot is False                     # a trigger, not a state
    src[0].send(a)
    src[1].send(b)
    mod.execute()
    assert len(mod.shots) == 1
    trig = OutputPort("trigger", object)
    mod.inShot.source = trig
    trig.send(1)
    src[0].send(a)
    src[1].send(b)
    mod.execute()
    assert len(mod.shots) == 2


def test_guide_only_counts_shots_in_the_target_sector(tmp_path):
    small = PatternSpec("chessboard", (5, 4), 0.05)
    # pattern centres (x, y) of camera 1, and whether the guide should take the shot
    plan = [((320, 240), False),   # centre sector, but (0, 0) comes first
            ((185, 85), True),     # (0, 0)
            ((195, 100), False),    # (0, 0) again: done, now (0, 1) is wanted
            ((520, 85), False),    # (0, 2)
            ((320, 80), True),     # (0, 1)
            ((525, 95), True),     # (0, 2)
            ((185, 240), False),   # (1, 0): serpentine, (1, 2) comes first
            ((520, 240), True)]    # (1, 2)
    shots = render_stereo_shots(demo_rig((W, H)), small, len(plan), seed=2,
                                distance=(0.7, 0.75), centres=[c for c, _ in plan],
                                max_tilt_deg=15)
    mod = make(tmp_path, gridX=5, gridY=4, gridBlobSize=0.05, useCalibrationGuide=True,
               sectorDetections=1)
    src = feeder(mod)
    listen(mod, "outPreview")
    mod.setup()
    for (a, b, _), (centre, take) in zip(shots, plan):
        assert detect(a, small) is not None
        src[0].send(a)
        src[1].send(b)
        before = len(mod.shots)
        mod.execute()
        assert (len(mod.shots) > before) == take, centre
    assert mod.guide.current == (1, 1) and mod.guide.accepted == 4
    prev = mod.outPreview.value
    assert prev.shape == (H, W, 3)
    green = (prev[:, :, 1] == 255) & (prev[:, :, 0] == 0) & (prev[:, :, 2] == 0)
    ys, xs = np.nonzero(green)
    assert W // 3 <= xs.min() and xs.max() < 2 * W // 3 + 5   # target sector (1, 1) framed


def test_identity_file_passes_images_through(tmp_path):
    c = StereoCalibration.identity((64, 48), fx=60.0)
    save_calibration(tmp_path / "cal" / "id.yml", c)
    mod = make(tmp_path, calibrationFile="id.yml", addGridOverlay=False)
    src = feeder(mod)
    mod.setup()
    rng = np.random.default_rng(0)
    a = (rng.random((48, 64, 3)) * 255).astype(np.uint8)
    b = (rng.random((48, 64, 3)) * 255).astype(np.uint8)
    src[0].send(a)
    src[1].send(b)
    mod.execute()
    np.testing.assert_array_equal(mod.out1.value, a)
    np.testing.assert_array_equal(mod.out2.value, b)
    mod.set_option("addGridOverlay", True)
    src[0].send(a)
    src[1].send(b)
    mod.execute()
    assert (mod.out1.value[16] == (0, 255, 0)).all()


def test_only_cameras_that_need_it_are_rectified(tmp_path):
    """Issue 14: an already rectified camera's images are passed on as they are (the
    same arrays, at no cost), bit for bit what remapping gives; the other camera's are
    remapped, as are float images."""
    from bvs.calib import rectify_maps, rectify_pair

    c = StereoCalibration.identity((64, 48), fx=60.0)
    c.dist_coeffs_1 = np.array([[-0.3, 0.1, 0.0, 0.0, 0.0]])   # camera 1 needs rectifying
    save_calibration(tmp_path / "cal" / "half.yml", c)
    save_calibration(tmp_path / "cal" / "id.yml", StereoCalibration.identity((64, 48), 60.0))
    rng = np.random.default_rng(1)
    a = (rng.random((48, 64)) * 255).astype(np.uint8)
    b = (rng.random((48, 64)) * 255).astype(np.uint8)
    for name in ("half.yml", "id.yml"):
        mod = make(tmp_path, calibrationFile=name)
        src = feeder(mod)
        mod.setup()
        src[0].send(a)
        src[1].send(b)
        assert mod.execute() == bvs.Status.OK
        want = rectify_pair(a, b, rectify_maps(load_calibration(tmp_path / "cal" / name)))
        np.testing.assert_array_equal(mod.out1.value, want[0])
        np.testing.assert_array_equal(mod.out2.value, want[1])
        assert mod.out2.value is src[1].value                 # camera 2: the identity
        assert (mod.out1.value is src[0].value) == (name == "id.yml")
        if name == "half.yml":
            assert not np.array_equal(want[0], a)
    af, bf = a.astype(np.float32), b.astype(np.float32)        # float: always remapped
    src[0].send(af)
    src[1].send(bf)
    mod.execute()
    assert mod.out1.value is not src[0].value and mod.out2.value is not src[1].value
    np.testing.assert_array_equal(mod.out1.value, af)


def test_single_node(tmp_path, shots):
    mod = make(tmp_path, numNodes=1, numDetections=6)
    assert "in2" not in mod.inputs and "out2" not in mod.outputs
    (src,) = feeder(mod, 1)
    mod.setup()
    for a, _, _ in shots:
        src.send(a)
        mod.execute()
        if mod.calib is not None:
            break
    assert mod.calib is not None and mod.calib.baseline == 0
    assert abs(mod.calib.camera_matrix_1[0, 0] - 520) < 5.2


def setup_error(tmp_path, option, **kw):
    """Set up a module made with ``kw``; the error must be one line naming the module
    ('calib') and ``option``. Returns the message."""
    mod = make(tmp_path, **kw)
    with pytest.raises(BVSError) as e:
        mod.setup()
    msg = str(e.value)
    assert isinstance(e.value, ModuleConfigError)
    assert "\n" not in msg and "'calib'" in msg and option in msg, msg
    return msg


@pytest.mark.parametrize("count,grid,expected", [
    (0, 9, "no saved calibration shots"),
    (2, 9, "only 2 of 2"),                 # the solver needs three
    (4, 7, "only 0 of 4 shots show the chessboard 7x6 pattern"),   # another pattern
])
def test_missing_or_unusable_shots_fail_in_setup(tmp_path, shots, count, grid, expected):
    from bvs.calib import save_shot

    for k, (a, b, _) in enumerate(shots[:count]):
        save_shot(str(tmp_path / "myshots"), k, [a, b])
    msg = setup_error(tmp_path, "shotDirectory", useSavedImages=True, gridX=grid,
                      shotDirectory=str(tmp_path / "myshots"))
    assert expected in msg and "myshots" in msg


def test_calibration_file_and_pattern_errors_fail_in_setup(tmp_path):
    msg = setup_error(tmp_path, "calibrationFile", requireCalibration=True)
    assert "stereoCalibration.yml" in msg
    (tmp_path / "cal").mkdir()
    (tmp_path / "cal" / "bad.yml").write_text("%YAML:1.0\nfoo: 1\n")
    assert "bad.yml" in setup_error(tmp_path, "calibrationFile", calibrationFile="bad.yml")
    setup_error(tmp_path, "charucoDictionary", pattern="charuco", charucoDictionary="DICT_NOPE")


def test_unwritable_calibration_folder_fails_in_setup(tmp_path):
    (tmp_path / "file").write_text("not a folder")
    setup_error(tmp_path, "directory", directory=str(tmp_path / "file" / "cal"))


def test_bvs_run_without_shots_is_one_line_and_non_zero(tmp_path):
    (tmp_path / "c.conf").write_text(
        "[bvs]\nmodules = calib(CalibrationCV.calibration)\nlogStatistics = off\n"
        "[calibration]\nuseSavedImages = on\nshotDirectory = noshots\n")
    p = run_bvs("run", "c.conf", "--no-shell", cwd=tmp_path, timeout=120)
    assert p.returncode != 0
    assert "Traceback" not in p.stderr + p.stdout
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if "shotDirectory" in ln]
    assert len(errors) == 1 and "'calib'" in errors[0] and "noshots" in errors[0], p.stderr
    others = [ln for ln in lines if ln not in errors]        # at most a run summary
    assert len(others) <= 1 and all(ln.startswith("bvs") for ln in others), p.stderr


def test_runtime_options_reach_the_session(tmp_path):
    mod = make(tmp_path)
    mod.setup()
    mod.set_option("autoShotDelay", 5.0)
    mod.set_option("numDetections", 4)
    mod.set_option("saveImages", True)
    s = mod.session
    assert (s.auto_shot_delay, s.num_detections, s.save_images, s.wanted) == (5.0, 4, True, 4)
    mod.set_option("takeShot", True)
    mod.set_option("autoShotDelay", 0.0)
    assert s.shot_due()                                # the request waits for the pattern
