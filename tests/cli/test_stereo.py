"""``bvs stereo``: outputs, time line and one-line errors with exit code 2."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs import elas
from bvs.cli.main import main


@pytest.fixture
def pair(tmp_path):
    rng = np.random.default_rng(0)
    right = rng.integers(0, 256, (96, 166)).astype(np.uint8)
    left = np.ascontiguousarray(np.roll(right, 6, axis=1)[:, 6:])
    right = np.ascontiguousarray(right[:, 6:])
    lp, rp = tmp_path / "l.png", tmp_path / "r.png"
    cv2.imwrite(str(lp), left)
    cv2.imwrite(str(rp), right)
    return str(lp), str(rp), left, right


def test_elas_npz(pair, tmp_path, capsys):
    lp, rp, left, right = pair
    out = tmp_path / "d.npz"
    assert main(["stereo", lp, rp, "--set", "disp_max=32", "-o", str(out)]) == 0
    with np.load(out) as z:
        d1, d2 = z["D1"], z["D2"]
    assert d1.dtype == d2.dtype == np.float32 and d1.shape == left.shape
    e1, e2 = elas.match(left, right, "robotics", disp_max=32)
    np.testing.assert_array_equal(d1, e1)
    np.testing.assert_array_equal(d2, e2)
    line = capsys.readouterr().out
    assert "elas (robotics)" in line and " ms" in line


def test_preset_and_png(pair, tmp_path):
    lp, rp, _, _ = pair
    out = tmp_path / "d.png"
    assert main(["stereo", lp, rp, "--preset", "middlebury", "--set", "disp_max=32",
                 "-o", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img.shape == (96, 160, 3)


@pytest.mark.parametrize("method", ["sgbm", "bm"])
def test_opencv_methods(pair, tmp_path, method):
    lp, rp, left, _ = pair
    out = tmp_path / "d.npz"
    assert main(["stereo", lp, rp, "--method", method, "--set", "numDisparities=32",
                 "--set", "blockSize=9", "-o", str(out)]) == 0
    with np.load(out) as z:
        d1 = z["D1"]
        assert z["D2"].shape == d1.shape == left.shape
    valid = d1 >= 0
    assert valid.mean() > 0.3 and np.median(d1[valid]) == pytest.approx(6, abs=0.5)


def test_errors_are_one_line_with_code_2(pair, tmp_path, capsys):
    lp, rp, _, _ = pair
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((50, 60), np.uint8))
    tiny = tmp_path / "tiny.png"
    cv2.imwrite(str(tiny), np.zeros((4, 4), np.uint8))
    junk = tmp_path / "junk.png"
    junk.write_text("not an image")
    out = str(tmp_path / "d.npz")
    cases = [
        (["stereo", str(tmp_path / "missing.png"), rp, "-o", out], "does not exist"),
        (["stereo", lp, str(junk), "-o", out], "cannot be read"),
        (["stereo", lp, str(small), "-o", out], "equal sizes"),
        (["stereo", str(tiny), str(tiny), "-o", out], "at least"),
        (["stereo", lp, rp, "--set", "dispmax=3", "-o", out], "unknown ELAS parameter"),
        (["stereo", lp, rp, "--set", "disp_max", "-o", out], "PARAM=VALUE"),
        (["stereo", lp, rp, "-o", str(tmp_path / "d.txt")], ".npz or .png"),
        (["stereo", lp, rp, "-o", str(tmp_path / "no" / "d.npz")], "does not exist"),
    ]
    for argv, msg in cases:
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert msg in err and "\n" not in err, (argv, err)
