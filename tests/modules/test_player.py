"""Player: replays Recorder files and foreign (Foxglove, ROS 2) recordings with their
stamps; seek/skip/back/rewind re-emit exactly; a replay is bit-identical to the live run."""

from __future__ import annotations

import json
import textwrap

import cv2
import numpy as np
import pytest
from mcap.writer import Writer

import bvs
from bvs.errors import ModuleConfigError
from bvs.modules.Player import Player
from bvs.record import Bag, BagWriter
from bvs.record.player import Pacer
from bvs.testing import listen

T0 = 1_700_000_000_000_000_000

CAM = '''
    import numpy as np
    import bvs

    class Cam(bvs.Module):
        """A seeded random-dot stereo pair per round, stamped 15 fps from T0."""
        outL = bvs.Output(np.ndarray)
        outR = bvs.Output(np.ndarray)

        def execute(self):
            r = self.info.round
            left = np.random.default_rng(r).integers(0, 256, (96, 128), dtype=np.uint8)
            stamp = 1_700_000_000_000_000_000 + r * 66_666_667
            self.outL.send(left, stamp=stamp)
            self.outR.send(np.roll(left, -4 - r % 3, axis=1), stamp=stamp)
'''


def _system(tmp_path, body):
    mods = tmp_path / "mods"
    mods.mkdir(exist_ok=True)
    (mods / "Cam.py").write_text(textwrap.dedent(CAM), encoding="utf-8")
    conf = tmp_path / "sys.conf"
    conf.write_text(f"[bvs]\nmodulePath = {mods}\n" + textwrap.dedent(body), encoding="utf-8")
    return bvs.BVS(config=conf, log=False)


PIPE = """
    modules += sv(StereoCV).inL({src}L).inR({src}R)
    modules += ground(GroundDetector).in(sv.outL)
    modules += rec(Recorder).in1(sv.outL).in2(ground.outMask){extra}
    [sv]
    numDisparities = 16
    [rec]
    file = {file}
    numNodes = {n}
"""


def test_replay_is_bit_identical_to_the_live_run(tmp_path):
    live, replay = tmp_path / "live.mcap", tmp_path / "replay.mcap"
    with _system(tmp_path, "modules = cam(Cam)\n" + PIPE.format(
            src="cam.out", extra=".in3(cam.outL).in4(cam.outR)", file=live, n=4)) as s:
        s.step(6)
    body = ("modules = player(Player)\n" + PIPE.format(src="player.out", extra="", file=replay,
                                                       n=2)
            + f"[player]\nfile = {live}\nchannels = cam/outL, cam/outR\n")
    with _system(tmp_path, body.replace("inL(player.outL).inR(player.outR)",
                                        "inL(player.out1).inR(player.out2)")) as s:
        assert s.step(6) == 6
    a, b = Bag(live), Bag(replay)
    assert a.topics() == ["sv/outL", "ground/outMask", "cam/outL", "cam/outR"]
    want = [r for r in a if r.topic in ("sv/outL", "ground/outMask")]
    got = list(b)
    assert len(got) == len(want) == 12
    for x, y in zip(want, got):
        assert x.topic == y.topic and x.log_time == y.log_time     # stamps restored, passed on
        assert x.value.dtype == y.value.dtype and x.value.tobytes() == y.value.tobytes()
    assert len({r.value.tobytes() for r in got if r.topic == "sv/outL"}) > 1
    # StereoCV and GroundDetector passed the camera's stamp on, round by round
    cams = [r.log_time for r in a if r.topic == "cam/outL"]
    assert [r.log_time for r in want if r.topic == "ground/outMask"] == cams
    assert cams == [T0 + r * 66_666_667 for r in range(6)]


def test_a_missing_file_names_the_option(tmp_path):
    with pytest.raises(ModuleConfigError, match="module 'player', option file: .*no such"):
        Player("player", file=str(tmp_path / "nope.mcap"))


def _frames_file(tmp_path, n=8):
    path = tmp_path / "f.mcap"
    with BagWriter(path, chunk_bytes=500) as w:
        for i in range(n):
            t = T0 + i * 100_000_000
            w.write("cam/outL", np.full((4, 5), i, np.uint8), log_time=t, seq=i + 1)
            w.write("elas/outL", np.full((4, 5), i / 2, np.float32), log_time=t, seq=i + 1)
            w.write("count", {"i": i}, log_time=t + 1, seq=i + 1)
    return path


def _player(path, **opts):
    p = Player("player", file=str(path), **opts)
    p.setup()
    sinks = [listen(p, name) for name in p.outputs]
    return p, sinks


def _emit(p, sinks):
    assert p.execute() == bvs.Status.OK
    out = []
    for s in sinks:
        v = s.receive()
        out.append(None if v is None else (v.tolist() if hasattr(v, "tolist") else v, s.stamp))
    return out


