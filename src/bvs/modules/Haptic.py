"""Haptic: vibration frames for an actuator belt or band (issue 12).

A thin adapter over :mod:`bvs.guide.haptic` (the protocol is documented there and in
docs/guidance.md) and :mod:`bvs.guide.transport`::

    belt(Haptic).inAdvice(guide.outAdvice)

Each advice becomes one JSON line, sent over ``transport`` (``udp`` to ``address``
host:port, ``serial`` to the port ``address``, or ``none``), and on ``outFrame``. The
visual simulator draws each frame as a strip (``out1``) and writes it as
``pngDirectory/haptic_NNNNN.png`` when that option is set.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

import bvs
from bvs.errors import BVSError
from bvs.guide import Advice
from bvs.guide.haptic import LAYOUTS, HapticFrame, encode_frame, render_strip
from bvs.guide.transport import open_transport
from bvs.modules._advice import AdviceModule


class Haptic(AdviceModule):
    """Per-actuator vibration from the obstacles, as protocol lines (UDP, serial)."""

    outFrame = bvs.Output(bytes, doc="the protocol line of this frame (JSON, newline)")
    out1 = bvs.Output(np.ndarray, doc="BGR strip of the actuators (the visual simulator)")

    layout = bvs.Option(str, "belt", "belt (actuators around the waist) or band (3)",
                        choices=LAYOUTS, mutable=False)
    actuators = bvs.Option(int, 8, "actuators of the belt", min=1, max=64, mutable=False)
    alertDistance = bvs.Option(float, 3.0, "obstacles nearer than this vibrate (m)", min=0.0)
    transport = bvs.Option(str, "none", "none, udp or serial", choices=("none", "udp",
                           "serial"), mutable=False)
    address = bvs.Option(str, "", "udp host:port (empty: 127.0.0.1:5005), or the serial "
                         "port (/dev/ttyUSB0)", mutable=False)
    baudrate = bvs.Option(int, 115200, "serial baud rate", min=300, mutable=False)
    frameRate = bvs.Option(float, 15.0, "frames per second: the clock of the frames",
                           min=0.1, mutable=False)
    pngDirectory = bvs.Option(str, "", "folder for the simulator's PNG strip per frame",
                              mutable=False, path=True)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.link = None
        self.seq = 0
        self.frame: HapticFrame | None = None

    def setup(self) -> None:
        super().setup()
        address = self.address or ("127.0.0.1:5005" if self.transport == "udp" else "")
        self.link = open_transport(self.transport, address, self.baudrate)
        if self.pngDirectory:
            try:
                Path(self.pngDirectory).mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise BVSError(f"module {self.id!r} (Haptic): pngDirectory "
                               f"{self.pngDirectory}: {e.strerror or e}") from None

    @property
    def n(self) -> int:
        return 3 if self.layout == "band" else self.actuators

    def advise(self, advice: Advice):
        self.frame = HapticFrame.from_advice(advice, self.seq, self.seq / self.frameRate,
                                             self.layout, self.n, self.alertDistance)
        self.seq += 1
        line = encode_frame(self.frame)
        if self.link is not None:
            self.link.send(line)
        self.outFrame.send(line)
        if self.out1.active or self.pngDirectory:
            strip = render_strip(self.frame)
            if self.pngDirectory:
                path = Path(self.pngDirectory) / f"haptic_{self.frame.seq:05d}.png"
                if not cv2.imwrite(str(path), strip):
                    return self.fail(f"{path}: cannot write the simulator image")
            if self.out1.active:
                self.out1.send(strip)
        return bvs.Status.OK

    def teardown(self) -> None:
        if self.link is not None:
            self.link.close()
            self.link = None
