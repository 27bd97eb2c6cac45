"""Issue 14: the figure 4.1 pipeline over pools, and reading / writing in threads.

- ``examples/ground_detection_threaded.conf`` gives the single-pool example's outputs,
  value for value, shifted by the pipeline delay, and writes the same video; so do other
  pool layouts where the overlay image reaches the ground module rounds before its
  disparity (GroundDetector matches them by capture stamp);
- :class:`~bvs.capture.Prefetcher` and :class:`~bvs.capture.WriteBehind` keep the order,
  raise the thread's errors in the caller and count what was lost.
"""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest

import bvs
import bvs.testing
from bvs.calib import StereoCalibration, save_calibration
from bvs.capture import (
    FrameSet,
    ImageSequenceSource,
    Prefetcher,
    VideoSink,
    VideoSource,
    WriteBehind,
    read_all,
)
from bvs.errors import BVSError
from bvs.modules.CaptureCV import CaptureCV
from bvs.modulespec import specs_from_config

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
W, H, FRAMES, SHIFT = 192, 128, 6, 6


@pytest.fixture(scope="module")
def layout(tmp_path_factory):
    """A folder laid out like the repository: examples/ with both configs and a small
    stereo sample under data/sample (identity calibration, one disparity per frame)."""
    root = tmp_path_factory.mktemp("pipe")
    (root / "examples").mkdir()
    for name in ("ground_detection.conf", "ground_detection_threaded.conf"):
        shutil.copy(EXAMPLES / name, root / "examples" / name)
    img = root / "data" / "sample" / "img" / "sidewalk"
    img.mkdir(parents=True)
    rng = np.random.default_rng(14)
    for k in range(FRAMES):
        right = cv2.GaussianBlur((rng.random((H, W)) * 255).astype(np.uint8), (0, 0), 1.2)
        cv2.imwrite(str(img / f"frame_{k:05d}.png"), np.roll(right, SHIFT + k % 3, axis=1))
        cv2.imwrite(str(img / f"frame_{k:05d}R.png"), right)
    save_calibration(str(root / "data" / "sample" / "calib.yml"),
                     StereoCalibration.identity((W, H), fx=100.0))
    return root


def _run(conf: Path, name: str) -> tuple[list[tuple[int, np.ndarray]], list[np.ndarray]]:
    """Step the example round by round; return (round, ground.out1) for every new value
    and the frames of the video it wrote (lossless FFV1, so comparable exactly)."""
    seen, video, _ = _run_stamped(conf, name)
    return [(r, v) for r, v, _ in seen], video


def _run_stamped(conf: Path, name: str):
    """:func:`_run`, with each out1 value's stamp, and the capture stamps of the frames
    in the order captured and the ground module's count of unmatched overlays."""
    out = conf.parent.parent / "out" / f"{name}.avi"
    sets = [f"video_writer.videoFiles={out}", "video_writer.recordFOURCC=FFV1",
            "elas.disp_max=32"]
    seen, version, captured, cap_version = [], 0, [], 0
    with bvs.BVS(config=str(conf), overrides=sets, log=False) as system:
        ground, cap = system.module("ground"), system.module("cap")
        for rnd in range(FRAMES + 8):
            if system.stopped:
                break
            system.step(1)
            if cap.out1.version != cap_version:
                cap_version = cap.out1.version
                captured.append(cap.out1.stamp)
            if ground.out1.version != version:
                version = ground.out1.version
                seen.append((rnd, ground.out1.value, ground.out1.stamp))
        assert system.stopped                  # end of data, drained
        unmatched = ground.unmatched
    video = [fs.images[0] for fs in read_all(VideoSource([str(out)]))]
    return seen, video, (captured, unmatched)


def _layout_conf(layout: Path, name: str, old: str, new: str) -> Path:
    """The threaded example with the module line ``old`` replaced by ``new``."""
    text = (layout / "examples" / "ground_detection_threaded.conf").read_text()
    assert old in text
    conf = layout / "examples" / f"{name}.conf"
    conf.write_text(text.replace(old, new))
    return conf


