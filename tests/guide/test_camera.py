"""Camera.from_calibration reads CalibrationCV's files and the calib.yml of bvs sim."""

from __future__ import annotations

import cv2
import pytest

from bvs.calib.calibfile import StereoCalibration, save_calibration
from bvs.errors import BVSError
from bvs.guide import Camera
from bvs.sim.camera import make_rig
from bvs.sim.writer import write_calibration


def test_from_calibrationcv_file(tmp_path):
    p = tmp_path / "stereo.yml"
    save_calibration(p, StereoCalibration.identity((640, 480), fx=500.0, baseline=0.09,
                                                   cx=320.5, cy=240.25))
    cam = Camera.from_calibration(p)
    assert (cam.focal_px, cam.cx, cam.cy) == (500.0, 320.5, 240.25)
    assert cam.baseline_m == pytest.approx(0.09)


@pytest.mark.parametrize("scale,raw", [(0.5, False), (1.0, False), (0.5, True)])
def test_from_sim_calib_yml(tmp_path, scale, raw):
    rig = make_rig(scale, raw=raw)
    p = tmp_path / "calib.yml"
    write_calibration(p, rig)
    cam = Camera.from_calibration(p)
    assert cam.focal_px == pytest.approx(rig.fx)
    assert cam.baseline_m == pytest.approx(rig.baseline)
    assert (cam.cx, cam.cy) == pytest.approx((rig.P1[0, 2], rig.P1[1, 2]))


def test_simple_keys_only(tmp_path):
    p = tmp_path / "simple.yml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    for k, v in (("fx", 400.0), ("cx", 255.5), ("cy", 191.5), ("baseline", 0.12)):
        fs.write(k, v)
    fs.release()
    assert Camera.from_calibration(p) == Camera(400.0, 0.12, 255.5, 191.5)


def test_errors_name_the_file_and_key(tmp_path):
    with pytest.raises(BVSError, match="nope.yml: calibration file not found"):
        Camera.from_calibration(tmp_path / "nope.yml")
    p = tmp_path / "partial.yml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("fx", 400.0)
    fs.release()
    with pytest.raises(BVSError, match="partial.yml: .*'cx'"):
        Camera.from_calibration(p)
    with pytest.raises(BVSError, match="must be positive"):
        Camera(0.0, 0.1, 1.0, 1.0)


def test_scaled_camera_keeps_depths():
    cam = Camera(800.0, 0.12, 513.5, 383.5)
    half = cam.scaled(0.5)
    assert (half.focal_px, half.cx, half.cy) == (400.0, 256.5, 191.5)
    assert half.depth(24.0) == cam.depth(48.0) == 2.0


def test_image_size_and_scaling_to_a_map_width(tmp_path):
    rig = make_rig(1.0)
    p = tmp_path / "calib.yml"
    write_calibration(p, rig)
    cam = Camera.from_calibration(p)
    assert cam.image_size == (1028, 768)
    assert cam.for_width(1028) is cam
    half = cam.for_width(514)
    assert half.image_size == (514, 384) and half.focal_px == pytest.approx(400.0)
    assert Camera(1.0, 1.0, 0.0, 0.0).for_width(10).focal_px == 1.0     # size unknown
