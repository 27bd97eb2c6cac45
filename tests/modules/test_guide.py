"""Guide standalone, and in a config: reader, GroundDetector, Guide and the three cues."""

from __future__ import annotations

import numpy as np
import pytest

import bvs
from bvs.calib.calibfile import StereoCalibration, save_calibration
from bvs.dataset import layout
from bvs.errors import BVSError
from bvs.guide import Advice, advise
from bvs.guide.audio import read_wav
from bvs.guide.haptic import decode_frame
from bvs.modules.Guide import Guide
from bvs.testing import feed, listen
from bvs.testing import guide_scenes as gs
from tests.guide.speech_support import require_speech

SHAPE, FOCAL = (192, 256), 200.0


def calib_file(path, shape=SHAPE, focal=FOCAL):
    h, w = shape
    save_calibration(path, StereoCalibration.identity((w, h), fx=focal, baseline=0.12))
    return path


def test_guide_standalone_matches_the_core(tmp_path):
    r = gs.render_scene(gs.left_obstacle(2.5, shape=SHAPE, focal=FOCAL, pitch_deg=25.0))
    g = Guide("guide", calibrationFile=str(calib_file(tmp_path / "c.yml")))
    g.setup()
    assert g.execute() == bvs.Status.NOINPUT
    src = feed(g, "inDisparity", r.disparity)
    feed(g, "inMask", r.accessible.astype(np.uint8) * 255)
    vis = listen(g, "out1")
    assert g.execute() == bvs.Status.OK
    a = g.outAdvice.value
    expected = advise(r.disparity, r.accessible, r.camera)
    assert isinstance(a, Advice)
    assert (a.free_distance_m, a.heading_deg, a.obstacles) == (
        expected.free_distance_m, expected.heading_deg, expected.obstacles)
    img = vis.receive()
    assert img.shape == SHAPE + (3,) and img.dtype == np.uint8
    src.send(r.disparity)                                 # the mask is kept from before
    assert g.execute() == bvs.Status.OK and g.outAdvice.value.frame == 1


def test_guide_draws_on_the_image(tmp_path):
    r = gs.render_scene(gs.flat(shape=SHAPE, focal=FOCAL, pitch_deg=25.0))
    g = Guide("guide", calibrationFile=str(calib_file(tmp_path / "c.yml")))
    feed(g, "inDisparity", r.disparity)
    feed(g, "inMask", r.accessible)
    feed(g, "inImage", np.full(SHAPE, 90, np.uint8))
    vis = listen(g, "out1")
    g.execute()
    img = vis.receive()
    assert tuple(img[-3, 2]) == (90, 90, 90)             # outside the corridor: the image
    assert img[-3, 128 + 20, 1] > 110                       # inside: tinted green


def test_guide_setup_errors_name_the_option_and_file(tmp_path):
    with pytest.raises(BVSError, match="calibrationFile is empty"):
        Guide("g").setup()
    with pytest.raises(BVSError, match="missing.yml: calibration file not found"):
        Guide("g", calibrationFile=str(tmp_path / "missing.yml")).setup()


def make_walk(root, n=12):
    """A walk up to a wall: 5.0 m ... 0.9 m, in the thesis layout, with gt disparities."""
    video = "wall"
    for i, dist in enumerate(np.linspace(5.0, 0.9, n)):
        r = gs.render_scene(gs.wall(float(dist), shape=SHAPE, focal=FOCAL, pitch_deg=38.0))
        img = (np.clip(r.disparity, 0, 60) * 4).astype(np.uint8)
        layout.write_frame(root, video, i, img, img, gt_disparity=r.disparity,
                           label=r.accessible)
    layout.write_videos(root, [video])
    calib_file(root / "calib.yml")
    return root


def test_config_chain_reader_ground_guide_speech_sonify_haptic(tmp_path):
    require_speech()
    data = make_walk(tmp_path / "walk")
    out = tmp_path / "out"
    conf = tmp_path / "guide.conf"
    conf.write_text(f"""
[bvs]
modules = reader(FlowerBoxReader)
modules += ground(GroundDetector.GroundDetector).in(reader.disparity)
modules += guide(Guide).inDisparity(reader.disparity).inMask(ground.outMask)
modules += speech(Speech).inAdvice(guide.outAdvice)
modules += sonify(Sonify).inAdvice(guide.outAdvice)
modules += belt(Haptic).inAdvice(guide.outAdvice)
logStatistics = off

[reader]
directory = "{data}"
disparitySource = gt
counterStart = 0
stepSize = 1

[GroundDetector]
blockSize = 16

[guide]
calibrationFile = "{data / 'calib.yml'}"

[speech]
wavFile = "{out / 'speech.wav'}"
minInterval = 0.2

[sonify]
wavFile = "{out / 'sonify.wav'}"

[belt]
pngDirectory = "{out / 'haptic'}"
""")
    lines, advices = [], []
    with bvs.BVS(config=conf, log=False) as system:
        for _ in range(12):
            system.step(1)
            advices.append(system.module("guide").outAdvice.value)
            lines.append(system.module("belt").outFrame.value)
        spoken = list(system.module("speech").spoken)
    frees = [a.free_distance_m for a in advices]
    assert frees[0] > 4.0 and advices[-1].blocked
    assert frees[-1] == pytest.approx(0.9, rel=0.15)
    assert [m for _, m in spoken][-1] == "stop"
    speech_audio, srate = read_wav(out / "speech.wav")
    assert len(speech_audio) >= round(12 / 15 * srate)   # the session, or longer when
    assert np.abs(speech_audio).max() > 0.05              # the last message runs on
    sound, rate = read_wav(out / "sonify.wav")
    assert sound.shape == (int(round(12 * rate / 15)), 2)
    last = decode_frame(lines[-1])
    assert last.stop and int(np.argmax(last.intensities)) == 0
    assert len(list((out / "haptic").glob("haptic_*.png"))) == 12