def test_outputs_values_and_stamps(tmp_path):
    p, sinks = _player(_frames_file(tmp_path))
    assert list(p.outputs) == ["out1", "out2", "out3"]
    assert p.topics == ["cam/outL", "elas/outL", "count"]
    (a, sa), (b, sb), (c, sc) = _emit(p, sinks)
    assert a == np.zeros((4, 5)).tolist() and sa == T0 and sb == T0 and sc == T0 + 1
    assert c == {"i": 0}
    assert sinks[0].source.value.dtype == np.uint8 and sinks[1].source.value.dtype == np.float32


def test_channels_pick_and_order_the_outputs(tmp_path):
    p, sinks = _player(_frames_file(tmp_path), channels=["count", "cam/outL"])
    assert p.topics == ["count", "cam/outL"] and len(sinks) == 2
    (c, _), (a, _) = _emit(p, sinks)
    assert c == {"i": 0} and a[0][0] == 0
    with pytest.raises(ModuleConfigError, match="option channels: .*no channel 'nope'.*"
                       "channels: cam/outL"):
        Player("player", file=str(_frames_file(tmp_path)), channels=["nope"]).setup()


def test_back_seek_skip_rewind_re_emit_exactly(tmp_path):
    p, sinks = _player(_frames_file(tmp_path))
    seen = [_emit(p, sinks) for _ in range(5)]            # frames 0..4
    p.back(2)
    assert _emit(p, sinks) == seen[2]                     # two before the last one
    assert _emit(p, sinks) == seen[3]
    p.rewind()
    assert _emit(p, sinks) == seen[0]
    p.skip(3)
    assert _emit(p, sinks)[2][0] == {"i": 4}
    p.seek(0.25)                                          # first frame at or after 0.25 s
    assert _emit(p, sinks)[2][0] == {"i": 3}
    p.back(100)
    assert _emit(p, sinks) == seen[0]


def test_end_of_data_loop_and_offsets(tmp_path):
    path = _frames_file(tmp_path, n=4)
    p, sinks = _player(path)
    for _ in range(4):
        _emit(p, sinks)
    assert p.execute() == bvs.Status.SHUTDOWN
    p, sinks = _player(path, loop=True)
    got = [_emit(p, sinks)[2][0]["i"] for _ in range(6)]
    assert got == [0, 1, 2, 3, 0, 1]
    p, sinks = _player(_frames_file(tmp_path, n=8), start=0.2, end=0.5)
    got = [_emit(p, sinks)[2][0]["i"] for _ in range(3)]
    assert got == [2, 3, 4] and p.execute() == bvs.Status.SHUTDOWN


def test_pacer_sleeps_the_recorded_gaps_divided_by_the_rate():
    now, slept = [0.0], []

    def sleep(dt):
        slept.append(round(dt, 6))
        now[0] += dt

    pacer = Pacer(rate=2.0, clock=lambda: now[0], sleep=sleep)
    for i in range(4):
        pacer.wait(T0 + i * 100_000_000)                  # 10 Hz recording
    assert slept == [0.05, 0.05, 0.05]
    now[0] += 1.0                                         # the pipeline was slow: no sleep
    pacer.wait(T0 + 400_000_000)
    assert len(slept) == 3


def test_paced_mode_and_rate_change(tmp_path, monkeypatch):
    p, sinks = _player(_frames_file(tmp_path), mode="paced", rate=4.0)
    waits = []
    monkeypatch.setattr(p.pacer, "wait", lambda t: waits.append(t))
    _emit(p, sinks)
    _emit(p, sinks)
    assert waits == [T0, T0 + 100_000_000]
    p.rate(0.5)
    assert p.pacer.rate == 0.5 and p.rateFactor == 0.5
    with pytest.raises(ModuleConfigError, match="option rate"):
        p.rate(0)


def test_split_recording_replays_as_one(tmp_path):
    path = tmp_path / "walk.mcap"
    with BagWriter(path, split_duration=0.25) as w:
        for i in range(10):
            w.write("x/out", i, log_time=T0 + i * 100_000_000)
    p, sinks = _player(path)
    assert [_emit(p, sinks)[0][0] for _ in range(10)] == list(range(10))


# -- foreign files -------------------------------------------------------------

def _raw_image_schema():
    return json.dumps({"type": "object", "properties": {
        k: {"type": "string"} for k in ("frame_id", "encoding", "data")}}).encode()


