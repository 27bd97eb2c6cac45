"""The protocol lines over a loopback UDP socket and a pseudo-terminal (serial)."""

from __future__ import annotations

import os
import select
import socket
import tty

import pytest

from bvs.errors import BVSError
from bvs.guide.haptic import HapticFrame, decode_frame, encode_frame
from bvs.guide.transport import SerialTransport, UdpTransport, open_transport, parse_address
from tests.guide.helpers import make_advice

FRAMES = [HapticFrame.from_advice(make_advice(d, obstacles=[(b, d, 0.3)]), i, i / 15)
          for i, (b, d) in enumerate([(0.0, 1.0), (-45.0, 2.0), (90.0, 2.9), (0.0, 5.0)])]


def test_udp_datagrams_are_the_protocol_lines():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5)
    tx = UdpTransport("127.0.0.1", rx.getsockname()[1])
    try:
        for f in FRAMES:
            tx.send(encode_frame(f))
        got = [rx.recvfrom(4096)[0] for _ in FRAMES]
    finally:
        tx.close()
        rx.close()
    assert got == [encode_frame(f) for f in FRAMES]
    assert [decode_frame(g) for g in got] == FRAMES


def test_serial_lines_through_a_pseudo_terminal():
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        tx = SerialTransport(os.ttyname(slave), 115200)
        for f in FRAMES:
            tx.send(encode_frame(f))
        want = b"".join(encode_frame(f) for f in FRAMES)
        data = b""
        while len(data) < len(want):
            ready, _, _ = select.select([master], [], [], 5)
            assert ready, f"serial: got only {data!r}"
            data += os.read(master, 4096)
        tx.close()
    finally:
        os.close(master)
        os.close(slave)
    assert data == want
    assert [decode_frame(x) for x in data.splitlines()] == FRAMES


def test_open_transport_and_errors(tmp_path):
    assert open_transport("none", "") is None
    assert parse_address("10.0.0.2:7000") == ("10.0.0.2", 7000)
    with pytest.raises(BVSError, match="host:port"):
        parse_address("host:port")
    with pytest.raises(BVSError, match="cannot open serial port"):
        open_transport("serial", str(tmp_path / "no-such-tty"))
    with pytest.raises(BVSError, match="needs a port"):
        open_transport("serial", "")
    with pytest.raises(BVSError, match="none, udp or serial"):
        open_transport("carrier-pigeon", "")