def test_guide_passes_the_frame_stamp_on(tmp_path):
    r = gs.render_scene(gs.flat(shape=SHAPE, focal=FOCAL, pitch_deg=25.0))
    g = Guide("guide", calibrationFile=str(calib_file(tmp_path / "c.yml")))
    src = feed(g, "inDisparity")
    mask = feed(g, "inMask")
    vis = listen(g, "out1")
    mask.send(r.accessible, stamp=1_000)
    src.send(r.disparity, stamp=123_456_789)
    g.execute()
    assert g.outAdvice.stamp == 123_456_789
    vis.receive()
    assert vis.stamp == 123_456_789


def test_guide_scales_the_camera_to_the_disparity_width(tmp_path):
    # calibration at twice the map size (StereoELAS scalingFactor = 0.5)
    r = gs.render_scene(gs.wall(2.5, shape=SHAPE, focal=FOCAL, pitch_deg=25.0))
    full = calib_file(tmp_path / "full.yml", (SHAPE[0] * 2, SHAPE[1] * 2), FOCAL * 2)
    g = Guide("guide", calibrationFile=str(full))
    feed(g, "inDisparity", r.disparity)
    feed(g, "inMask", r.accessible)
    g.execute()
    assert g.camera.focal_px == pytest.approx(FOCAL)
    assert g.outAdvice.value.free_distance_m == pytest.approx(2.5, rel=0.1)
    fixed = Guide("guide", calibrationFile=str(full), imageScale=1.0)
    feed(fixed, "inDisparity", r.disparity)
    feed(fixed, "inMask", r.accessible)
    fixed.execute()
    assert fixed.camera.focal_px == pytest.approx(2 * FOCAL)             # as told


def test_guide_pairs_the_mask_with_the_disparity_of_its_frame(tmp_path):
    # ground detector in another pool: each mask arrives a round after its disparity
    near = gs.render_scene(gs.wall(2.0, shape=SHAPE, focal=FOCAL, pitch_deg=25.0))
    far = gs.render_scene(gs.wall(5.0, shape=SHAPE, focal=FOCAL, pitch_deg=25.0))
    g = Guide("guide", calibrationFile=str(calib_file(tmp_path / "c.yml")), smoothing=False)
    disparity, mask = feed(g, "inDisparity"), feed(g, "inMask")
    disparity.send(near.disparity, stamp=1)
    assert g.execute() == bvs.Status.NOINPUT          # waits for frame 1's mask
    disparity.send(far.disparity, stamp=2)
    mask.send(near.accessible, stamp=1)
    assert g.execute() == bvs.Status.OK
    assert g.outAdvice.stamp == 1
    camera = g.camera
    expected = advise(near.disparity, near.accessible, camera)
    assert g.outAdvice.value.free_distance_m == pytest.approx(expected.free_distance_m)
    mask.send(far.accessible, stamp=2)
    assert g.execute() == bvs.Status.OK
    assert g.outAdvice.stamp == 2
    assert g.outAdvice.value.free_distance_m == pytest.approx(
        advise(far.disparity, far.accessible, camera).free_distance_m)
    assert g.unpaired == 0


def test_guide_draws_on_the_image_of_the_advised_frame(tmp_path):
    r = gs.render_scene(gs.flat(shape=SHAPE, focal=FOCAL, pitch_deg=25.0))
    g = Guide("guide", calibrationFile=str(calib_file(tmp_path / "c.yml")))
    disparity, mask, image = feed(g, "inDisparity"), feed(g, "inMask"), feed(g, "inImage")
    vis = listen(g, "out1")
    first = np.full(SHAPE + (3,), 40, np.uint8)
    second = np.full(SHAPE + (3,), 200, np.uint8)
    image.send(first, stamp=1)
    disparity.send(r.disparity, stamp=1)
    g.execute()
    image.send(second, stamp=2)
    disparity.send(r.disparity, stamp=2)
    mask.send(r.accessible, stamp=1)
    g.execute()
    drawn = vis.receive()
    assert vis.stamp == 1
    # most pixels keep the frame's grey level (the drawing covers only part)
    assert np.median(drawn) == 40