def test_threaded_example_gives_the_single_pool_outputs_two_rounds_later(layout):
    single, single_video = _run(layout / "examples" / "ground_detection.conf", "single")
    threaded, threaded_video, (captured, unmatched) = _run_stamped(
        layout / "examples" / "ground_detection_threaded.conf", "threaded")
    assert [r for r, _ in single] == list(range(FRAMES))
    # ground sits two pool boundaries behind the capture (cap+calib | elas | ground)
    assert [r for r, _, _ in threaded] == [r + 2 for r in range(FRAMES)]
    for (_, a), (_, b, _) in zip(single, threaded):
        np.testing.assert_array_equal(a, b)
    assert len(single_video) == len(threaded_video) == FRAMES   # the drain writes them all
    for a, b in zip(single_video, threaded_video):
        np.testing.assert_array_equal(a, b)
    assert single[0][1].shape == (H, W, 3) and single[0][1].std() > 0
    # the image reaches ground a round before its disparity and is matched by stamp
    assert [s for _, _, s in threaded] == captured and unmatched == 0


@pytest.mark.parametrize("name, old, new, delay", [
    # rectification in a pool of its own: the image leads its disparity by a round
    ("calib_own_pool", "modules += calib(", "modules += +calib(", 3),
    # rectification in ELAS' pool (the earlier example): image and disparity in step
    ("calib_with_elas", "modules += calib(", "modules += [stereo]calib(", 2),
])
def test_other_pool_layouts_give_the_single_pool_outputs(layout, name, old, new, delay):
    single, _ = _run(layout / "examples" / "ground_detection.conf", "single_" + name)
    got, video, (captured, unmatched) = _run_stamped(
        _layout_conf(layout, name, old, new), name)
    assert [r for r, _, _ in got] == [r + delay for r in range(FRAMES)]
    for (_, a), (_, b, _) in zip(single, got):
        np.testing.assert_array_equal(a, b)
    assert [s for _, _, s in got] == captured and unmatched == 0 and len(video) == FRAMES


def test_threaded_example_runs_headless(layout, monkeypatch):
    """``bvs run examples/ground_detection_threaded.conf --no-shell`` as a user runs it:
    every frame is written, and the run ends by the capture's end of data."""
    from bvs.cli.main import main

    monkeypatch.chdir(layout)
    conf = str(layout / "examples" / "ground_detection_threaded.conf")
    assert main(["run", conf, "--no-shell", "--set", "elas.disp_max=32"]) == 0
    got = read_all(VideoSource([str(layout / "out" / "demo" /
                                    "ground_detection_threaded.avi")]))
    assert len(got) == FRAMES and got[0].images[0].shape == (H, W, 3)


def test_threaded_example_pools(layout):
    conf = str(layout / "examples" / "ground_detection_threaded.conf")
    specs = {s.id: s.pool for s in specs_from_config(bvs.Config.from_file(conf))}
    assert specs == {"cap": None, "calib": None, "elas": "stereo", "ground": "ground",
                     "vid": "vid"}


# -- Prefetcher ---------------------------------------------------------------------------

class _Numbers:
    """A source of frame sets 0..n-1 that raises at ``fail_at``."""

    def __init__(self, n: int, fail_at: int = -1) -> None:
        self.n, self.fail_at, self.i = n, fail_at, 0
        self.closed = False

    def open(self) -> None:
        self.i = 0

    def read(self) -> FrameSet | None:
        if self.i == self.fail_at:
            raise BVSError(f"cannot decode frame {self.i}")
        if self.i >= self.n:
            return None
        fs = FrameSet(self.i, [np.full((2, 2), self.i, np.uint8)])
        self.i += 1
        return fs

    def close(self) -> None:
        self.closed = True


@pytest.mark.parametrize("depth", [1, 3])
def test_prefetcher_keeps_the_order_and_loses_nothing(depth):
    p = Prefetcher(_Numbers(20), depth)
    p.open()
    got = []
    while (fs := p.read()) is not None:
        got.append(int(fs.images[0][0, 0]))
    assert got == list(range(20))
    assert p.read() is None and p.dropped == 0 and p.grabbed == 20
    p.close()
    assert p.source.closed


def test_prefetcher_raises_the_source_error_in_order():
    p = Prefetcher(_Numbers(10, fail_at=4), 2)
    p.open()
    assert [p.read().counter for _ in range(4)] == [0, 1, 2, 3]
    with pytest.raises(BVSError, match="cannot decode frame 4"):
        p.read()
    assert p.read() is None
    p.close()


