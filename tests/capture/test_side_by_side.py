"""CaptureCV with one side-by-side stereo device, grab stamps and the grab thread (issue 14).

A video file written here with ``cv2.VideoWriter`` (FFV1, lossless) stands in for the
UVC camera: ``cameraIndex`` takes a path, so camera mode reads it as it would a device.
Every frame holds a left and a right view side by side and its number in its pixels.
"""

from __future__ import annotations

import logging
import time

import cv2
import numpy as np
import pytest

import bvs
from bvs.capture import Prefetcher, split_side_by_side
from bvs.errors import BVSError, ModuleConfigError
from bvs.modules.CaptureCV import CaptureCV

W, H, N = 64, 24, 12


def _views(k: int) -> tuple[np.ndarray, np.ndarray]:
    left = np.zeros((H, W // 2, 3), np.uint8)
    left[:, :, 0], left[:, :, 1] = 10 * k, 7
    right = np.zeros((H, W // 2, 3), np.uint8)
    right[:, :, 0], right[:, :, 2] = 10 * k, 200
    return left, right


@pytest.fixture
def camera_file(tmp_path):
    path = str(tmp_path / "zed.avi")
    wr = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"FFV1"), 15, (W, H), True)
    assert wr.isOpened()
    for k in range(N):
        wr.write(np.hstack(_views(k)))
    wr.release()
    return path


def _camera(path: str, **opts) -> CaptureCV:
    cap = CaptureCV("cap", mode="camera", numNodes=2, cameraIndex=[path], sideBySide=True,
                    **opts)
    cap.setup()
    return cap


def _frame_number(img: np.ndarray) -> int:
    return int(round(img[:, :, 0].mean() / 10))


def test_split_side_by_side():
    f = np.arange(24).reshape(2, 12)
    left, right = split_side_by_side(f)
    np.testing.assert_array_equal(np.hstack([left, right]), f)
    assert left.shape == right.shape == (2, 6)
    with pytest.raises(BVSError, match="width 11 is odd"):
        split_side_by_side(np.zeros((2, 11)))


def test_side_by_side_camera_gives_left_and_right(camera_file):
    t0 = time.time_ns()
    cap = _camera(camera_file)
    stamps = []
    for k in range(N):
        assert cap.execute() == bvs.Status.OK
        left, right = _views(k)
        np.testing.assert_array_equal(cap.out1.value, left)
        np.testing.assert_array_equal(cap.out2.value, right)
        assert cap.outFrame.value == k
        assert cap.out1.stamp == cap.out2.stamp == cap.outFrame.stamp   # one grab
        stamps.append(cap.out1.stamp)
    assert cap.execute() == bvs.Status.SHUTDOWN
    cap.teardown()
    assert t0 <= stamps[0] and stamps == sorted(stamps) and len(set(stamps)) == N
    assert cap.dropped == 0


def test_side_by_side_video_mode(camera_file):
    cap = CaptureCV("cap", mode="video", numNodes=2, videoFiles=[camera_file], sideBySide=True)
    cap.setup()
    assert cap.execute() == bvs.Status.OK
    np.testing.assert_array_equal(cap.out2.value, _views(0)[1])
    cap.teardown()


def test_side_by_side_needs_two_nodes(camera_file):
    cap = CaptureCV("cap", mode="camera", numNodes=1, cameraIndex=[camera_file],
                    sideBySide=True)
    with pytest.raises(ModuleConfigError, match="sideBySide needs numNodes = 2"):
        cap.setup()


def test_grab_stamp_is_the_grab_time_not_the_round_time(camera_file):
    """With a grab thread the frame is grabbed before the round that sends it: the
    stamp is when it was grabbed."""
    cap = _camera(camera_file, grabThread=True, grabQueue=N + 1)   # keeps every frame
    assert cap.source.finished.wait(10)                 # the whole file is grabbed
    grabbed_by = time.time_ns()
    assert cap.execute() == bvs.Status.OK
    assert cap.out1.stamp <= grabbed_by
    cap.teardown()


def test_slow_round_drops_are_counted_and_reported(camera_file, caplog):
    """A fake slow round: nothing is read until the grab thread has grabbed the whole
    'device'. Only the newest frame is kept; the other N - 1 are dropped, counted and
    reported, never delivered stale."""
    cap = _camera(camera_file, grabThread=True, grabQueue=1)
    assert isinstance(cap.source.source, Prefetcher)
    assert cap.source.finished.wait(10)
    with caplog.at_level(logging.WARNING, logger="bvs.cap"):
        assert cap.execute() == bvs.Status.OK
    assert _frame_number(cap.out1.value) == N - 1 and cap.outFrame.value == N - 1
    assert cap.dropped == N - 1
    assert any(f"dropped {N - 1} camera frame(s) ({N - 1} in all, {N} grabbed)" in r.message
               for r in caplog.records)
    assert cap.execute() == bvs.Status.SHUTDOWN
    cap.teardown()


@pytest.mark.parametrize("queue", [1, 3])
def test_every_grabbed_frame_is_delivered_or_counted(camera_file, queue):
    """Whatever the thread timing: frames come in grab order, and the gaps between the
    delivered frame numbers are exactly the drops counted."""
    cap = _camera(camera_file, grabThread=True, grabQueue=queue)
    got = []
    while (status := cap.execute()) != bvs.Status.SHUTDOWN:
        assert status == bvs.Status.OK
        k = cap.outFrame.value
        assert _frame_number(cap.out1.value) == k
        np.testing.assert_array_equal(cap.out2.value, _views(k)[1])
        got.append(k)
        time.sleep(0.005)                               # a slow round
    cap.teardown()
    assert got == sorted(set(got))
    assert len(got) + cap.dropped == N
    assert sum(b - a - 1 for a, b in zip([-1] + got, got)) == cap.dropped


def test_without_grab_thread_nothing_is_dropped(camera_file):
    cap = _camera(camera_file)
    got = []
    while cap.execute() == bvs.Status.OK:
        got.append(cap.outFrame.value)
        time.sleep(0.002)
    cap.teardown()
    assert got == list(range(N)) and cap.dropped == 0
