"""``bvs stereo``: outputs, time line, one-line errors with exit code 2, the one ELAS
default, the PNG colour map and bar, the search-range warning and the compile line."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs import elas
from bvs.cli.main import main
from bvs.stereo.colour import BAR_HEIGHT, colour_map, valid_range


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
    assert main(["stereo", lp, rp, "--preset", "robotics", "--set", "elas.disp_max=32",
                 "-o", str(out)]) == 0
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
    assert main(["stereo", lp, rp, "--preset", "middlebury", "--set", "elas.disp_max=32",
                 "-o", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img.shape == (96 + BAR_HEIGHT, 160, 3)     # the map, then the colour bar


@pytest.mark.parametrize("method", ["sgbm", "bm"])
def test_opencv_methods(pair, tmp_path, method):
    lp, rp, left, _ = pair
    out = tmp_path / "d.npz"
    assert main(["stereo", lp, rp, "--method", method, "--set", "sgbm.numDisparities=32",
                 "--set", "sgbm.blockSize=9", "-o", str(out)]) == 0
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
        (["stereo", lp, rp, "--set", "elas.dispmax=3", "-o", out], "unknown ELAS parameter"),
        (["stereo", lp, rp, "--set", "elas.disp_max", "-o", out], "SECTION.NAME=VALUE"),
        (["stereo", lp, rp, "--set", "disp_max=3", "-o", out], "SECTION.NAME=VALUE"),
        (["stereo", lp, rp, "--set", "elsa.disp_max=3", "-o", out], "did you mean 'elas'"),
        (["stereo", lp, rp, "--set", "sgbm.blockSize=9", "-o", out], "not elas"),
        (["stereo", lp, rp, "--set", "elas.add_corners=maybe", "-o", out], "not a boolean"),
        (["stereo", lp, rp, "--method", "bm", "--preset", "thesis", "-o", out], "no presets"),
        (["stereo", lp, rp, "-o", str(tmp_path / "d.txt")], ".npz or .png"),
        (["stereo", lp, rp, "-o", str(tmp_path / "no" / "d.npz")], "does not exist"),
    ]
    for argv, msg in cases:
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert msg in err and "\n" not in err, (argv, err)


def test_default_preset_is_the_thesis_one_and_the_time_is_the_matching_time(pair, tmp_path,
                                                                           capsys):
    lp, rp, left, right = pair
    out = tmp_path / "d.npz"
    assert main(["stereo", lp, rp, "--set", "elas.disp_max=32", "-o", str(out)]) == 0
    with np.load(out) as z:
        np.testing.assert_array_equal(z["D1"], elas.match(left, right, "thesis",
                                                          disp_max=32)[0])
    line = capsys.readouterr().out
    assert "elas (thesis)" in line and "matching time" in line


def test_set_uses_the_config_words(pair, tmp_path):
    lp, rp, left, right = pair
    out = tmp_path / "d.npz"
    assert main(["stereo", lp, rp, "--set", "ELAS.Disp_Max = 0x20", "--set",
                 "elas.subsampling=On", "-o", str(out)]) == 0
    with np.load(out) as z:
        np.testing.assert_array_equal(
            z["D1"], elas.match(left, right, "thesis", disp_max=32, subsampling=True)[0])


@pytest.mark.parametrize("method,opts", [
    ("elas", ["--set", "elas.disp_max=32"]),
    ("sgbm", ["--set", "sgbm.numDisparities=32"]),
    ("bm", ["--set", "sgbm.numDisparities=32", "--set", "sgbm.blockSize=9"]),
])
def test_png_maps_the_valid_range_with_a_colour_bar(pair, tmp_path, method, opts):
    lp, rp, _, _ = pair
    npz, png = tmp_path / "d.npz", tmp_path / "d.png"
    assert main(["stereo", lp, rp, "--method", method, *opts, "-o", str(npz)]) == 0
    assert main(["stereo", lp, rp, "--method", method, *opts, "-o", str(png)]) == 0
    with np.load(npz) as z:
        d1 = z["D1"]
    img = cv2.imread(str(png))
    lo, hi = valid_range(d1)
    assert lo < hi
    np.testing.assert_array_equal(img[:96], colour_map(d1, lo, hi))   # same for every method
    bar = img[96 + 2:96 + 14]
    assert bar[:, 0].mean(axis=0)[0] > 100 and bar[:, 0].mean(axis=0)[2] < 50      # blue end
    assert bar[:, -1].mean(axis=0)[2] > 100 and bar[:, -1].mean(axis=0)[0] < 50    # red end


def test_png_range_option(pair, tmp_path, capsys):
    lp, rp, _, _ = pair
    npz, png = tmp_path / "d.npz", tmp_path / "d.png"
    assert main(["stereo", lp, rp, "--set", "elas.disp_max=32", "-o", str(npz)]) == 0
    assert main(["stereo", lp, rp, "--set", "elas.disp_max=32", "--range", "0,64",
                 "-o", str(png)]) == 0
    assert "colours 0.0..64.0 px" in capsys.readouterr().out
    with np.load(npz) as z:
        d1 = z["D1"]
    np.testing.assert_array_equal(cv2.imread(str(png))[:96], colour_map(d1, 0, 64))
    for bad in ("5", "9,3", "a,b"):
        with pytest.raises(SystemExit):
            main(["stereo", lp, rp, "--range", bad, "-o", str(png)])


@pytest.fixture
def wide_pair(tmp_path):
    rng = np.random.default_rng(1)
    right = rng.integers(0, 256, (120, 300)).astype(np.uint8)
    left = np.ascontiguousarray(np.roll(right, 40, axis=1)[:, 40:])   # disparity 40
    right = np.ascontiguousarray(right[:, 40:])
    lp, rp = tmp_path / "wl.png", tmp_path / "wr.png"
    cv2.imwrite(str(lp), left)
    cv2.imwrite(str(rp), right)
    return str(lp), str(rp)


def test_warns_when_num_disparities_is_too_small(wide_pair, tmp_path, capsys):
    lp, rp = wide_pair
    out = str(tmp_path / "d.npz")
    assert main(["stereo", lp, rp, "--method", "sgbm", "--set", "sgbm.numDisparities=16",
                 "-o", out]) == 0
    err = capsys.readouterr().err
    assert "numDisparities=16" in err and "sgbm.numDisparities=48" in err
    assert main(["stereo", lp, rp, "--method", "sgbm3way", "--set",
                 "sgbm.numDisparities=64", "-o", out]) == 0
    assert "numDisparities" not in capsys.readouterr().err
    assert main(["stereo", lp, rp, "-o", out]) == 0               # elas: no such check
    assert "numDisparities" not in capsys.readouterr().err


@pytest.mark.parametrize("cold", [True, False])
def test_compile_line_only_when_the_cache_is_cold(pair, tmp_path, capsys, monkeypatch, cold):
    lp, rp, _, _ = pair
    monkeypatch.setattr(elas, "compile_pending", lambda: cold)
    assert main(["stereo", lp, rp, "--set", "elas.disp_max=32", "-o",
                 str(tmp_path / "d.npz")]) == 0
    cap = capsys.readouterr()
    assert (elas.COMPILE_MESSAGE in cap.err) is cold
    assert ("one-time compile" in cap.out) is cold
