"""Haptic module: protocol lines over UDP, the simulator strip per frame."""

from __future__ import annotations

import socket

import cv2
import pytest

import bvs
from bvs.errors import BVSError
from bvs.guide.haptic import LEVEL_NEAR, decode_frame, encode_frame
from bvs.modules.Haptic import Haptic
from bvs.testing import feed, listen
from tests.guide.helpers import make_advice


def test_haptic_over_udp_with_simulator_pngs(tmp_path):
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5)
    m = Haptic("belt", transport="udp", address=f"127.0.0.1:{rx.getsockname()[1]}",
               pngDirectory=str(tmp_path / "sim"))
    m.setup()
    src = feed(m, "inAdvice")
    strip = listen(m, "out1")
    advices = [make_advice(5.0), make_advice(2.0, obstacles=[(90.0, 2.0, 0.3)]),
               make_advice(1.0, obstacles=[(-45.0, 1.0, 0.3)])]
    try:
        for a in advices:
            src.send(a)
            assert m.execute() == bvs.Status.OK
            assert strip.receive().shape == (86, 8 * 64, 3)
        got = [rx.recvfrom(4096)[0] for _ in advices]
    finally:
        m.teardown()
        rx.close()
    frames = [decode_frame(g) for g in got]
    assert [f.seq for f in frames] == [0, 1, 2]
    assert [f.t for f in frames] == [0.0, 0.067, 0.133]
    assert max(frames[0].intensities) == 0 and not frames[0].stop
    assert frames[1].intensities.index(max(frames[1].intensities)) == 2      # right, 90 deg
    assert frames[2].intensities[7] == LEVEL_NEAR and frames[2].stop         # front left
    assert got[-1] == encode_frame(frames[2]) == m.outFrame.value
    pngs = sorted((tmp_path / "sim").glob("haptic_*.png"))
    assert [p.name for p in pngs] == ["haptic_00000.png", "haptic_00001.png",
                                      "haptic_00002.png"]
    assert cv2.imread(str(pngs[-1]))[0, 0].tolist() == [0, 0, 255]          # stop frame


def test_haptic_band_and_errors():
    m = Haptic("band", layout="band")
    feed(m, "inAdvice", make_advice(1.0, obstacles=[(30.0, 1.0, 0.2)]))
    m.execute()
    assert decode_frame(m.outFrame.value).intensities == (0, 0, LEVEL_NEAR)
    with pytest.raises(BVSError, match="serial transport needs a port"):
        Haptic("h", transport="serial").setup()
    with pytest.raises(bvs.ConfigError, match="transport"):
        Haptic("h", transport="pigeon")
