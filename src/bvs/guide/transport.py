"""Transports of the haptic protocol lines: UDP datagrams or a serial port (pyserial)."""

from __future__ import annotations

import socket

from ..errors import BVSError

__all__ = ["SerialTransport", "UdpTransport", "open_transport", "parse_address"]


def parse_address(address: str, default_port: int = 5005) -> tuple[str, int]:
    """``"host:port"`` (or ``"host"``) to ``(host, port)``.

    Examples
    --------
    >>> parse_address("127.0.0.1:6000"), parse_address("belt.local")
    (('127.0.0.1', 6000), ('belt.local', 5005))
    """
    host, sep, port = address.rpartition(":")
    if not sep:
        return address, default_port
    try:
        return host, int(port)
    except ValueError:
        raise BVSError(f"haptic: address {address!r} must be host:port") from None


class UdpTransport:
    """Each line as one UDP datagram to ``(host, port)``."""

    def __init__(self, host: str, port: int) -> None:
        self.address = (host, int(port))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, line: bytes) -> None:
        try:
            self.sock.sendto(line, self.address)
        except OSError as e:
            raise BVSError(f"haptic: cannot send to udp {self.address[0]}:{self.address[1]} "
                           f"({e.strerror or e})") from None

    def close(self) -> None:
        self.sock.close()


class SerialTransport:
    """The lines written to a serial port, e.g. ``/dev/ttyUSB0`` at 115200 8N1."""

    def __init__(self, port: str, baudrate: int = 115200) -> None:
        import serial  # noqa: PLC0415 - only this transport needs pyserial

        try:
            self.port = serial.serial_for_url(port, baudrate=baudrate, timeout=0,
                                              write_timeout=1.0)
        except (serial.SerialException, ValueError) as e:
            raise BVSError(f"haptic: cannot open serial port {port!r} ({e})") from None
        self.name = port

    def send(self, line: bytes) -> None:
        import serial  # noqa: PLC0415

        try:
            self.port.write(line)
            self.port.flush()
        except serial.SerialException as e:
            raise BVSError(f"haptic: cannot write to serial port {self.name!r} ({e})") from None

    def close(self) -> None:
        self.port.close()


def open_transport(kind: str, address: str, baudrate: int = 115200):
    """``kind`` ``"udp"`` (address ``host:port``), ``"serial"`` (address = port) or ``"none"``."""
    if kind == "none":
        return None
    if kind == "udp":
        return UdpTransport(*parse_address(address))
    if kind == "serial":
        if not address:
            raise BVSError("haptic: the serial transport needs a port, e.g. /dev/ttyUSB0")
        return SerialTransport(address, baudrate)
    raise BVSError(f"haptic: transport must be none, udp or serial, got {kind!r}")
