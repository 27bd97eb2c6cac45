"""`bvs dataset check` finds what `bvs eval` would stop on (bvs.dataset.check)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from bvs.cli.main import main
from bvs.dataset import DatasetError, check, layout, png_size, require
from tests.support.dataset import image as _img
from tests.support.dataset import label as _label


def _good(root):
    for f in (30, 35):
        layout.write_frame(root, "walk", f, _img(seed=f), _img(seed=f + 1), label=_label(),
                           disparity=np.ones((48, 64)), gt_disparity=np.ones((48, 64)))
    layout.write_frame(root, "walk", 36, _img(), _img())
    layout.write_videos(root, ["walk"])
    assert check(root).ok
    return root


def _truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


@pytest.mark.parametrize("which", ["left", "right"])
def test_truncated_image_of_a_labelled_frame(tmp_path, which):
    root = _good(tmp_path)
    path = (layout.left_path if which == "left" else layout.right_path)(root, "walk", 35)
    _truncate(path)                    # the PNG header is intact, the pixels are not
    assert png_size(path) == (48, 64)
    problems = check(root).problems
    assert problems == [f"{path}: unreadable {which} image (truncated or damaged)"]
    with pytest.raises(DatasetError, match="unreadable"):
        require(root, "elas")
    assert check(root, stereo="gt").ok == (which == "right")   # gt reads no right image


def test_unreadable_image_without_a_png_header(tmp_path):
    root = _good(tmp_path)
    empty = layout.right_path(root, "walk", 36)        # an unlabelled frame: header check
    empty.write_bytes(b"")
    garbage = layout.left_path(root, "walk", 30)
    garbage.write_bytes(b"GIF89a not really")
    text = "\n".join(check(root).problems)
    assert f"{empty}: unreadable image" in text
    assert f"{garbage}: unreadable image" in text


def test_truncated_label_and_ground_truth(tmp_path):
    root = _good(tmp_path)
    _truncate(layout.label_path(root, "walk", 30))
    _truncate(layout.gt_disparity_path(root, "walk", 35))
    text = "\n".join(check(root, stereo="gt").problems)
    assert "frame_00030.png: unreadable label" in text
    assert "frame_00035.png: unreadable ground-truth disparity" in text


def test_left_right_size_mismatch_names_both_files(tmp_path):
    root = _good(tmp_path)
    right = layout.right_path(root, "walk", 36)
    layout.write_image(right, _img(40, 64))
    problems = check(root).problems
    assert problems == [f"{right}: right image is 64x40 but left image frame_00036.png is "
                        "64x48"]
    assert check(root, stereo="precomputed").ok               # no right images needed


def test_broken_or_mis_sized_precomputed_disparity(tmp_path):
    root = _good(tmp_path)
    layout.disparity_path(root, "walk", 30).write_bytes(b"not an npz")
    layout.write_disparity(layout.disparity_path(root, "walk", 35), np.ones((24, 32)))
    text = "\n".join(check(root, stereo="precomputed").problems)
    assert "frame_00030.npz: unreadable precomputed disparity (video 'walk' frame 30)" in text
    assert "frame_00035.npz: precomputed disparity is 32x24, image is 64x48" in text
    assert check(root, stereo="gt").ok                       # gt does not read them


def test_video_list_not_utf8_is_a_clear_error(tmp_path, capsys):
    root = _good(tmp_path)
    layout.videos_path(root).write_bytes(b"walk\nStra\xdfe\n")       # Latin-1 'Straße'
    rep = check(root)
    assert not rep.ok
    assert rep.problems == [f"{layout.videos_path(root)}:2: not UTF-8 text (byte 0xdf); "
                            "save the video list as UTF-8"]
    assert main(["dataset", "check", str(root)]) == 1
    assert "not UTF-8" in capsys.readouterr().out
    rc = main(["eval", str(root), "--stereo", "gt", "--quiet", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "not UTF-8" in err and "Traceback" not in err


def test_utf8_video_list_with_bom_and_non_ascii_names(tmp_path):
    root = _good(tmp_path)
    layout.write_frame(root, "Straße", 30, _img(), _img(), label=_label())
    layout.videos_path(root).write_bytes("\ufeffwalk\nStraße\n".encode())
    rep = check(root)
    assert rep.ok, rep.problems
    assert [v.name for v in rep.videos] == ["walk", "Straße"]


def test_listed_video_name_must_be_a_plain_folder(tmp_path):
    root = _good(tmp_path)
    layout.videos_path(root).write_text("walk\n../walk\n")
    assert any("'../walk' must be a plain folder name" in p for p in check(root).problems)


def test_check_json(tmp_path, capsys):
    root = _good(tmp_path)
    assert main(["dataset", "check", str(root), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is True and data["problems"] == []
    assert data["videos"] == [{"name": "walk", "frames": 3, "labels": 2, "disparities": 2,
                               "gt_disparities": 2}]
    assert data["frames"] == 3 and data["labelled"] == 2
    cv2.imwrite(str(layout.label_path(root, "walk", 30)), np.full((48, 64), 7, np.uint8))
    assert main(["dataset", "check", str(root), "--json", "--stereo", "gt"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is False and "not binary" in data["problems"][0]


def test_asked_for_video_names(tmp_path):
    root = _good(tmp_path)
    assert check(root, videos=["../walk"]).problems == [
        "--video: video name '../walk' must be a plain folder name (no path separator)"]
    (problem,) = check(root, videos=["nope"]).problems
    assert problem.endswith("nope: video folder missing (asked for)")


def test_broken_video_list_is_reported_even_without_img_folder(tmp_path):
    layout.videos_path(tmp_path).write_bytes(b"caf\xe9\xff\n")
    problems = check(tmp_path).problems
    assert len(problems) == 2
    assert "no img/ folder" in problems[0] and "not UTF-8" in problems[1]


def test_check_text_counts_in_the_right_number(tmp_path, capsys):
    root = _good(tmp_path)
    assert main(["dataset", "check", str(root)]) == 0
    assert "1 video, 3 frames, 2 labelled" in capsys.readouterr().out
    cv2.imwrite(str(layout.label_path(root, "walk", 30)), np.full((48, 64), 7, np.uint8))
    assert main(["dataset", "check", str(root)]) == 1
    assert "1 problem:" in capsys.readouterr().out
