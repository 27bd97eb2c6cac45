"""A sink that prints what it receives (bundled example)."""

import sys

import bvs


class Printer(bvs.Module):
    """Print ``prefix`` and each new value on standard output."""

    inValue = bvs.Input(object, name="in", doc="anything printable")
    prefix = bvs.Option(str, "", "text printed before each value")

    def setup(self) -> None:
        self.received: list = []

    def execute(self) -> bvs.Status:
        value = self.inValue.receive()
        if value is None:
            return bvs.Status.NOINPUT
        self.received.append(value)
        print(f"{self.prefix}{value}", file=sys.stdout, flush=True)
        return bvs.Status.OK
