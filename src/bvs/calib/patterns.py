"""Calibration patterns: object points, detection, two-stage (half/full resolution) detection.

Pattern kinds and the meaning of ``grid = (gridX, gridY)`` and ``spacing`` (metres):

- ``chessboard``: ``gridX x gridY`` inner corners, square edge ``spacing``
  (``cv2.findChessboardCorners`` + ``cv2.cornerSubPix``);
- ``circles``: symmetric grid of ``gridX x gridY`` dark circles, centre distance ``spacing``;
- ``acircles``: asymmetric grid with ``gridX`` circles per row and ``gridY`` rows; circle
  ``(i, j)`` (row ``i``) is at ``((2 j + i mod 2) s, i s)`` with ``s = spacing`` — the
  object layout of the OpenCV calibration sample (``cv2.findCirclesGrid``);
- ``charuco``: a ChArUco board of ``gridX x gridY`` squares (edge ``spacing``, markers
  ``0.75 spacing``), ``(gridX - 1)(gridY - 1)`` inner corners that may be partly visible
  (``cv2.aruco.CharucoDetector``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import cv2
import numpy as np

from ..errors import BVSError

__all__ = ["PATTERNS", "Detection", "PatternSpec", "detect", "detect_two_stage",
           "render_pattern"]

PATTERNS = ("chessboard", "circles", "acircles", "charuco")


@dataclass(frozen=True)
class PatternSpec:
    """A calibration target.

    Examples
    --------
    >>> p = PatternSpec("chessboard", (9, 6), 0.025)
    >>> p.object_points().shape, round(float(p.object_points()[10, 0]), 6)
    ((54, 3), 0.025)
    """

    kind: str = "chessboard"
    grid: tuple[int, int] = (9, 6)
    spacing: float = 0.025
    dictionary: str = "DICT_5X5_100"
    marker_ratio: float = 0.75

    def __post_init__(self) -> None:
        if self.kind not in PATTERNS:
            raise BVSError(f"unknown calibration pattern {self.kind!r}; choose from "
                           f"{', '.join(PATTERNS)}")
        gx, gy = self.grid
        if gx < 2 or gy < 2:
            raise BVSError(f"pattern grid must be at least 2x2, not {gx}x{gy}")
        if self.spacing <= 0:
            raise BVSError(f"gridBlobSize must be positive, not {self.spacing}")
        if self.kind == "charuco" and not hasattr(cv2.aruco, self.dictionary):
            raise BVSError(f"unknown ArUco dictionary {self.dictionary!r}")

    @property
    def board(self):
        """The ``cv2.aruco.CharucoBoard`` (charuco only; cached per spec)."""
        return _charuco_board(self)

    def object_points(self) -> np.ndarray:
        """All pattern points ``(N, 3)`` float32 in metres, z = 0, detection order."""
        gx, gy = self.grid
        s = self.spacing
        if self.kind == "charuco":
            return np.asarray(self.board.getChessboardCorners(), np.float32).reshape(-1, 3)
        i, j = np.mgrid[0:gy, 0:gx]          # i: row, j: column
        if self.kind == "acircles":
            x, y = (2 * j + i % 2) * s, i * s
        else:
            x, y = j * s, i * s
        return np.stack([x.ravel(), y.ravel(), np.zeros(gx * gy)], 1).astype(np.float32)

    @property
    def size(self) -> tuple[float, float]:
        """Extent of the pattern points (width, height) in metres."""
        p = self.object_points()
        return float(p[:, 0].max()), float(p[:, 1].max())


_BOARDS: dict[PatternSpec, object] = {}


def _charuco_board(spec: PatternSpec):
    if spec not in _BOARDS:
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
        _BOARDS[spec] = cv2.aruco.CharucoBoard(spec.grid, spec.spacing,
                                               spec.spacing * spec.marker_ratio, d)
    return _BOARDS[spec]


@dataclass
class Detection:
    """Pattern points found in one image.

    ``image_points`` (N, 2) float32 pixels, ``object_points`` (N, 3) float32 metres,
    ``ids`` (N,) int point indices into :meth:`PatternSpec.object_points` (all of them,
    in order, for the full grids; a subset for a partly visible ChArUco board).
    """

    image_points: np.ndarray
    object_points: np.ndarray
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    @cached_property
    def centre(self) -> tuple[float, float]:
        """Mean of the image points (the "pattern centre" of the calibration guide)."""
        c = self.image_points.reshape(-1, 2).mean(0)
        return float(c[0]), float(c[1])

    def __len__(self) -> int:
        return len(self.image_points)

    def scaled(self, f: float) -> Detection:
        return Detection(self.image_points * np.float32(f), self.object_points, self.ids)


def _gray(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    return img


def _canonical(pts: np.ndarray) -> np.ndarray:
    """Resolve the 180-degree ambiguity of point-symmetric grids: the first point is the
    one nearer the image's top-left (smaller ``x + y``), so both cameras of a stereo shot
    (and different detectors) number the points alike."""
    if pts[0, 0] + pts[0, 1] > pts[-1, 0] + pts[-1, 1]:
        return np.ascontiguousarray(pts[::-1])
    return pts


def detect(image: np.ndarray, spec: PatternSpec, fast: bool = False,
           refine: bool = True) -> Detection | None:
    """Find ``spec`` in ``image``; ``None`` when not (fully, for grids) visible.

    Chessboards: ``cv2.findChessboardCornersSB`` (falling back to the classic
    detector), or with ``fast`` (the live
    half-resolution pass) the classic ``cv2.findChessboardCorners`` with
    ``CALIB_CB_FAST_CHECK``; both refined by ``cv2.cornerSubPix`` when ``refine``.
    """
    gray = _gray(np.asarray(image))
    gx, gy = spec.grid
    objp = spec.object_points()
    if spec.kind == "chessboard":
        if fast:
            flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | \
                cv2.CALIB_CB_FAST_CHECK
            ok, pts = cv2.findChessboardCorners(gray, (gx, gy), flags=flags)
        else:
            ok, pts = cv2.findChessboardCornersSB(gray, (gx, gy),
                                                  flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
            if not ok:  # the classic detector finds some boards SB misses
                flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
                ok, pts = cv2.findChessboardCorners(gray, (gx, gy), flags=flags)
        if not ok:
            return None
        pts = pts.reshape(-1, 2)
        if refine:
            d = np.linalg.norm(np.diff(pts.reshape(gy, gx, 2), axis=1), axis=2).min()
            win = int(max(2, min(5, d / 3)))
            crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.001)
            pts = cv2.cornerSubPix(gray, pts.reshape(-1, 1, 2).copy(), (win, win), (-1, -1),
                                   crit).reshape(-1, 2)
        return Detection(_canonical(pts).astype(np.float32), objp, np.arange(len(objp)))
    if spec.kind in ("circles", "acircles"):
        flags = cv2.CALIB_CB_SYMMETRIC_GRID if spec.kind == "circles" else \
            cv2.CALIB_CB_ASYMMETRIC_GRID
        ok, pts = cv2.findCirclesGrid(gray, (gx, gy), flags=flags)
        if not ok:
            return None
        pts = pts.reshape(-1, 2)
        if spec.kind == "circles":
            pts = _canonical(pts)
        return Detection(pts.astype(np.float32), objp, np.arange(len(objp)))
    det = cv2.aruco.CharucoDetector(spec.board)
    corners, ids, _, _ = det.detectBoard(gray)
    if ids is None or len(ids) < 6:
        return None
    ids = ids.ravel().astype(int)
    return Detection(corners.reshape(-1, 2).astype(np.float32), objp[ids], ids)


def detect_two_stage(image: np.ndarray, spec: PatternSpec, factor: float = 0.5,
                     tolerance: float = 0.05) -> Detection | None:
    """Live detection: a fast pass on a downscaled copy, confirmed at full resolution.

    The pattern is first searched in ``cv2.resize(image, factor)`` (cheap, rejects most
    frames). Only when found there, it is detected again at full resolution; the shot is
    accepted when both agree (same points; centres within ``tolerance`` of the image
    diagonal). Returns the full-resolution detection or ``None``.
    """
    if factor < 1.0:
        small = cv2.resize(np.asarray(image), None, fx=factor, fy=factor,
                           interpolation=cv2.INTER_AREA)
        quick = detect(small, spec, fast=True, refine=False)
        if quick is None:
            return None
    else:
        quick = None
    full = detect(image, spec)
    if full is None:
        return None
    if quick is not None:
        h, w = image.shape[:2]
        qc = np.array(quick.centre) / factor
        if np.hypot(*(qc - np.array(full.centre))) > tolerance * np.hypot(w, h):
            return None
    return full


def render_pattern(spec: PatternSpec, px_per_m: float, margin: float = 1.0) -> tuple[
        np.ndarray, np.ndarray]:
    """Draw the pattern as a flat uint8 image, for printing or for synthetic tests.

    Returns ``(image, A)`` where ``A`` (3x3) maps pattern coordinates (metres, z = 0) to
    pixels of the image: ``[u, v, 1]^T = A [x, y, 1]^T``. ``margin`` is the white border
    in units of ``spacing`` around the outermost points.
    """
    s = spec.spacing
    if spec.kind == "charuco":
        gx, gy = spec.grid
        w, h = int(round(gx * s * px_per_m)), int(round(gy * s * px_per_m))
        m = int(round(margin * s * px_per_m))
        img = spec.board.generateImage((w, h), marginSize=0, borderBits=1)
        img = cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=255)
        # generateImage puts square edges on pixel boundaries (pixel centres are integers)
        A = np.array([[px_per_m, 0, m - 0.5], [0, px_per_m, m - 0.5], [0, 0, 1]], float)
        return img, A
    pw, ph = spec.size
    off = (margin + 1) * s
    W, H = int(round((pw + 2 * off) * px_per_m)), int(round((ph + 2 * off) * px_per_m))
    img = np.full((H, W), 255, np.uint8)
    A = np.array([[px_per_m, 0, off * px_per_m], [0, px_per_m, off * px_per_m], [0, 0, 1]])
    sh = 4  # sub-pixel drawing precision: 2^4
    if spec.kind == "chessboard":
        gx, gy = spec.grid
        for i in range(-1, gy):
            for j in range(-1, gx):
                if (i + j) % 2 == 0:
                    x0, y0 = (off + j * s) * px_per_m, (off + i * s) * px_per_m
                    x1, y1 = x0 + s * px_per_m, y0 + s * px_per_m
                    pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
                    cv2.fillConvexPoly(img, np.round(pts * (1 << sh)).astype(np.int32), 0,
                                       cv2.LINE_AA, sh)
    else:
        r = (0.35 if spec.kind == "circles" else 0.5) * s * px_per_m
        for x, y, _ in spec.object_points():
            c = (np.array([x, y]) + off) * px_per_m
            cv2.circle(img, tuple(np.round(c * (1 << sh)).astype(int)), int(r * (1 << sh)), 0,
                       -1, cv2.LINE_AA, sh)
    return img, A
