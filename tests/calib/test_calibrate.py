"""bvs.calib on synthetic shots rendered from a known stereo rig."""

import cv2
import numpy as np
import pytest

from bvs.calib import (
    CalibrationGuide,
    PatternSpec,
    StereoCalibration,
    calibrate_single,
    calibrate_stereo,
    detect,
    detect_two_stage,
    load_calibration,
    rectify_maps,
    rectify_pair,
    render_pattern,
    save_calibration,
    serpentine_order,
)
from bvs.calib.synthetic import demo_rig, random_board_poses, render_stereo_shots, render_view
from bvs.errors import BVSError

W, H = 640, 480


def make_rig():
    return demo_rig((W, H))


def render_shots(rig, spec, n, seed=3):
    return render_stereo_shots(rig, spec, n, seed)


@pytest.fixture(scope="module")
def rig():
    return make_rig()


@pytest.fixture(scope="module")
def spec():
    return PatternSpec("chessboard", (9, 6), 0.03)


@pytest.fixture(scope="module")
def shots(rig, spec):
    return render_shots(rig, spec, 12)


@pytest.fixture(scope="module")
def report(shots, spec):
    d1, d2 = [], []
    for a, b, _ in shots:
        da, db = detect_two_stage(a, spec), detect_two_stage(b, spec)
        if da is not None and db is not None:
            d1.append(da)
            d2.append(db)
    assert len(d1) >= 8, f"only {len(d1)} of {len(shots)} synthetic shots detected"
    return calibrate_stereo(d1, d2, (W, H), max_view_error=1.0)


def test_recovers_the_rig(report, rig):
    c = report.calibration
    for K, Kt in ((c.camera_matrix_1, rig.K1), (c.camera_matrix_2, rig.K2)):
        for (i, j) in ((0, 0), (1, 1), (0, 2), (1, 2)):
            assert abs(K[i, j] - Kt[i, j]) < 0.01 * Kt[i, j], (i, j, K[i, j], Kt[i, j])
    b_true = np.linalg.norm(rig.T)
    assert abs(c.baseline - b_true) < 0.01 * b_true
    assert c.rms < 0.5
    assert report.view_errors.shape == (len(report.kept), 2)
    assert report.view_errors.max() < 1.0


def test_rectified_points_share_rows(report, rig, spec):
    c = report.calibration
    rng = np.random.default_rng(9)
    obj = spec.object_points().astype(np.float64)
    poses = random_board_poses(5, spec.size, rig, obj, rng=rng)
    worst = 0.0
    for rv, tv in poses:
        p1, _ = cv2.projectPoints(obj, rv, tv, rig.K1, rig.D1)
        r2, t2 = rig.pose2(rv, tv)
        p2, _ = cv2.projectPoints(obj, r2, t2, rig.K2, rig.D2)
        q1 = cv2.undistortPoints(p1, c.camera_matrix_1, c.dist_coeffs_1, R=c.R1, P=c.P1)
        q2 = cv2.undistortPoints(p2, c.camera_matrix_2, c.dist_coeffs_2, R=c.R2, P=c.P2)
        worst = max(worst, float(np.abs(q1[:, 0, 1] - q2[:, 0, 1]).max()))
        # and left of the right image point is the left one (positive disparity)
        assert (q1[:, 0, 0] - q2[:, 0, 0] > 0).all()
    assert worst < 0.5


def test_rectified_images_row_aligned(report, shots, spec):
    """Detections in rectified images lie on the same rows (through the remap maps)."""
    maps = rectify_maps(report.calibration)
    a, b, _ = shots[0]
    ra, rb = rectify_pair(a, b, maps)
    da, db = detect(ra, spec), detect(rb, spec)
    assert da is not None and db is not None
    assert np.abs(da.image_points[:, 1] - db.image_points[:, 1]).max() < 0.5


