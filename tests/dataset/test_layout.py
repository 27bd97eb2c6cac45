"""bvs.dataset: layout round trips, Dataset listing, `bvs dataset check` and `import`."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs.cli.main import main
from bvs.dataset import Dataset, DatasetError, check, import_videos, layout, png_size, require
from tests.support.dataset import image as _img
from tests.support.dataset import label as _label
from tests.support.dataset import write_video as _video


def test_paths_follow_the_thesis_layout(tmp_path):
    r = tmp_path
    assert layout.left_path(r, "Alley", 30) == r / "img/Alley/frame_00030.png"
    assert layout.right_path(r, "Alley", 30) == r / "img/Alley/frame_00030R.png"
    assert layout.label_path(r, "Alley", 30) == r / "meta/section/Alley/frame_00030.png"
    assert layout.disparity_path(r, "Alley", 5) == r / "meta/disparities/Alley/frame_00005.npz"
    assert layout.gt_disparity_path(r, "A", 5) == r / "meta/gt_disparity/A/frame_00005.png"
    assert layout.videos_path(r) == r / "videos.txt" and layout.calib_path(r) == r / "calib.yml"


def test_write_frame_round_trip(tmp_path):
    left, right, lab = _img(), _img(seed=1), _label()
    d = np.linspace(0, 80, 48 * 64, dtype=np.float32).reshape(48, 64)
    d[0, :5] = -10
    layout.write_frame(tmp_path, "v", 7, left, right, label=lab, disparity=d, gt_disparity=d)
    ds = Dataset(tmp_path)
    assert np.array_equal(ds.left("v", 7), left) and np.array_equal(ds.right("v", 7), right)
    assert np.array_equal(ds.label("v", 7), lab)
    raw = cv2.imread(str(layout.label_path(tmp_path, "v", 7)), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint8 and set(np.unique(raw)) == {0, 255}
    assert np.array_equal(ds.disparity("v", 7), d)
    gt = ds.gt_disparity("v", 7)
    valid = d >= 1 / 512
    np.testing.assert_allclose(gt[valid], d[valid], atol=1 / 512 + 1e-6)
    assert (gt[~valid] == layout.INVALID).all()
    png = cv2.imread(str(layout.gt_disparity_path(tmp_path, "v", 7)), cv2.IMREAD_UNCHANGED)
    assert png.dtype == np.uint16 and png[5, 5] == round(256 * float(d[5, 5]))
    assert png_size(layout.left_path(tmp_path, "v", 7)) == (48, 64)


def test_npz_without_d1_key_uses_first_array(tmp_path):
    p = layout.disparity_path(tmp_path, "v", 1)
    p.parent.mkdir(parents=True)
    np.savez(p, disp=np.ones((4, 4)))
    assert layout.read_disparity(p).dtype == np.float32


def test_videos_from_list_or_folders(tmp_path):
    for v in ("b", "a", "c"):
        layout.write_frame(tmp_path, v, 30, _img(), _img(), label=_label())
    assert Dataset(tmp_path).videos == ["a", "b", "c"]
    (tmp_path / "videos.txt").write_text("# order of the thesis\nc\n\nb  # second\n")
    assert Dataset(tmp_path).videos == ["c", "b"]
    assert Dataset(tmp_path, ["a"]).videos == ["a"]
    (tmp_path / "img" / "a" / "frame_00031.png").write_bytes(b"")
    (tmp_path / "img" / "a" / "notes.txt").write_text("x")
    assert Dataset(tmp_path).frames("a") == [30, 31]
    assert Dataset(tmp_path).labelled("a") == [30]


def test_missing_folder_errors(tmp_path):
    with pytest.raises(DatasetError, match="not found"):
        Dataset(tmp_path / "nope")
    with pytest.raises(DatasetError, match="no img/ folder"):
        Dataset(tmp_path)


def _good(tmp_path):
    for v in ("walk", "run"):
        for f in (30, 35):
            layout.write_frame(tmp_path, v, f, _img(), _img(), label=_label(),
                               gt_disparity=np.ones((48, 64)))
        layout.write_frame(tmp_path, v, 36, _img(), _img())
    return tmp_path


def test_check_good_dataset(tmp_path):
    rep = check(_good(tmp_path))
    assert rep.ok, rep.problems
    assert [(v.name, v.frames, v.labels, v.gt_disparities) for v in rep.videos] == \
        [("run", 3, 2, 2), ("walk", 3, 2, 2)]
    text = rep.format()
    assert "no problems" in text and "2 videos, 6 frames, 4 labelled" in text


def test_check_finds_the_problems(tmp_path):
    root = _good(tmp_path)
    layout.right_path(root, "walk", 35).unlink()                           # missing right
    layout.write_label(layout.label_path(root, "walk", 30), np.ones((40, 64), bool))  # size
    grey = (_label() * 200).astype(np.uint8)
    cv2.imwrite(str(layout.label_path(root, "run", 30)), grey)             # non-binary
    layout.write_label(layout.label_path(root, "run", 50), _label())       # no left image
    layout.gt_disparity_path(root, "run", 35).unlink()
    rep = check(root)
    text = "\n".join(rep.problems)
    assert "frame_00035R.png: missing right image" in text
    assert "label is 64x40, image is 64x48" in text
    assert "run/frame_00030.png: label is not binary 0/255 (also has [200])" in text
    assert "label without left image frame_00050.png" in text
    assert "missing ground-truth" not in text                  # only required with --stereo gt
    text_gt = "\n".join(check(root, stereo="gt").problems)
    assert "run/frame_00035.png: missing ground-truth disparity" in text_gt
    assert "missing right image" not in text_gt                # gt needs no right images
    assert "missing precomputed" in "\n".join(check(root, stereo="precomputed").problems)
    with pytest.raises(DatasetError, match="not usable"):
        require(root, "gt")


def test_check_listed_video_without_folder(tmp_path):
    root = _good(tmp_path)
    layout.write_videos(root, ["walk", "ghost"])
    assert any("ghost: video folder missing" in p for p in check(root).problems)


def test_cli_check(tmp_path, capsys):
    root = _good(tmp_path)
    assert main(["dataset", "check", str(root)]) == 0
    assert "no problems" in capsys.readouterr().out
    layout.right_path(root, "walk", 30).unlink()
    assert main(["dataset", "check", str(root)]) == 1
    assert "missing right image" in capsys.readouterr().out
    assert main(["dataset", "check", str(tmp_path / "none")]) == 1


def test_import_videos(tmp_path, capsys):
    _video(tmp_path / "l.avi", 6, 0)
    _video(tmp_path / "r.avi", 5, 3)
    out = tmp_path / "ds"
    rc = main(["dataset", "import", str(tmp_path / "l.avi"), str(tmp_path / "r.avi"),
               "--out", str(out), "--name", "Walk", "--start", "10", "--grey"])
    assert rc == 0
    ds = Dataset(out)
    assert ds.videos == ["Walk"] and ds.frames("Walk") == [10, 11, 12, 13, 14]
    assert ds.right("Walk", 14).ndim == 2
    assert import_videos(tmp_path / "l.avi", tmp_path / "r.avi", out, "Two", max_frames=2,
                         progress=False) == 2
    with pytest.raises(DatasetError, match="cannot open"):
        import_videos(tmp_path / "x.avi", tmp_path / "r.avi", out, "X", progress=False)
