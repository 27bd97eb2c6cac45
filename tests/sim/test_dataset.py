"""``bvs sim`` output: layout, calibration file, determinism, raw rectification."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from bvs.calib.calibfile import load_calibration, rectify_maps
from bvs.cli.main import main
from bvs.errors import BVSError
from bvs.sim import generate, make_rig, render_frame


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_cli_writes_the_thesis_layout(tmp_path, capsys):
    out = tmp_path / "ds"
    rc = main(["sim", str(out), "--videos", "corridor,Sidewalk 2", "--frames", "37",
               "--scale", "0.1", "--seed", "2", "--no-progress"])
    assert rc == 0
    assert (out / "videos.txt").read_text().split() == ["corridor", "sidewalk_2"]
    for v in ("corridor", "sidewalk_2"):
        left = sorted((out / "img" / v).glob("frame_?????.png"))
        right = sorted((out / "img" / v).glob("frame_?????R.png"))
        assert len(left) == len(right) == 37
        labels = sorted(p.name for p in (out / "meta" / "section" / v).iterdir())
        assert labels == ["frame_00030.png", "frame_00035.png"]
        gts = sorted((out / "meta" / "gt_disparity" / v).iterdir())
        assert len(gts) == 37
        img = cv2.imread(str(left[0]), cv2.IMREAD_UNCHANGED)
        assert img.dtype == np.uint8 and img.shape == (77, 103)
        lab = cv2.imread(str(out / "meta" / "section" / v / labels[0]), cv2.IMREAD_UNCHANGED)
        assert lab.shape == img.shape and set(np.unique(lab)) <= {0, 255}
        gt = cv2.imread(str(gts[30]), cv2.IMREAD_UNCHANGED)
        assert gt.dtype == np.uint16 and gt.shape == img.shape
        f = render_frame(v, 30, scale=0.1, seed=2)
        np.testing.assert_array_equal(gt, np.rint(f.disparity * 256).astype(np.uint16))
        assert np.array_equal(lab, f.label)
    assert "wrote 2 video(s)" in capsys.readouterr().out


def test_thesis_frame_counts():
    from bvs.sim import SCENES
    from bvs.sim.writer import frame_counts

    assert sum(s.thesis_frames for s in SCENES.values()) == 7789  # thesis figure 4.4
    assert frame_counts(["sign", "ridge"], "thesis") == {"sign": 137, "ridge": 193}
    assert frame_counts(["sign"], "12") == {"sign": 12}
    with pytest.raises(BVSError):
        frame_counts(["sign"], "many")


def test_calibration_file_serves_both_readers(tmp_path):
    generate(tmp_path, videos=["ridge"], frames=1, scale=0.5, progress=False)
    calib = load_calibration(tmp_path / "calib.yml")
    assert calib.image_size == (514, 384)
    assert calib.focal == pytest.approx(400.0) and calib.baseline == pytest.approx(0.12)
    np.testing.assert_allclose(calib.R1, np.eye(3))
    assert calib.P2[0, 3] == pytest.approx(-400 * 0.12)
    fs = cv2.FileStorage(str(tmp_path / "calib.yml"), cv2.FILE_STORAGE_READ)
    simple = {k: fs.getNode(k).real() for k in
              ("fx", "fy", "cx", "cy", "baseline", "image_width", "image_height")}
    fs.release()
    assert simple == {"fx": 400.0, "fy": 400.0, "cx": 256.5, "cy": 191.5, "baseline": 0.12,
                      "image_width": 514, "image_height": 384}
    assert (tmp_path / "calib.yml").read_text().count("---") == 1  # one YAML document
    mx, my, _, _ = rectify_maps(calib)
    xx, yy = np.meshgrid(np.arange(514), np.arange(384))
    assert np.abs(mx - xx).max() < 1e-3 and np.abs(my - yy).max() < 1e-3  # identity


def test_same_seed_gives_same_bytes(tmp_path):
    kw = dict(videos="street,pan", frames=31, scale=0.1, progress=False)
    generate(tmp_path / "a", seed=5, **kw)
    generate(tmp_path / "b", seed=5, **kw)
    generate(tmp_path / "c", seed=6, **kw)
    a, b, c = (_digest(tmp_path / x) for x in "abc")
    assert a == b
    assert len(a) == 2 * 31 * 3 + 2 * 1 + 2
    differ = [k for k in a if k.startswith("img/") and a[k] != c[k]]
    assert len(differ) > 100


def test_raw_render_rectified_with_its_calibration_matches_rectified_render(tmp_path):
    scale = 0.25
    generate(tmp_path, videos=["sidewalk"], frames=1, scale=scale, raw=True, progress=False)
    calib = load_calibration(tmp_path / "calib.yml")
    assert np.abs(calib.dist_coeffs_1).max() > 0.1 and not np.allclose(calib.R, np.eye(3))
    maps = rectify_maps(calib)
    f = render_frame("sidewalk", 33, scale=scale, raw=True, rectified=True, photometric=False)
    assert f.disparity.shape == f.left.shape
    w, h = calib.image_size
    errs, raw_errs = [], []
    for img, direct, (mx, my) in ((f.left, f.rect_left, maps[:2]),
                                  (f.right, f.rect_right, maps[2:])):
        rect = cv2.remap(img, mx, my, cv2.INTER_LINEAR).astype(np.float64)
        valid = (mx > 1) & (mx < w - 2) & (my > 1) & (my < h - 2)
        valid[:6], valid[-6:], valid[:, :6], valid[:, -6:] = False, False, False, False
        assert valid.mean() > 0.7
        errs.append(np.abs(rect - direct)[valid].mean())
        raw_errs.append(np.abs(img.astype(np.float64) - direct)[valid].mean())
    assert max(errs) < 2.5, errs          # measured about 1.6 at scale 0.25 (supersampled)
    assert min(raw_errs) > 2.5 * max(errs)  # without rectification it does not match
    # the written rectified P1/P2 are those of the rig
    rig = make_rig(scale, raw=True)
    np.testing.assert_allclose(calib.P1, rig.P1)
    np.testing.assert_allclose(calib.P2, rig.P2)


def test_unknown_video_is_a_user_error(tmp_path, capsys):
    assert main(["sim", str(tmp_path), "--videos", "moon", "--no-progress"]) == 2
    assert "unknown synthetic video 'moon'" in capsys.readouterr().err
    with pytest.raises(BVSError):
        generate(tmp_path, videos=["alley"], frames=0, progress=False)


def test_cli_list(capsys):
    assert main(["sim", "--no-progress"]) == 2
    capsys.readouterr()
    assert main(["sim", "--list"]) == 0
    out = capsys.readouterr().out
    # the 20 thesis videos, then the 5 guidance walks (issue 12)
    assert out.count("\n") == 25 and "sidewalk_leveled" in out and "Flower-box" in out


def test_cli_in_a_fresh_process_gives_the_same_bytes_as_the_api(tmp_path):
    import subprocess
    import sys

    args = ["--videos", "bicycle", "--frames", "31", "--scale", "0.1", "--seed", "9"]
    subprocess.run([sys.executable, "-m", "bvs.cli.main", "sim", str(tmp_path / "cli"), *args,
                    "--no-progress"], check=True, capture_output=True)
    generate(tmp_path / "api", videos="bicycle", frames=31, scale=0.1, seed=9, progress=False)
    assert _digest(tmp_path / "cli") == _digest(tmp_path / "api")


def test_rerun_with_fewer_frames_leaves_no_stale_files(tmp_path):
    generate(tmp_path, videos="sign", frames=41, scale=0.1, progress=False)
    (tmp_path / "img" / "sign" / "notes.txt").write_text("kept")
    generate(tmp_path, videos="sign", frames=32, scale=0.1, progress=False)
    assert len(list((tmp_path / "img" / "sign").glob("frame_*.png"))) == 64
    assert [p.name for p in (tmp_path / "meta" / "section" / "sign").iterdir()] == [
        "frame_00030.png"]
    assert len(list((tmp_path / "meta" / "gt_disparity" / "sign").iterdir())) == 32
    assert (tmp_path / "img" / "sign" / "notes.txt").read_text() == "kept"


def test_cli_supersample_option(tmp_path, capsys):
    args = ["--videos", "sign", "--frames", "2", "--scale", "0.1", "--no-progress"]
    assert main(["sim", str(tmp_path / "one"), *args, "--supersample", "1"]) == 0
    generate(tmp_path / "api1", videos="sign", frames=2, scale=0.1, supersample=1,
             progress=False)
    generate(tmp_path / "api2", videos="sign", frames=2, scale=0.1, progress=False)
    one, api1, api2 = (_digest(tmp_path / x) for x in ("one", "api1", "api2"))
    assert one == api1
    img = [k for k in one if k.startswith("img/")]
    assert img and all(one[k] != api2[k] for k in img)  # the default anti-aliases
    gt = [k for k in one if k.startswith("meta/")]
    assert gt and all(one[k] == api2[k] for k in gt)  # ground truth is the same
    capsys.readouterr()
    assert _exit_code(["sim", str(tmp_path / "bad"), *args, "--supersample", "0"]) == 2
    assert "--supersample" in capsys.readouterr().err


def _exit_code(argv):
    """The exit status, whether main returns it or argparse exits with it (a type check)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code
