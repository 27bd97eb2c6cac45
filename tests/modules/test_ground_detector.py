"""GroundDetector and FlowerBoxReader: standalone and through a BVS config."""

from __future__ import annotations

import numpy as np
import pytest

import bvs
from bvs import ground
from bvs.dataset import Dataset
from bvs.modules.FlowerBoxReader import FlowerBoxReader
from bvs.modules.GroundDetector import GroundDetector
from bvs.testing import feed, listen
from bvs.testing.scenes import add_box, ground_plane, make_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("mod") / "ds")


def test_ground_detector_standalone_matches_the_core():
    d = add_box(ground_plane(pitch=0.45), 192, 320, 150, 290)
    g = GroundDetector("ground", blockSize=32, minValidFraction=0.5)
    assert g.execute() == bvs.Status.NOINPUT
    src = feed(g, "in", d)
    vis = listen(g, "out1")
    for name in ("outMask", "outScore", "outAngles"):  # only connected outputs are built
        listen(g, name)
    assert g.execute() == bvs.Status.OK
    mask = g.outMask.value
    assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255}
    assert np.array_equal(mask > 0, ground.accessible_section(d))
    score = g.outScore.value
    assert score.dtype == np.float32 and score.shape == d.shape
    np.testing.assert_array_equal(score, ground.critical_threshold(d).astype(np.float32))
    assert g.outAngles.value.shape == (12, 16)
    out = vis.receive()
    assert out.dtype == np.uint8 and out.shape == d.shape + (3,)
    assert g.execute() == bvs.Status.NOINPUT            # nothing new
    src.send(d)
    assert g.execute() == bvs.Status.OK


def test_ground_detector_threshold_options():
    d = ground_plane(pitch=0.4, roll=0.3)               # deviation 0.3 rad
    for opts, accessible in (({}, True), ({"maxDeviation": 0.2}, False),
                             ({"maxDeviationDegrees": 10.0}, False),
                             ({"maxDeviation": 0.2, "maxDeviationDegrees": 20.0}, True)):
        g = GroundDetector("g", **opts)
        feed(g, "in", d)
        listen(g, "outMask")
        g.execute()
        assert bool(g.outMask.value[-1].any()) is accessible, opts


def test_ground_detector_overlay_uses_the_image():
    d = ground_plane(pitch=0.45)
    g = GroundDetector("g")
    feed(g, "in").send(d, stamp=7)
    feed(g, "inImage").send(np.full(d.shape, 50, np.uint8), stamp=7)   # the same frame
    vis = listen(g, "out1")
    g.execute()
    out = vis.receive()
    assert out[-5, 5, 1] > 50 and out[-5, 5, 0] < 50   # green tint over the grey image
    image = np.full(d.shape, 50, np.uint8)
    r = ground.detect(d, g.blockSize, g.threshold, g.minValidFraction)
    np.testing.assert_array_equal(out, ground.render(r, d, image))
    assert g.unmatched == 0


# -- the overlay image is the disparity's frame, matched by capture stamp (issue 14) ------

def _grey(d, level):
    return np.full(d.shape, level, np.uint8)


@pytest.mark.parametrize("method", ["thesis", "vdisparity", "refined"])
def test_an_image_of_another_stamp_is_never_drawn(method):
    d = ground_plane(pitch=0.45)
    g = GroundDetector("g", method=method)
    g.setup()
    feed(g, "in").send(d, stamp=1)
    feed(g, "inImage").send(_grey(d, 50), stamp=2)           # a later frame's image
    vis, mask = listen(g, "out1"), listen(g, "outMask")
    assert g.execute() == bvs.Status.OK
    out = vis.receive()
    assert not (out == 50).all(axis=2).any()                  # no pixel of the grey image
    assert not (out == (27, 142, 27)).all(axis=2).any()       # nor of it tinted green
    no_image = GroundDetector("g2", method=method)
    no_image.setup()
    feed(no_image, "in").send(d, stamp=1)
    ref = listen(no_image, "out1")
    no_image.execute()
    np.testing.assert_array_equal(out, ref.receive())        # the coloured disparity
    assert g.unmatched == 1
    # every output carries the disparity's stamp, not the newer image's
    assert g.out1.stamp == g.outMask.stamp == 1 and mask.receive() is not None


