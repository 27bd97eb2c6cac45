"""`bvs dataset import`: name, start and overwrite checks (bvs.dataset.importer)."""

from __future__ import annotations

import numpy as np
import pytest

from bvs.cli.main import main
from bvs.dataset import Dataset, DatasetError, import_videos, layout
from tests.support.dataset import write_video as _video


@pytest.fixture
def videos(tmp_path):
    return _video(tmp_path / "l.avi", 4), _video(tmp_path / "r.avi", 4, 3)


@pytest.mark.parametrize("name", ["", "  ", ".", "..", "a/b", "../up", "/abs", "a\\b",
                                  "tab\there"])
def test_name_must_be_a_plain_folder_name(videos, tmp_path, name, capsys):
    out = tmp_path / "ds"
    with pytest.raises(DatasetError, match="--name: video name"):
        import_videos(*videos, out, name, progress=False)
    rc = main(["dataset", "import", *map(str, videos), "--out", str(out), "--name", name])
    err = capsys.readouterr().err
    assert rc == 2 and "--name: video name" in err and "Traceback" not in err
    assert not (out / "img").exists() and not (tmp_path / "up").exists()


def test_negative_start_and_max_frames_are_refused(videos, tmp_path, capsys):
    out = tmp_path / "ds"
    with pytest.raises(DatasetError, match="--start must be an integer >= 0, got -1"):
        import_videos(*videos, out, "walk", start=-1, progress=False)
    with pytest.raises(DatasetError, match="--max-frames must be an integer >= 1, got 0"):
        import_videos(*videos, out, "walk", max_frames=0, progress=False)
    rc = main(["dataset", "import", *map(str, videos), "--out", str(out), "--name", "walk",
               "--start", "-5"])
    assert rc == 2 and "--start must be" in capsys.readouterr().err
    assert not (out / "img").exists()


def test_existing_video_is_kept_unless_force(videos, tmp_path, capsys):
    out = tmp_path / "ds"
    assert import_videos(*videos, out, "walk", start=10, progress=False) == 4
    layout.write_label(layout.label_path(out, "walk", 10), np.ones((48, 64), bool))
    before = layout.left_path(out, "walk", 10).read_bytes()
    with pytest.raises(DatasetError, match="video 'walk' already exists .*--force"):
        import_videos(*videos, out, "walk", progress=False)
    rc = main(["dataset", "import", *map(str, videos), "--out", str(out), "--name", "walk"])
    assert rc == 2 and "already exists" in capsys.readouterr().err
    assert layout.left_path(out, "walk", 10).read_bytes() == before
    assert Dataset(out).frames("walk") == [10, 11, 12, 13]
    # --force replaces the images (no stale frames of the old import) and keeps labels
    rc = main(["dataset", "import", *map(str, videos), "--out", str(out), "--name", "walk",
               "--max-frames", "2", "--force"])
    assert rc == 0
    assert Dataset(out).frames("walk") == [0, 1]
    assert layout.label_path(out, "walk", 10).is_file()
    # another name in the same dataset is no conflict
    assert import_videos(*videos, out, "run", progress=False) == 4
