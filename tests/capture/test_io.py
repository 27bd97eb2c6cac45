"""CaptureCV and bvs.capture with real OpenCV file I/O in a temporary folder."""

import logging
import os

import cv2
import numpy as np
import pytest

import bvs
from bvs.capture import (
    ImageSequenceSource,
    ImageSink,
    VideoSink,
    VideoSource,
    expand_pattern,
    node_patterns,
    read_all,
)
from bvs.errors import BVSError
from bvs.modules.CaptureCV import CaptureCV
from tests.support.cli import run_bvs


def frames(n=6, h=48, w=64, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        img = cv2.GaussianBlur((rng.random((h, w, 3)) * 255).astype(np.uint8), (0, 0), 3)
        cv2.putText(img, str(k), (5, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2)
        out.append(img)
    return out


def psnr(a, b):
    mse = np.mean((a.astype(float) - b.astype(float)) ** 2)
    return np.inf if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def wire(src, dst, pairs):
    for o, i in pairs:
        dst.inputs[i].source = src.outputs[o]


def run_pipeline(reader, writer, pairs, max_rounds=100):
    """Run reader -> writer by hand until the reader says SHUTDOWN; returns round count."""
    wire(reader, writer, pairs)
    reader.setup()
    writer.setup()
    rounds = 0
    try:
        for _ in range(max_rounds):
            st = reader.execute()
            if st == bvs.Status.SHUTDOWN:
                break
            writer.execute()
            rounds += 1
    finally:
        reader.teardown()
        writer.teardown()
    return rounds


def test_placeholders():
    assert expand_pattern("{FOLDER}/f_{FRAME}_{NODE}.png", 42, 2, 6, "d") == "d/f_000042_2.png"
    assert expand_pattern("x{FRAME}", 123456, padding=3) == "x123456"
    assert expand_pattern("plain.png") == "plain.png"
    with pytest.raises(BVSError):
        expand_pattern("f{FRAME}.png")
    assert node_patterns("a_{NODE}.png", 3, "x") == ["a_{NODE}.png"] * 3
    with pytest.raises(BVSError, match="NODE"):
        node_patterns(["a.png"], 2, "imageFiles")
    with pytest.raises(BVSError, match="3 entries"):
        node_patterns(["a", "b", "c"], 2, "imageFiles")


@pytest.mark.parametrize("fourcc,ext", [("FFV1", "avi"), ("MJPG", "avi")])
def test_video_round_trip_through_modules(tmp_path, fourcc, ext):
    left, right = frames(7, seed=1), frames(7, seed=2)
    # write the source videos with the sink directly, losslessly
    sink = VideoSink([str(tmp_path / "src{NODE}.avi")] * 2, "FFV1", 10)
    sink.open()
    for a, b in zip(left, right):
        sink.write(0, a)
        sink.write(1, b)
    sink.close()
    reader = CaptureCV("cap", mode="video", numNodes=2,
                       videoFiles=[str(tmp_path / "src{NODE}.avi")])
    writer = CaptureCV("rec", mode="record", numNodes=2, recordFOURCC=fourcc,
                       videoFiles=[str(tmp_path / f"out1.{ext}"), str(tmp_path / f"out2.{ext}")])
    assert set(reader.outputs) == {"out1", "out2", "outFrame"}
    assert {"in1", "in2"} <= set(writer.inputs)
    rounds = run_pipeline(reader, writer, [("out1", "in1"), ("out2", "in2")])
    assert rounds == 7
    for node, ref in ((1, left), (2, right)):
        got = [fs.images[0] for fs in read_all(VideoSource([str(tmp_path / f"out{node}.{ext}")]))]
        assert len(got) == len(ref)
        for a, b in zip(ref, got):
            if fourcc == "FFV1":
                np.testing.assert_array_equal(a, b)
            else:
                assert psnr(a, b) > 35


def test_grey_record(tmp_path):
    imgs = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames(3)]
    sink = VideoSink([str(tmp_path / "g.avi")], "FFV1", 5, color=False)
    sink.open()
    for f in imgs:
        sink.write(0, f)
    sink.close()
    got = read_all(VideoSource([str(tmp_path / "g.avi")]))
    assert len(got) == 3
    np.testing.assert_array_equal(cv2.cvtColor(got[1].images[0], cv2.COLOR_BGR2GRAY), imgs[1])


def test_image_round_trip_and_frame_counter(tmp_path):
    left, right = frames(5, seed=3), frames(5, seed=4)
    src = ImageSink([str(tmp_path / "in" / "frame_{FRAME}.png"),
                     str(tmp_path / "in" / "frame_{FRAME}R.png")], start=30, step=5, padding=5)
    src.open()
    for a, b in zip(left, right):
        src.write(0, a)
        src.write(1, b)
        src.advance()
    assert (tmp_path / "in" / "frame_00050R.png").exists()
    reader = CaptureCV("cap", mode="image", numNodes=2, folder=str(tmp_path / "in"),
                       imageFiles=["{FOLDER}/frame_{FRAME}.png", "{FOLDER}/frame_{FRAME}R.png"],
                       counterStart=30, stepSize=5)
    writer = CaptureCV("save", mode="save", numNodes=2, frameNumberPadding=3,
                       imageFiles=[str(tmp_path / "out" / "n{NODE}_{FRAME}.png")])
    writer.inFrame.source = reader.outFrame
    rounds = run_pipeline(reader, writer, [("out1", "in1"), ("out2", "in2")])
    assert rounds == 5
    for k, c in enumerate(range(30, 55, 5)):
        np.testing.assert_array_equal(cv2.imread(str(tmp_path / "out" / f"n1_{c:03d}.png")),
                                      left[k])
        np.testing.assert_array_equal(cv2.imread(str(tmp_path / "out" / f"n2_{c:03d}.png")),
                                      right[k])
    assert len(list((tmp_path / "out").iterdir())) == 10


def test_image_counter_end_and_loop(tmp_path):
    for k in range(6):
        cv2.imwrite(str(tmp_path / f"i{k}.png"), np.full((4, 4), k * 10, np.uint8))
    src = ImageSequenceSource([str(tmp_path / "i{FRAME}.png")], start=1, end=4, step=2,
                              padding=0, flags=cv2.IMREAD_GRAYSCALE)
    assert [fs.counter for fs in read_all(src)] == [1, 3]
    src = ImageSequenceSource([str(tmp_path / "i{FRAME}.png")], start=3, padding=0, loop=True,
                              flags=cv2.IMREAD_GRAYSCALE)
    src.open()
    assert [src.read().counter for _ in range(7)] == [3, 4, 5, 3, 4, 5, 3]


def test_end_of_data_is_shutdown(tmp_path):
    cv2.imwrite(str(tmp_path / "a_00000.png"), np.zeros((8, 8, 3), np.uint8))
    cap = CaptureCV("cap", mode="image", imageFiles=[str(tmp_path / "a_{FRAME}.png")])
    cap.setup()
    assert cap.execute() == bvs.Status.OK
    assert cap.outFrame.value == 0
    assert cap.execute() == bvs.Status.SHUTDOWN
    cap.teardown()


def test_end_of_data_names_the_frames_read(tmp_path, caplog):
    for k in range(3):   # frames 0, 1, 2: the image source's counter is at 4 when it ends
        cv2.imwrite(str(tmp_path / f"a_{k:05d}.png"), np.zeros((8, 8, 3), np.uint8))
    cap = CaptureCV("cap", mode="image", imageFiles=[str(tmp_path / "a_{FRAME}.png")])
    cap.setup()
    with caplog.at_level(logging.INFO):
        while cap.execute() != bvs.Status.SHUTDOWN:
            pass
    cap.teardown()
    [msg] = [r.getMessage() for r in caplog.records if "end of data" in r.getMessage()]
    assert msg == "end of data after 3 frame(s) (last frame 2)"


def test_missing_files_are_errors_naming_the_path(tmp_path):
    cap = CaptureCV("cap", mode="image", imageFiles=[str(tmp_path / "nope_{FRAME}.png")],
                    counterStart=3)
    with pytest.raises(BVSError, match="nope_00003.png"):
        cap.setup()
    cap = CaptureCV("cap", mode="video", videoFiles=[str(tmp_path / "missing.avi")])
    with pytest.raises(BVSError, match="missing.avi"):
        cap.setup()
    cap = CaptureCV("cap", mode="camera", cameraIndex=["/nonexistent/device.mjpg"])
    with pytest.raises(BVSError, match="device.mjpg"):
        cap.setup()


def test_corrupt_frame_mid_sequence_is_skipped(tmp_path, caplog):
    for k in range(4):
        cv2.imwrite(str(tmp_path / f"f_{k:05d}.png"), np.full((8, 8, 3), k, np.uint8))
    (tmp_path / "f_00002.png").write_bytes(b"this is not a png")
    cap = CaptureCV("cap", mode="image", imageFiles=[str(tmp_path / "f_{FRAME}.png")])
    cap.setup()
    with caplog.at_level(logging.WARNING):
        sts = [cap.execute() for _ in range(5)]
    assert sts == [bvs.Status.OK, bvs.Status.OK, bvs.Status.NOINPUT, bvs.Status.OK,
                   bvs.Status.SHUTDOWN]
    assert cap.outFrame.value == 3 and int(cap.out1.value[0, 0, 0]) == 3
    assert any("f_00002.png" in r.getMessage() for r in caplog.records)


def test_nodes_out_of_sync_stop_together(tmp_path, caplog):
    sink = VideoSink([str(tmp_path / "a.avi"), str(tmp_path / "b.avi")], "FFV1", 5)
    imgs = frames(5)
    for k, f in enumerate(imgs):
        sink.write(0, f)
        if k < 3:
            sink.write(1, f)
    sink.close()
    with caplog.at_level(logging.WARNING):
        got = read_all(VideoSource([str(tmp_path / "a.avi"), str(tmp_path / "b.avi")]))
    assert len(got) == 3
    assert any("out of sync" in r.getMessage() for r in caplog.records)
    # image sequences: node 2 lacks frame 2
    for k in range(4):
        cv2.imwrite(str(tmp_path / f"L{k}.png"), imgs[k])
        if k != 2:
            cv2.imwrite(str(tmp_path / f"R{k}.png"), imgs[k])
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        got = read_all(ImageSequenceSource([str(tmp_path / "L{FRAME}.png"),
                                            str(tmp_path / "R{FRAME}.png")], padding=0))
    assert [fs.counter for fs in got] == [0, 1]
    assert any("out of sync" in r.getMessage() for r in caplog.records)


def test_writer_lazy_open_and_teardown_finalises(tmp_path):
    w = CaptureCV("rec", mode="record", videoFiles=[str(tmp_path / "sub" / "v.avi")])
    w.setup()
    assert w.execute() == bvs.Status.NOINPUT and not (tmp_path / "sub" / "v.avi").exists()
    src = bvs.connector.OutputPort("out", np.ndarray)
    w.in1.source = src
    for f in frames(4, h=30, w=40):
        src.send(f)
        assert w.execute() == bvs.Status.OK
    w.teardown()
    got = read_all(VideoSource([str(tmp_path / "sub" / "v.avi")]))
    assert len(got) == 4 and got[0].images[0].shape == (30, 40, 3)
    w.teardown()  # idempotent


def test_option_errors():
    with pytest.raises(bvs.ConfigError):
        CaptureCV("cap", mode="nonsense")
    with pytest.raises(BVSError, match="recordFOURCC"):
        VideoSink(["x.avi"], "FFV")
    with pytest.raises(BVSError, match="FRAME"):
        ImageSink(["out.png"])


def test_video_loop(tmp_path):
    sink = VideoSink([str(tmp_path / "v.avi")], "FFV1", 5)
    for f in frames(3):
        sink.write(0, f)
    sink.close()
    src = VideoSource([str(tmp_path / "v.avi")], loop=True)
    src.open()
    got = [src.read() for _ in range(7)]
    src.close()
    assert [g.counter for g in got] == [0, 1, 2, 0, 1, 2, 0]
    np.testing.assert_array_equal(got[3].images[0], got[0].images[0])


def test_mode_from_section_name():
    from bvs.modules.CaptureCV import mode_from_section

    assert CaptureCV("cap", section="video", videoFiles=["x.avi"]).mode == "video"
    w = CaptureCV("vid", section="video_writer", numNodes=2)
    assert w.mode == "record" and {"in1", "in2"} <= set(w.inputs) and "out1" not in w.outputs
    assert mode_from_section("cameras") == "camera"


def one_line(exc_info, module_id, option):
    """A user error: one line naming the module and the option."""
    from bvs.errors import ModuleConfigError

    msg = str(exc_info.value)
    assert isinstance(exc_info.value, ModuleConfigError), repr(exc_info.value)
    assert "\n" not in msg and f"'{module_id}'" in msg and option in msg, msg
    return msg


def test_bad_fourcc_fails_in_setup(tmp_path):
    rec = CaptureCV("rec", mode="record", videoFiles=[str(tmp_path / "v.avi")],
                    recordFOURCC="XXXX")
    with pytest.raises(BVSError) as e:
        rec.setup()
    assert "'XXXX'" in one_line(e, "rec", "recordFOURCC")
    assert list(tmp_path.iterdir()) == []             # the probe left nothing behind
    # a codec that exists but not in this container, and a container no codec writes
    rec = CaptureCV("rec", mode="record", videoFiles=[str(tmp_path / "v.mp4")],
                    recordFOURCC="HFYU")
    with pytest.raises(BVSError) as e:
        rec.setup()
    assert ".mp4" in one_line(e, "rec", "recordFOURCC")
    rec = CaptureCV("rec", mode="record", videoFiles=[str(tmp_path / "v.nosuchformat")])
    with pytest.raises(BVSError) as e:
        rec.setup()
    assert "v.nosuchformat" in one_line(e, "rec", "videoFiles")
    with pytest.raises(BVSError) as e:
        CaptureCV("rec", mode="record", videoFiles=["x.avi"], recordFOURCC="FFV").setup()
    one_line(e, "rec", "recordFOURCC")
    # a good codec passes setup and writes nothing until the first frame
    rec = CaptureCV("rec", mode="record", videoFiles=[str(tmp_path / "ok.avi")])
    rec.setup()
    assert not (tmp_path / "ok.avi").exists()
    rec.teardown()


def test_sources_that_do_not_open_are_one_line(tmp_path):
    (tmp_path / "garbage.avi").write_bytes(b"not a video" * 100)
    cases = [(dict(mode="camera", cameraIndex=["99"]), "cameraIndex", "'99'"),
             (dict(mode="camera", cameraIndex=[str(tmp_path / "cam.mjpg")]), "cameraIndex",
              "cam.mjpg"),
             (dict(mode="camera", numNodes=2, cameraIndex=["0"]), "cameraIndex", "1 entries"),
             (dict(mode="video", videoFiles=[str(tmp_path / "garbage.avi")]), "videoFiles",
              "garbage.avi"),
             (dict(mode="video", videoFiles=[str(tmp_path / "missing.avi")]), "videoFiles",
              "missing.avi"),
             (dict(mode="image", imageFiles=[str(tmp_path / "i_{FRAME}.png")]), "imageFiles",
              "i_00000.png")]
    for opts, option, detail in cases:
        cap = CaptureCV("cap", **opts)
        with pytest.raises(BVSError) as e:
            cap.setup()
        assert detail in one_line(e, "cap", option), opts


def test_image_format_without_writer_fails_in_setup(tmp_path):
    save = CaptureCV("save", mode="save", imageFiles=[str(tmp_path / "f_{FRAME}.nosuch")])
    with pytest.raises(BVSError) as e:
        save.setup()
    assert ".nosuch" in one_line(e, "save", "imageFiles")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_writer_failing_mid_run_raises(tmp_path):
    """A recording onto a full disk (/dev/full) raises in execute(), not drops frames."""
    os.symlink("/dev/full", tmp_path / "full.avi")
    rec = CaptureCV("rec", mode="record", videoFiles=[str(tmp_path / "full.avi")])
    rec.setup()                                       # the codec is fine
    src = bvs.connector.OutputPort("out", np.ndarray)
    rec.in1.source = src
    rng = np.random.default_rng(0)
    with pytest.raises(BVSError, match="full.avi"):
        for _ in range(500):
            src.send((rng.random((48, 64, 3)) * 255).astype(np.uint8))
            rec.execute()
    rec.teardown()


def test_bvs_run_with_a_bad_fourcc_exits_non_zero_with_one_line(tmp_path):
    cv2.imwrite(str(tmp_path / "f_00000.png"), np.zeros((8, 8, 3), np.uint8))
    (tmp_path / "r.conf").write_text(
        "[bvs]\nmodules = cap(CaptureCV.images)\nmodules += rec(CaptureCV.recorder).in1(cap.out1)\n"
        "logStatistics = off\n"
        "[images]\nmode = image\nimageFiles = f_{FRAME}.png\n"
        "[recorder]\nmode = record\nvideoFiles = out.avi\nrecordFOURCC = XXXX\n")
    p = run_bvs("run", "r.conf", "--no-shell", cwd=tmp_path, timeout=120)
    assert p.returncode != 0, p.stderr
    assert "Traceback" not in p.stdout + p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if "recordFOURCC" in ln]
    assert len(errors) == 1, p.stderr
    assert "'rec'" in errors[0] and "XXXX" in errors[0]
    # nothing else but at most a one-line run summary (no OpenCV/FFmpeg chatter)
    others = [ln for ln in lines if ln not in errors]
    assert len(others) <= 1 and all(ln.startswith("bvs") for ln in others), p.stderr
    assert not (tmp_path / "out.avi").exists()