def test_an_image_that_arrives_rounds_early_waits_for_its_disparity():
    """The threaded layout: images lead their disparities; each disparity is drawn on
    its own frame's image, also when a frame's image never came."""
    d = ground_plane(pitch=0.45)
    g = GroundDetector("g")
    disp, img = feed(g, "in"), feed(g, "inImage")
    vis = listen(g, "out1")
    r = ground.detect(d, g.blockSize, g.threshold, g.minValidFraction)

    def drawn_on(level):
        want = ground.render(r, d, None if level is None else _grey(d, level))
        return np.array_equal(vis.receive(), want)

    img.send(_grey(d, 10), stamp=100)
    assert g.execute() == bvs.Status.NOINPUT                  # no disparity yet
    img.send(_grey(d, 20), stamp=200)
    disp.send(d, stamp=100)
    g.execute()
    assert drawn_on(10) and g.out1.stamp == 100
    disp.send(d, stamp=200)                                   # no new image this round
    g.execute()
    assert drawn_on(20) and g.out1.stamp == 200
    img.send(_grey(d, 40), stamp=400)
    disp.send(d, stamp=300)                                   # its image was never sent
    g.execute()
    assert drawn_on(None) and g.unmatched == 1               # the coloured disparity
    disp.send(d, stamp=400)
    g.execute()
    assert drawn_on(40) and g.out1.stamp == 400


def test_flower_box_reader_standalone(dataset):
    r = FlowerBoxReader("reader", directory=str(dataset), disparitySource="gt")
    r.setup()
    disp = listen(r, "disparity")
    lab = listen(r, "section")
    seen = []
    while (status := r.execute()) == bvs.Status.OK:
        seen.append((r.videoSequence.value, r.imgCounter.value))
        assert disp.receive().dtype == np.float32
        assert set(np.unique(lab.receive())) <= {0, 255}
    assert status == bvs.Status.SHUTDOWN
    assert seen == [("walk", 30), ("walk", 35), ("walk", 40),
                    ("alley", 30), ("alley", 35), ("alley", 40)]
    assert r.imgL.version == 0 and r.imgR.version == 0   # not connected: never loaded


def test_flower_box_reader_options(dataset):
    r = FlowerBoxReader("reader", directory=str(dataset), videoList=["alley"],
                        counterStart=35, stepSize=6)
    r.setup()
    left = listen(r, "imgL")
    got = []
    while r.execute() == bvs.Status.OK:
        got.append(r.imgCounter.value)
        assert left.receive().shape == (192, 256)
    assert got == [35, 41]                                # 41 is the unlabelled frame
    with pytest.raises(bvs.ConfigError, match="directory"):
        FlowerBoxReader("r").setup()


def test_config_reader_to_ground_detector_gives_the_core_masks(dataset, tmp_path):
    conf = tmp_path / "ground.conf"
    conf.write_text(f"""
[bvs]
modules = reader(FlowerBoxReader)
modules += ground(GroundDetector.GroundDetector).in(reader.disparity).inImage(reader.imgL)

[reader]
directory = "{dataset}"
disparitySource = gt

[GroundDetector]
blockSize = 32
maxDeviationDegrees = 22.5
""")
    ds = Dataset(dataset)
    frames = []
    with bvs.BVS(config=conf, log=False) as system:
        reader, det = system.module("reader"), system.module("ground")
        listen(det, "outMask")                              # built only when read
        for _ in range(6):
            system.step(1)
            video, frame = reader.videoSequence.value, reader.imgCounter.value
            expected = ground.accessible_section(ds.gt_disparity(video, frame), np.pi / 8, 32)
            assert np.array_equal(det.outMask.value > 0, expected), (video, frame)
            frames.append((video, frame))
        system.run(rounds=5)                                # reader asks for SHUTDOWN
        assert system.stopped
    assert len(set(frames)) == 6


def test_ground_detector_options_come_from_the_one_declaration():
    opts = {o.name: o for o in GroundDetector.declared_options()}
    assert {p.alias for p in ground.PARAMETERS} <= set(opts)
    for p in ground.PARAMETERS:
        assert (opts[p.alias].type, opts[p.alias].default, opts[p.alias].doc) == (
            p.type, p.default, p.doc)
    assert GroundDetector("g", maxDeviationDegrees="30").threshold == pytest.approx(
        np.pi / 6)
