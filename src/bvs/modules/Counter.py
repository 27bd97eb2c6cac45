"""A counter source: the smallest useful module (bundled example)."""

import bvs


class Counter(bvs.Module):
    """Send ``start``, ``start + step``, ... on ``out``; SHUTDOWN after ``limit`` values."""

    out = bvs.Output(int, doc="the current count")
    start = bvs.Option(int, 0, "first value")
    step = bvs.Option(int, 1, "increment per round")
    limit = bvs.Option(int, 0, "number of values before SHUTDOWN (0: endless)", min=0)

    def setup(self) -> None:
        self.count = 0

    def execute(self) -> bvs.Status:
        if self.limit and self.count >= self.limit:
            return bvs.Status.SHUTDOWN
        self.out.send(self.start + self.count * self.step)
        self.count += 1
        return bvs.Status.OK
