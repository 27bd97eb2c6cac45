"""A transform: multiply what arrives by a factor (bundled example)."""

import bvs


class Multiply(bvs.Module):
    """``out = inValue * factor`` for every new value."""

    inValue = bvs.Input(object, doc="a number (or an array)")
    out = bvs.Output(object, doc="the product")
    factor = bvs.Option(float, 2.0, "multiplier")

    def execute(self) -> bvs.Status:
        value = self.inValue.receive()
        if value is None:
            return bvs.Status.NOINPUT
        result = value * self.factor
        if isinstance(result, float) and result.is_integer():
            result = int(result)
        self.out.send(result)
        return bvs.Status.OK
