"""Haptic frames: the actuator facing the obstacle is strongest; the protocol bytes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bvs.errors import BVSError
from bvs.guide.haptic import (
    LEVEL_FAR,
    LEVEL_NEAR,
    HapticFrame,
    actuator_bearings,
    decode_frame,
    encode_frame,
    intensities,
    render_strip,
)
from tests.guide.helpers import make_advice


@pytest.mark.parametrize("bearing", [-90.0, -44.0, -10.0, 0.0, 20.0, 46.0, 135.0])
def test_actuator_facing_the_obstacle_is_strongest(bearing):
    a = make_advice(2.0, obstacles=[(bearing, 1.2, 0.3)])
    i = intensities(a, "belt", 8)
    facing = int(np.argmin(np.abs((actuator_bearings("belt", 8) - bearing + 180) % 360 - 180)))
    assert i[facing] == LEVEL_NEAR
    assert all(v < i[facing] for k, v in enumerate(i) if k != facing)


def test_levels_distance_and_width():
    far = intensities(make_advice(5.0, obstacles=[(0.0, 2.5, 0.2)]))
    assert far.tolist() == [LEVEL_FAR, 0, 0, 0, 0, 0, 0, 0]
    assert intensities(make_advice(5.0, obstacles=[(0.0, 4.0, 0.2)])).max() == 0  # not yet
    wide = intensities(make_advice(1.0, obstacles=[(0.0, 1.0, 3.0)]))   # a wall
    assert wide.tolist() == [LEVEL_NEAR, 128, 0, 0, 0, 0, 0, 128]   # ±56 degrees: half level
    both = intensities(make_advice(1.0, obstacles=[(-90.0, 1.0, 0.2), (90.0, 2.0, 0.2)]))
    assert both[6] == LEVEL_NEAR and both[2] == LEVEL_FAR


def test_band_of_three():
    assert intensities(make_advice(1.0, obstacles=[(40.0, 1.0, 0.1)]), "band").tolist() == \
        [0, 0, LEVEL_NEAR]
    assert intensities(make_advice(1.0, obstacles=[(-5.0, 1.0, 0.1)]), "band").tolist() == \
        [0, LEVEL_NEAR, 0]
    assert intensities(make_advice(1.0, obstacles=[(120.0, 1.0, 0.1)]), "band").max() == 0


def test_protocol_line_matches_the_documentation():
    a = make_advice(1.0, obstacles=[(0.0, 1.0, 0.2)])
    line = encode_frame(HapticFrame.from_advice(a, 7, 0.4666666, "belt", 8))
    assert line == (b'{"v":1,"seq":7,"t":0.467,"layout":"belt","n":8,'
                    b'"i":[255,0,0,0,0,0,0,0],"stop":true}\n')
    assert line.count(b"\n") == 1 and b" " not in line
    obj = json.loads(line)
    assert list(obj) == ["v", "seq", "t", "layout", "n", "i", "stop"]
    assert decode_frame(line) == HapticFrame(7, 0.467, "belt", (255, 0, 0, 0, 0, 0, 0, 0), True)


@pytest.mark.parametrize("line", [b"{", b'{"v":2,"seq":0,"t":0,"layout":"belt","n":1,"i":[0],'
                                  b'"stop":false}', b'{"v":1,"seq":0,"t":0,"layout":"belt",'
                                  b'"n":2,"i":[0],"stop":false}'])
def test_malformed_lines_are_rejected(line):
    with pytest.raises(BVSError, match="haptic frame"):
        decode_frame(line)


def test_simulator_strip():
    f = HapticFrame(0, 0.0, "belt", (255, 0, 0, 0, 0, 0, 0, 80), True)
    img = render_strip(f)
    assert img.shape == (86, 8 * 64, 3) and img.dtype == np.uint8
    order = np.argsort(actuator_bearings("belt", 8), kind="stable")
    centres = [img[34, col * 64 + 32].astype(int).sum() for col in range(8)]
    front = int(np.nonzero(order == 0)[0][0])
    left = int(np.nonzero(order == 7)[0][0])
    assert centres[front] > centres[left] > max(c for i, c in enumerate(centres)
                                                if i not in (front, left))
    assert tuple(img[0, 0]) == (0, 0, 255)                  # red frame: stop
    assert tuple(render_strip(HapticFrame(0, 0.0, "band", (0, 0, 0), False))[0, 0]) != \
        (0, 0, 255)


def test_bad_layout():
    with pytest.raises(BVSError, match="layout"):
        actuator_bearings("hat")
