"""The rectified left camera of a stereo rig: what turns a disparity into metres."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..calib.calibfile import open_calibration
from ..errors import BVSError

__all__ = ["Camera"]


@dataclass(frozen=True)
class Camera:
    """Pinhole model of the rectified left camera.

    A pixel ``(u, v)`` with disparity ``d > 0`` lies at depth ``Z = f·B/d`` and at
    ``X = (u - cx)·Z/f``, ``Y = (v - cy)·Z/f`` (camera frame: x right, y down, z forward).

    Parameters
    ----------
    focal_px : float
        Focal length of the rectified pair in pixels (``P1[0, 0]``).
    baseline_m : float
        Distance between the camera centres in metres.
    cx, cy : float
        Principal point of the rectified left camera in pixels.
    image_size : (width, height), optional
        The image size the numbers are for (read from calibration files), so that a map
        of another size can be matched with :meth:`for_width`.

    Examples
    --------
    >>> cam = Camera(800.0, 0.12, 513.5, 383.5)
    >>> cam.depth(48.0)
    2.0
    """

    focal_px: float
    baseline_m: float
    cx: float
    cy: float
    image_size: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if not (self.focal_px > 0 and self.baseline_m > 0):
            raise BVSError(f"camera: focal_px ({self.focal_px}) and baseline_m "
                           f"({self.baseline_m}) must be positive")

    def depth(self, disparity: float) -> float:
        """Depth ``Z = f·B/d`` in metres of a disparity in pixels."""
        return float(self.focal_px * self.baseline_m / disparity)

    def scaled(self, factor: float) -> Camera:
        """The same rig for images resized by ``factor`` (0.5: half resolution)."""
        size = None if self.image_size is None else (
            int(round(self.image_size[0] * factor)), int(round(self.image_size[1] * factor)))
        return Camera(self.focal_px * factor, self.baseline_m,
                      (self.cx + 0.5) * factor - 0.5, (self.cy + 0.5) * factor - 0.5, size)

    def for_width(self, width: int) -> Camera:
        """The camera for maps ``width`` pixels wide (itself when the size is unknown or
        the same), e.g. the disparities of StereoELAS with ``scalingFactor = 0.5``.

        Examples
        --------
        >>> Camera(800.0, 0.12, 513.5, 383.5, (1028, 768)).for_width(514).focal_px
        400.0
        """
        if self.image_size is None or width == self.image_size[0]:
            return self
        return self.scaled(width / self.image_size[0])

    @classmethod
    def from_calibration(cls, path: str | os.PathLike) -> Camera:
        """Read the rectified left camera from a calibration file.

        Reads the files of :mod:`bvs.calib.calibfile` (CalibrationCV) and the ``calib.yml``
        of ``bvs sim``: focal length and principal point from ``P1``, baseline
        ``-P2[0,3] / P2[0,0]`` (or ``|T|`` when ``P2`` has no translation). A file with only
        the simple keys ``fx, cx, cy, baseline`` is accepted too.

        Raises
        ------
        BVSError
            When the file is missing or unreadable, or holds neither ``P1``/``P2`` nor the
            simple keys (the message names the file and the key).
        """
        path = os.fspath(path)
        with open_calibration(path) as fs:
            def mat(key):
                node = fs.getNode(key)
                return None if node.empty() or node.isNone() else node.mat()

            def real(key):
                node = fs.getNode(key)
                return None if node.empty() or node.isNone() else float(node.real())

            P1, P2, T = mat("P1"), mat("P2"), mat("T")
            size = mat("image_size")
            if size is not None and np.asarray(size).size == 2:
                size = tuple(int(v) for v in np.asarray(size).ravel())
            else:
                w, h = real("image_width"), real("image_height")
                size = (int(w), int(h)) if w and h else None
            if P1 is not None and P2 is not None and np.asarray(P1).shape == (3, 4):
                P1, P2 = np.asarray(P1, float), np.asarray(P2, float)
                f, cx, cy = P1[0, 0], P1[0, 2], P1[1, 2]
                baseline = -P2[0, 3] / P2[0, 0] if P2[0, 0] else 0.0
                if baseline <= 0 and T is not None:
                    baseline = float(np.linalg.norm(np.asarray(T, float)))
                return cls(float(f), abs(float(baseline)), float(cx), float(cy), size)
            simple = {k: real(k) for k in ("fx", "cx", "cy", "baseline")}
            missing = [k for k, v in simple.items() if v is None]
            if missing:
                raise BVSError(f"{path}: calibration file lacks key 'P1'/'P2' "
                               f"(or the simple key '{missing[0]}')")
            return cls(simple["fx"], simple["baseline"], simple["cx"], simple["cy"], size)
