"""``bvs bag info`` and ``bvs bag recover``."""

from __future__ import annotations

import json

import numpy as np

from bvs.cli.main import main
from bvs.record import Bag, BagWriter


def _file(tmp_path, finish=True):
    path = tmp_path / "walk.mcap"
    w = BagWriter(path, compression="zstd", chunk_bytes=400)
    for i in range(6):
        w.write("cam/outL", np.full((4, 4), i, np.uint8), log_time=2_000_000_000 + i * 10**8)
        w.write("elas/outL", np.full((4, 4), i, np.float32), log_time=2_000_000_000 + i * 10**8)
    if finish:
        w.close()
    else:
        w.flush()          # as if killed now: whole chunks, no summary
    return path


def test_info_json(tmp_path, capsys):
    assert main(["bag", "info", str(_file(tmp_path)), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["messages"] == 12 and s["compression"] == ["zstd"]
    assert [(c["topic"], c["type"], c["messages"]) for c in s["channels"]] == [
        ("cam/outL", "foxglove.RawImage", 6), ("elas/outL", "bvs.NDArray", 6)]
    assert s["duration_s"] == 0.5 and s["start_ns"] == 2_000_000_000
    assert s["files"][0]["complete"] and s["size"] == (tmp_path / "walk.mcap").stat().st_size


def test_info_text(tmp_path, capsys):
    assert main(["bag", "info", str(_file(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "duration:    0.500 s" in out and "cam/outL" in out and "zstd" in out
    assert "complete" in out


def test_recover_a_file_without_summary(tmp_path, capsys):
    path = _file(tmp_path, finish=False)
    assert main(["bag", "info", str(path)]) == 0
    assert "no summary" in capsys.readouterr().out
    assert main(["bag", "recover", str(path)]) == 0
    assert "recovered 12 messages on 2 channels" in capsys.readouterr().out
    fixed = Bag(tmp_path / "walk.recovered.mcap")
    assert fixed.info[0].complete and len(fixed) == 12
    assert [r.value.flat[0] for r in fixed][::2] == list(range(6))


def test_missing_file_is_one_line(tmp_path, capsys):
    assert main(["bag", "info", str(tmp_path / "nope.mcap")]) != 0
    err = capsys.readouterr().err
    assert "no such recording" in err and "Traceback" not in err