def test_outlier_view_rejected(shots, spec):
    d1, d2 = [], []
    for a, b, _ in shots[:10]:
        da, db = detect(a, spec), detect(b, spec)
        if da is not None and db is not None:
            d1.append(da)
            d2.append(db)
    # corrupt one view: shift a corner by 6 px in camera 2
    bad = d2[2].image_points.copy()
    bad[:10] += 6.0
    d2[2] = type(d2[2])(bad, d2[2].object_points, d2[2].ids)
    rep = calibrate_stereo(d1, d2, (W, H), max_view_error=0.6)
    assert 2 in rep.rejected and 2 not in rep.kept
    assert rep.calibration.rms < 0.5


def test_single_camera_calibration(shots, spec, rig):
    dets = [d for d in (detect(a, spec) for a, _, _ in shots) if d is not None]
    rep = calibrate_single(dets, (W, H))
    K = rep.calibration.camera_matrix_1
    assert abs(K[0, 0] - rig.K1[0, 0]) < 0.01 * rig.K1[0, 0]
    assert rep.calibration.baseline == 0


@pytest.mark.parametrize("kind,grid", [("circles", (7, 5)), ("acircles", (4, 11)),
                                        ("charuco", (7, 5))])
def test_other_patterns_detected_in_perspective(kind, grid, rig):
    spec = PatternSpec(kind, grid, 0.03)
    tex, A = render_pattern(spec, 1200)
    obj = spec.object_points()
    rv, tv = random_board_poses(1, spec.size, rig, obj, distance=(0.35, 0.45),
                                max_tilt_deg=20, rng=np.random.default_rng(4))[0]
    img = render_view(tex, A, rig.K1, rig.D1, rv, tv, rig.size)
    d = detect(img, spec)
    assert d is not None
    truth, _ = cv2.projectPoints(d.object_points.astype(np.float64), rv, tv, rig.K1, rig.D1)
    assert np.abs(truth.reshape(-1, 2) - d.image_points).max() < 1.0
    assert len(d) >= (6 if kind == "charuco" else grid[0] * grid[1])


def test_calibration_file_round_trip(report, tmp_path):
    p = tmp_path / "sub" / "calib.yml"
    save_calibration(p, report.calibration)
    c = load_calibration(p)
    for k in ("camera_matrix_1", "dist_coeffs_2", "R", "T", "P2", "Q", "F"):
        np.testing.assert_allclose(getattr(c, k), getattr(report.calibration, k), rtol=1e-12)
    assert c.image_size == (W, H) and c.valid_roi_1 == report.calibration.valid_roi_1
    assert abs(c.rms - report.calibration.rms) < 1e-12 and c.fisheye is False


def test_calibration_file_errors(tmp_path):
    with pytest.raises(BVSError, match="not found"):
        load_calibration(tmp_path / "none.yml")
    p = tmp_path / "partial.yml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("image_size", np.array([[64, 48]], np.int32))
    fs.write("camera_matrix_1", np.eye(3))
    fs.release()
    with pytest.raises(BVSError, match=r"partial.yml.*'dist_coeffs_1'"):
        load_calibration(p)


def test_identity_calibration_gives_identity_maps(tmp_path):
    c = StereoCalibration.identity((80, 60), fx=70.0, baseline=0.1)
    p = tmp_path / "c.yml"
    save_calibration(p, c)
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_APPEND)  # extra keys are ignored
    fs.write("fx", 70.0)
    fs.write("baseline", 0.1)
    fs.release()
    m = rectify_maps(load_calibration(p))
    xs, ys = np.meshgrid(np.arange(80, dtype=np.float32), np.arange(60, dtype=np.float32))
    for mx, my in ((m[0], m[1]), (m[2], m[3])):
        np.testing.assert_allclose(mx, xs, atol=1e-3)
        np.testing.assert_allclose(my, ys, atol=1e-3)
    img = (np.random.default_rng(0).random((60, 80)) * 255).astype(np.uint8)
    a, b = rectify_pair(img, img, m)
    np.testing.assert_array_equal(a, img)
    with pytest.raises(BVSError, match="80x60"):
        rectify_pair(img[:50], img[:50], m)


