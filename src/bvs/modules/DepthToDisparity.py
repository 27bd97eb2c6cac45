"""Depth map (metres) to disparity (pixels), for depth cameras feeding the ground
detector: ``d = f * B / Z`` with the focal length ``f`` in pixels and a (virtual)
stereo baseline ``B`` in metres."""

from __future__ import annotations

import numpy as np

import bvs
from bvs.errors import ModuleConfigError


def depth_to_disparity(depth: np.ndarray, focal_length: float, baseline: float,
                       invalid: float = -10.0) -> np.ndarray:
    """Disparity of a pinhole stereo pair with baseline ``baseline`` seeing ``depth``.

    ``d = f * B / Z`` (the stereo triangulation relation, thesis eq. 2.1 solved for
    the disparity); pixels with no depth (``Z <= 0``, NaN or infinite) get
    ``invalid`` (ELAS marks invalid disparities -10).

    Examples
    --------
    >>> depth_to_disparity(np.array([[2.0, 0.0, np.nan]]), 500.0, 0.1).tolist()
    [[25.0, -10.0, -10.0]]
    """
    z = np.asarray(depth, dtype=np.float32)
    ok = np.isfinite(z) & (z > 0)
    out = np.full(z.shape, invalid, np.float32)
    np.divide(np.float32(focal_length * baseline), z, out=out, where=ok)
    return out


class DepthToDisparity(bvs.Module):
    """Turn a depth map (float metres, e.g. a replayed ROS 2 depth image) into disparity."""

    inDepth = bvs.Input(np.ndarray, name="in", doc="depth map in metres (<= 0 or NaN: none)")
    out = bvs.Output(np.ndarray, doc="disparity in pixels (float32, invalid < 0)")
    focalLength = bvs.Option(float, 0.0, "focal length in pixels (of the depth image)", min=0.0)
    baseline = bvs.Option(float, 0.12, "stereo baseline in metres (a virtual one for depth "
                          "cameras)", min=0.0)
    invalid = bvs.Option(float, -10.0, "disparity of pixels without depth")

    def setup(self) -> None:
        if self.focalLength <= 0:
            raise ModuleConfigError(self.id, "focalLength", "must be > 0 (the depth camera's "
                                    "focal length in pixels)")

    def execute(self) -> bvs.Status:
        depth = self.inDepth.receive()
        if depth is None:
            return bvs.Status.NOINPUT
        self.out.send(depth_to_disparity(depth, self.focalLength, self.baseline, self.invalid))
        return bvs.Status.OK
