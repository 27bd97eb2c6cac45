"""One grammar and one value parser: a word means the same in a config file, in
``bvs stereo --set``, in ``bvs eval --set`` and as a module option."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bvs import ground
from bvs.cli.main import main
from bvs.config import Config
from bvs.errors import ConfigError
from bvs.eval import parse_settings
from bvs.modules.GroundDetector import GroundDetector
from bvs.modules.StereoELAS import StereoELAS
from bvs.stereo import registry
from bvs.testing.scenes import make_dataset

WORDS = ["on", "On", "yes", "YES", "1", "true", "off", "no", "0", "FALSE", "Off"]


@pytest.mark.parametrize("word", WORDS)
def test_boolean_words_mean_the_same_everywhere(word):
    in_config = Config.from_string(f"[elas]\nadd_corners = {word}\n").get(
        "elas", "add_corners", bool)
    in_stereo = registry.get("elas").parse([f"elas.add_corners={word}"])["add_corners"]
    in_eval = parse_settings([f"elas.add_corners={word}"], "elas")["stereo_params"][
        "add_corners"]
    in_module = StereoELAS("e", add_corners=word).params().add_corners
    assert in_config is in_stereo is in_eval is in_module


@pytest.mark.parametrize("text,value", [("0x20", 32), (" 64 ", 64), ("128", 128)])
def test_numbers_mean_the_same_everywhere(text, value):
    assert Config.from_string(f"[elas]\ndisp_max = {text}\n").get("elas", "disp_max",
                                                                   int) == value
    assert registry.get("elas").parse([f"elas.disp_max={text}"]) == {"disp_max": value}
    assert parse_settings([f"elas.disp_max={text}"], "elas") == {
        "stereo_params": {"disp_max": value}}
    assert StereoELAS("e", disp_max=text).params().disp_max == value


def test_ground_names_in_either_spelling_and_typed():
    s = parse_settings(["ground.blockSize=16", "GROUND.max_deviation_degrees=30",
                        "ground.minvalidfraction=0.25"], "gt")
    assert s == {"block_size": 16, "max_deviation_degrees": 30.0, "min_valid_fraction": 0.25}
    assert type(s["max_deviation_degrees"]) is float
    g = GroundDetector("g", blockSize="16", minValidFraction="0.25")
    assert (g.blockSize, g.minValidFraction) == (16, 0.25)


@pytest.mark.parametrize("item,msg", [
    ("elas.add_corners=maybe", "not a boolean"),
    ("elas.dispmax=3", "did you mean 'disp_max'"),
    ("ground.blocksise=3", "did you mean 'block_size'"),
    ("grund.block_size=3", "did you mean 'ground'"),
    ("sgbm.blockSize=3", "not elas"),
    ("ground.block_size=1", "minimum"),
    ("ground.min_valid_fraction=2", "maximum"),
    ("block_size=3", "SECTION.NAME=VALUE"),
    ("elas.disp_max=many", "cannot convert"),
])
def test_bad_settings_are_one_line_errors(item, msg):
    with pytest.raises(ConfigError, match=msg):
        parse_settings([item], "elas")


def test_matcher_sections_need_a_matcher():
    with pytest.raises(ConfigError, match="--stereo gt"):
        parse_settings(["elas.disp_max=64"], "gt")
    assert parse_settings(["sgbm.numDisparities=32"], "sgbm3way") == {
        "stereo_params": {"numDisparities": 32}}


@pytest.fixture(scope="module")
def pair_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("pair")
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (64, 120)).astype(np.uint8)
    cv2.imwrite(str(d / "l.png"), img)
    cv2.imwrite(str(d / "r.png"), img)
    return str(d / "l.png"), str(d / "r.png"), d


def test_a_bad_boolean_is_an_error_in_all_three(pair_files, tmp_path, capsys):
    lp, rp, d = pair_files
    with pytest.raises(ConfigError, match="not a boolean"):
        Config.from_string("[elas]\nadd_corners = maybe\n").get("elas", "add_corners", bool)
    assert main(["stereo", lp, rp, "--set", "elas.add_corners=maybe",
                 "-o", str(tmp_path / "d.npz")]) == 2
    assert "not a boolean" in capsys.readouterr().err
    ds = make_dataset(tmp_path / "ds")
    assert main(["eval", str(ds), "--stereo", "elas", "--set", "elas.add_corners=maybe",
                 "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert "not a boolean" in capsys.readouterr().err


def test_ground_parameters_are_declared_once():
    opts = {o.name: o for o in GroundDetector.declared_options()}
    for p in ground.PARAMETERS:
        assert opts[p.alias].default == p.default and opts[p.alias].type is p.type
    assert {p.name for p in ground.PARAMETERS} == {
        "block_size", "max_deviation", "max_deviation_degrees", "min_valid_fraction"}


def test_eval_says_when_elas_compiles_first(tmp_path, monkeypatch, caplog):
    import bvs.elas
    from bvs import eval as beval

    def fake_match(left, right, params=None, **overrides):
        d = np.full(left.shape, 5.0, np.float32)
        return d, d

    ds = make_dataset(tmp_path / "ds")
    monkeypatch.setattr(bvs.elas, "match", fake_match)
    caplog.set_level("INFO", logger="bvs")
    for cold in (True, False):
        caplog.clear()
        monkeypatch.setattr(bvs.elas, "compile_pending", lambda cold=cold: cold)
        beval.evaluate(ds, None, stereo="elas", videos=["walk"], progress=False)
        assert (bvs.elas.COMPILE_MESSAGE in caplog.text) is cold


def test_eval_warns_when_num_disparities_is_too_small(tmp_path, caplog):
    from bvs import eval as beval
    from bvs.dataset import layout

    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (96, 320)).astype(np.uint8)
    label = np.zeros(img.shape, np.uint8)
    label[60:] = 255
    layout.write_frame(tmp_path / "ds", "far", 1, img, np.roll(img, -40, axis=1),
                       label=label)
    layout.write_videos(tmp_path / "ds", ["far"])
    caplog.set_level("WARNING", logger="bvs")
    beval.evaluate(tmp_path / "ds", None, stereo="sgbm", progress=False,
                   stereo_params={"numDisparities": 16})
    assert "sgbm.numDisparities=48" in caplog.text and "video far frame 1" in caplog.text
    caplog.clear()
    beval.evaluate(tmp_path / "ds", None, stereo="sgbm", progress=False,
                   stereo_params={"numDisparities": 64})
    assert "numDisparities" not in caplog.text


def test_evaluate_takes_typed_values_only(tmp_path):
    from bvs import eval as beval

    ds = make_dataset(tmp_path / "ds")
    with pytest.raises(TypeError, match="block_size: expected an int, got '16'"):
        beval.evaluate(ds, None, stereo="gt", block_size="16", progress=False)
    with pytest.raises(TypeError, match="min_valid_fraction"):
        beval.evaluate(ds, None, stereo="gt", min_valid_fraction="0.5", progress=False)
    res = beval.evaluate(ds, None, stereo="gt", block_size=np.int64(16), progress=False)
    assert res["config"]["block_size"] == 16