def test_guide_order_and_sector_acceptance():
    assert serpentine_order() == [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0),
                                  (2, 0), (2, 1), (2, 2)]
    g = CalibrationGuide(per_sector=2, image_size=(300, 300))
    centres = {sec: (sec[1] * 100 + 50, sec[0] * 100 + 50) for sec in serpentine_order()}
    visited = []
    assert not g.offer(centres[(2, 2)])           # wrong sector: not counted
    assert g.accepted == 0 and g.current == (0, 0)
    while not g.done:
        cur = g.current
        visited.append(cur)
        wrong = next(s for s in centres if s != cur)
        assert not g.offer(centres[wrong])
        assert g.offer(centres[cur]) and g.offer(centres[cur])
    assert visited == serpentine_order()
    assert g.accepted == g.total == 18 and g.current is None
    assert not g.offer(centres[(0, 0)])
    assert g.sector_of((299.9, 0)) == (0, 2) and g.sector_of((-5, 400)) == (2, 0)


def test_guide_preview_draws_target_sector():
    g = CalibrationGuide(per_sector=1, image_size=(300, 240))
    g.offer((50, 40))                               # (0, 0) done, now (0, 1)
    img = g.draw(np.zeros((240, 300), np.uint8), centre=(150, 40))
    assert img.shape == (240, 300, 3)
    green = (img[:, :, 1] == 255) & (img[:, :, 0] == 0) & (img[:, :, 2] == 0)
    ys, xs = np.nonzero(green)
    assert xs.min() >= 100 and xs.max() < 200 and ys.max() < 80   # frame of sector (0, 1)
    assert img[40, 50].max() > 0                    # done sector greyed


def test_fisheye_model(shots, spec, rig, tmp_path):
    d1, d2 = zip(*[(detect(a, spec), detect(b, spec)) for a, b, _ in shots[:9]])
    rep = calibrate_stereo(list(d1), list(d2), (W, H), fisheye=True)
    c = rep.calibration
    assert c.fisheye and c.rms < 0.5 and abs(c.baseline - 0.12) < 0.0012
    save_calibration(tmp_path / "f.yml", c)
    c2 = load_calibration(tmp_path / "f.yml")
    assert c2.fisheye and c2.dist_coeffs_1.size == 4
    obj = spec.object_points().astype(np.float64)
    rv, tv = shots[10][2]
    p1, _ = cv2.projectPoints(obj, rv, tv, rig.K1, rig.D1)
    p2, _ = cv2.projectPoints(obj, *rig.pose2(rv, tv), rig.K2, rig.D2)
    q1 = cv2.fisheye.undistortPoints(p1, c.camera_matrix_1, c.dist_coeffs_1, R=c.R1, P=c.P1)
    q2 = cv2.fisheye.undistortPoints(p2, c.camera_matrix_2, c.dist_coeffs_2, R=c.R2, P=c.P2)
    assert np.abs(q1[:, 0, 1] - q2[:, 0, 1]).max() < 0.5
    assert rectify_maps(c2)[0].shape == (H, W)


def test_charuco_stereo_with_partial_views(rig):
    spec = PatternSpec("charuco", (8, 6), 0.03)
    shots = render_stereo_shots(rig, spec, 10, seed=5, distance=(0.35, 0.55))
    d1 = [detect(a, spec) for a, _, _ in shots]
    d2 = [detect(b, spec) for _, b, _ in shots]
    assert any(d is not None and len(d) < 35 for d in d1 + d2)   # some boards partly seen
    rep = calibrate_stereo(d1, d2, (W, H))
    c = rep.calibration
    assert c.rms < 0.5 and abs(c.baseline - 0.12) < 0.0012
    assert abs(c.camera_matrix_1[0, 0] - rig.K1[0, 0]) < 0.01 * rig.K1[0, 0]