def test_capture_prefetch_gives_the_same_frames(tmp_path):
    for k in range(5):
        cv2.imwrite(str(tmp_path / f"f{k:05d}.png"), np.full((8, 8), 10 * k, np.uint8))
    pattern = str(tmp_path / "f{FRAME}.png")
    plain = [fs.images[0] for fs in read_all(ImageSequenceSource([pattern]))]
    cap = CaptureCV("cap", mode="image", imageFiles=[pattern], prefetch=2)
    cap.setup()
    assert isinstance(cap.source, Prefetcher)
    got = []
    while cap.execute() == bvs.Status.OK:
        got.append((cap.outFrame.value, cap.out1.value))
    cap.teardown()
    assert [c for c, _ in got] == [0, 1, 2, 3, 4]
    for (_, a), b in zip(got, plain):
        np.testing.assert_array_equal(a, b)


# -- WriteBehind --------------------------------------------------------------------------

class _Recorder:
    def __init__(self, fail_at: int = -1, gate: threading.Event | None = None) -> None:
        self.fail_at, self.gate = fail_at, gate
        self.written: list[int] = []
        self.closed = False

    def open(self) -> None:
        pass

    def write(self, node: int, img) -> None:
        if self.gate is not None:
            self.gate.wait(10)
        if img == self.fail_at:
            raise BVSError(f"video writer refused frame {img}")
        self.written.append(img)

    def close(self) -> None:
        self.closed = True


def test_write_behind_keeps_the_order():
    sink = _Recorder()
    w = WriteBehind(sink, depth=3)
    w.open()
    for k in range(50):
        w.write(0, k)
    w.close()
    assert sink.written == list(range(50)) and sink.closed and w.lost == 0


def test_write_behind_raises_the_sink_error_and_counts_the_lost_frames():
    gate = threading.Event()
    sink = _Recorder(fail_at=2, gate=gate)
    w = WriteBehind(sink, depth=4)
    w.open()
    for k in range(4):                    # all queued before the thread may write one
        w.write(0, k)
    gate.set()
    with pytest.raises(BVSError, match="refused frame 2"):
        w.flush()
    assert sink.written == [0, 1] and w.lost == 1       # frame 3 was queued behind it
    w.write(0, 4)                         # raised once already: counted, not written
    assert w.lost == 2
    w.close()                             # no second raise; the sink is closed
    assert sink.closed and sink.written == [0, 1]


def test_write_behind_error_surfaces_at_close():
    sink = _Recorder(fail_at=0)
    w = WriteBehind(sink, depth=2)
    w.open()
    w.write(0, 0)
    with pytest.raises(BVSError, match="refused frame 0"):
        w.close()
    assert sink.closed


def test_capture_write_queue_writes_the_same_video(tmp_path):
    rng = np.random.default_rng(5)
    frames = [(rng.random((24, 32, 3)) * 255).astype(np.uint8) for _ in range(7)]
    vid = CaptureCV("vid", mode="record", videoFiles=[str(tmp_path / "o.avi")],
                    recordFOURCC="FFV1", writeQueue=2)
    vid.setup()
    assert isinstance(vid.sink, WriteBehind)
    src = bvs.testing.feed(vid, "in1")
    for f in frames:
        src.send(f)
        assert vid.execute() == bvs.Status.OK
    vid.teardown()
    got = read_all(VideoSource([str(tmp_path / "o.avi")]))
    assert len(got) == 7
    for fs, f in zip(got, frames):
        np.testing.assert_array_equal(fs.images[0], f)


def test_capture_write_queue_surfaces_a_refused_frame(tmp_path):
    vid = CaptureCV("vid", mode="record", videoFiles=[str(tmp_path / "o.avi")],
                    recordFOURCC="FFV1", writeQueue=1)
    vid.setup()
    src = bvs.testing.feed(vid, "in1")
    src.send(np.zeros((24, 32, 3), np.uint8))
    vid.execute()
    src.send(np.zeros((12, 16, 3), np.uint8))   # another size: the sink raises
    vid.execute()
    with pytest.raises(BVSError, match="differs"):
        vid.sink.flush()
    vid.teardown()


def test_video_sink_plain_write_is_unchanged(tmp_path):
    """The threads are opt-in: without writeQueue the sink is the plain one."""
    vid = CaptureCV("vid", mode="record", videoFiles=[str(tmp_path / "o.avi")])
    vid.setup()
    assert isinstance(vid.sink, VideoSink)
    vid.teardown()