def test_foxglove_json_images(tmp_path):
    bgr = np.random.default_rng(1).integers(0, 256, (6, 8, 3), dtype=np.uint8)
    path = tmp_path / "fox.mcap"
    import base64
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        raw = w.register_schema("foxglove.RawImage", "jsonschema", _raw_image_schema())
        comp = w.register_schema("foxglove.CompressedImage", "jsonschema", b"{}")
        c1 = w.register_channel("/cam/rgb", "json", raw)
        c2 = w.register_channel("/cam/png", "json", comp)
        padded = np.zeros((6, 30), np.uint8)              # step 30 > 8 * 3: row padding
        padded[:, :24] = bgr[..., ::-1].reshape(6, 24)    # rgb8
        for i in range(2):
            w.add_message(c1, log_time=T0 + i, publish_time=0, data=json.dumps({
                "timestamp": {"sec": 0, "nsec": 0}, "frame_id": "cam", "width": 8,
                "height": 6, "encoding": "rgb8", "step": 30,
                "data": base64.b64encode(padded.tobytes()).decode()}).encode())
            ok, png = cv2.imencode(".png", bgr)
            w.add_message(c2, log_time=T0 + i, publish_time=0, data=json.dumps({
                "timestamp": {"sec": 0, "nsec": 0}, "frame_id": "cam", "format": "png",
                "data": base64.b64encode(png.tobytes()).decode()}).encode())
        w.finish()
    p, sinks = _player(path)
    (a, sa), (b, _) = _emit(p, sinks)
    assert np.array_equal(np.array(a, np.uint8), bgr) and np.array_equal(np.array(b), bgr)
    assert sa == T0


IMAGE_MSGDEF = """\
std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

COMPRESSED_MSGDEF = IMAGE_MSGDEF.replace("""uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
""", """string format
uint8[] data
""")


def _ros2_file(tmp_path, images):
    from mcap_ros2.writer import Writer as Ros2Writer
    path = tmp_path / "ros2.mcap"
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        img = w.register_msgdef("sensor_msgs/msg/Image", IMAGE_MSGDEF)
        comp = w.register_msgdef("sensor_msgs/msg/CompressedImage", COMPRESSED_MSGDEF)
        for i in range(2):
            for topic, (kind, msg) in images.items():
                header = {"stamp": {"sec": 1, "nanosec": i}, "frame_id": "cam"}
                w.write_message(topic, img if kind == "raw" else comp,
                                {"header": header, **msg}, log_time=T0 + i * 1000)
        w.finish()
    return path


def _raw(arr, encoding, step=None):
    h, w = arr.shape[:2]
    data = arr.tobytes()
    step = step or len(data) // h
    return ("raw", {"height": h, "width": w, "encoding": encoding, "is_bigendian": 0,
                    "step": step, "data": data})


def test_ros2_images_and_depth(tmp_path):
    rng = np.random.default_rng(2)
    left = rng.integers(0, 256, (6, 8), dtype=np.uint8)
    bgr = rng.integers(0, 256, (6, 8, 3), dtype=np.uint8)
    mm = np.array([[0, 1000, 2500, 65535]] * 3, np.uint16)
    metres = np.array([[0.5, np.nan, 2.0, 10.0]] * 3, np.float32)
    smooth = np.dstack([np.tile(np.linspace(0, 200, 8, dtype=np.uint8), (6, 1))] * 3)
    ok, jpg = cv2.imencode(".jpg", smooth, [cv2.IMWRITE_JPEG_QUALITY, 95])
    ok, png = cv2.imencode(".png", left)
    path = _ros2_file(tmp_path, {
        "/stereo/left/image_rect": _raw(left, "mono8"),
        "/stereo/right/image_rect": _raw(np.ascontiguousarray(bgr[..., ::-1]), "rgb8"),
        "/depth/mm": _raw(mm, "16UC1"),
        "/depth/m": _raw(metres, "32FC1"),
        "/cam/jpeg": ("comp", {"format": "jpeg", "data": jpg.tobytes()}),
        "/cam/png": ("comp", {"format": "png", "data": png.tobytes()}),
    })
    p, sinks = _player(path)
    assert p.topics[0] == "/stereo/left/image_rect" and len(sinks) == 6
    for frame in range(2):
        assert p.execute() == bvs.Status.OK
        got = [s.receive() for s in sinks]
        assert all(s.stamp == T0 + frame * 1000 for s in sinks)
        assert np.array_equal(got[0], left) and np.array_equal(got[1], bgr)
        want_mm = np.where(mm == 0, np.nan, mm / 1000).astype(np.float32)
        assert got[2].dtype == np.float32
        np.testing.assert_array_equal(got[2], want_mm)
        np.testing.assert_array_equal(got[3], metres)
        assert got[4].shape == smooth.shape and np.abs(got[4].astype(int) - smooth).mean() < 4
        assert np.array_equal(got[5], left)


def test_ros2_depth_replays_into_depth_to_disparity(tmp_path):
    metres = np.array([[1.0, 2.0, 0.0, 4.0]] * 3, np.float32)
    path = _ros2_file(tmp_path, {"/depth": _raw(metres, "32FC1")})
    out = tmp_path / "disp.mcap"
    body = f"""
        modules = player(Player)
        modules += d2d(DepthToDisparity).in(player.out1)
        modules += rec(Recorder).in1(d2d.out)
        [player]
        file = {path}
        [d2d]
        focalLength = 400
        baseline = 0.1
        [rec]
        file = {out}
    """
    with _system(tmp_path, body) as s:
        s.step(2)
    got = list(Bag(out))
    assert [r.log_time for r in got] == [T0, T0 + 1000] and got[0].topic == "d2d/out"
    np.testing.assert_allclose(got[0].value, [[40.0, 20.0, -10.0, 10.0]] * 3)
