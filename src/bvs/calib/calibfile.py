"""Stereo calibration files: an OpenCV FileStorage YAML with documented keys.

Keys (all required on load; extra keys such as ``fx`` or ``baseline`` are ignored):

============== ======= ==========================================================
key            shape   meaning
============== ======= ==========================================================
image_size     1x2 int image ``[width, height]`` the calibration is valid for
camera_matrix_1 3x3    intrinsics K of camera 1 (left)
dist_coeffs_1  1xN     distortion of camera 1 (OpenCV model; 1x4 for fisheye)
camera_matrix_2 3x3    intrinsics of camera 2 (right)
dist_coeffs_2  1xN     distortion of camera 2
R, T           3x3,3x1 pose of camera 2 relative to camera 1 (x2 = R x1 + T)
E, F           3x3     essential and fundamental matrix
R1, R2         3x3     rectifying rotations (``cv2.stereoRectify``)
P1, P2         3x4     projection matrices of the rectified cameras
Q              4x4     disparity-to-depth matrix
valid_roi_1/2  1x4 int valid rectified region ``[x, y, w, h]``
rms            float   RMS reprojection error of the stereo calibration (px)
fisheye        int     1 when the fisheye model was used, else 0
============== ======= ==========================================================

Single-camera calibrations use the same file with camera 2 = camera 1, R = I, T = 0.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import BVSError

__all__ = [
    "REQUIRED_KEYS", "StereoCalibration", "is_identity_map", "load_calibration",
    "open_calibration", "rectify_maps", "rectify_pair", "save_calibration",
]

_MATRIX_KEYS = (
    "camera_matrix_1", "dist_coeffs_1", "camera_matrix_2", "dist_coeffs_2",
    "R", "T", "E", "F", "R1", "R2", "P1", "P2", "Q",
)
REQUIRED_KEYS = ("image_size", *_MATRIX_KEYS, "valid_roi_1", "valid_roi_2", "rms", "fisheye")


def _eye(n: int = 3) -> np.ndarray:
    return np.eye(n, dtype=np.float64)


@dataclass
class StereoCalibration:
    """All results of a (stereo) calibration; see the module docstring for the keys.

    Examples
    --------
    >>> c = StereoCalibration.identity((64, 48), fx=50.0)
    >>> c.image_size, c.focal
    ((64, 48), 50.0)
    """

    image_size: tuple[int, int]
    camera_matrix_1: np.ndarray
    dist_coeffs_1: np.ndarray
    camera_matrix_2: np.ndarray
    dist_coeffs_2: np.ndarray
    R: np.ndarray = field(default_factory=_eye)
    T: np.ndarray = field(default_factory=lambda: np.zeros((3, 1)))
    E: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    F: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    R1: np.ndarray = field(default_factory=_eye)
    R2: np.ndarray = field(default_factory=_eye)
    P1: np.ndarray = field(default_factory=lambda: np.zeros((3, 4)))
    P2: np.ndarray = field(default_factory=lambda: np.zeros((3, 4)))
    Q: np.ndarray = field(default_factory=lambda: np.zeros((4, 4)))
    valid_roi_1: tuple[int, int, int, int] = (0, 0, 0, 0)
    valid_roi_2: tuple[int, int, int, int] = (0, 0, 0, 0)
    rms: float = 0.0
    fisheye: bool = False

    @property
    def baseline(self) -> float:
        """Distance between the camera centres, ``|T|``, in calibration units (metres)."""
        return float(np.linalg.norm(self.T))

    @property
    def focal(self) -> float:
        """Focal length of the rectified cameras, ``P1[0, 0]`` (pixels)."""
        return float(self.P1[0, 0])

    @classmethod
    def identity(cls, image_size: tuple[int, int], fx: float, baseline: float = 0.1,
                 cx: float | None = None, cy: float | None = None) -> StereoCalibration:
        """An already-rectified rig: R1 = R2 = I, P = K, zero distortion.

        Its rectification maps are the identity (used for synthetic data).
        """
        w, h = int(image_size[0]), int(image_size[1])
        cx = (w - 1) / 2.0 if cx is None else cx
        cy = (h - 1) / 2.0 if cy is None else cy
        K = np.array([[fx, 0, cx], [0, fx, cy], [0, 0, 1]], dtype=np.float64)
        T = np.array([[-baseline], [0.0], [0.0]])
        P1 = np.hstack([K, np.zeros((3, 1))])
        P2 = P1.copy()
        P2[0, 3] = -fx * baseline
        Q = np.array([[1, 0, 0, -cx], [0, 1, 0, -cy], [0, 0, 0, fx], [0, 0, 1 / baseline, 0]],
                     dtype=np.float64)
        tx = np.array([[0, -T[2, 0], T[1, 0]], [T[2, 0], 0, -T[0, 0]], [-T[1, 0], T[0, 0], 0]])
        E = tx.copy()
        Kinv = np.linalg.inv(K)
        F = Kinv.T @ E @ Kinv
        return cls((w, h), K, np.zeros((1, 5)), K.copy(), np.zeros((1, 5)), _eye(), T, E, F,
                   _eye(), _eye(), P1, P2, Q, (0, 0, w, h), (0, 0, w, h), 0.0, False)


def save_calibration(path: str | os.PathLike, calib: StereoCalibration) -> None:
    """Write ``calib`` as an OpenCV FileStorage YAML file with the keys of this module."""
    path = os.fspath(path)
    d = os.path.dirname(path)
    if d:
        os.makedirs(d, exist_ok=True)
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise BVSError(f"{path}: cannot open calibration file for writing")
    try:
        fs.write("image_size", np.array([list(calib.image_size)], dtype=np.int32))
        for k in _MATRIX_KEYS:
            fs.write(k, np.asarray(getattr(calib, k), dtype=np.float64))
        fs.write("valid_roi_1", np.array([list(calib.valid_roi_1)], dtype=np.int32))
        fs.write("valid_roi_2", np.array([list(calib.valid_roi_2)], dtype=np.int32))
        fs.write("rms", float(calib.rms))
        fs.write("fisheye", int(bool(calib.fisheye)))
    finally:
        fs.release()


@contextmanager
def open_calibration(path: str | os.PathLike) -> Iterator[cv2.FileStorage]:
    """Open a calibration file for reading; the storage is released on leaving the block.

    Raises
    ------
    BVSError
        When the file is missing, cannot be parsed or cannot be opened (the message names it).
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise BVSError(f"{path}: calibration file not found")
    try:
        fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    except cv2.error as e:
        raise BVSError(f"{path}: cannot parse calibration file ({e.err})") from None
    if not fs.isOpened():
        raise BVSError(f"{path}: cannot open calibration file")
    try:
        yield fs
    finally:
        fs.release()


def load_calibration(path: str | os.PathLike) -> StereoCalibration:
    """Read a calibration file written by :func:`save_calibration` (or the synthetic generator).

    Raises
    ------
    BVSError
        When the file is missing, unreadable, or lacks a required key (the message names both).
    """
    path = os.fspath(path)
    with open_calibration(path) as fs:
        vals = {}
        for k in REQUIRED_KEYS:
            node = fs.getNode(k)
            if node.empty() or node.isNone():
                raise BVSError(f"{path}: calibration file lacks key '{k}'")
            if k in ("rms", "fisheye"):
                vals[k] = node.real()
            elif node.isSeq():
                vals[k] = np.array([node.at(i).real() for i in range(node.size())])
            else:
                m = node.mat()
                if m is None:
                    raise BVSError(f"{path}: calibration key '{k}' is not a matrix")
                vals[k] = np.asarray(m, dtype=np.float64)
    size = vals["image_size"].ravel()
    if size.size != 2:
        raise BVSError(f"{path}: calibration key 'image_size' must hold [width, height]")
    mats = {k: vals[k] for k in _MATRIX_KEYS}
    mats["T"] = mats["T"].reshape(3, 1)
    return StereoCalibration(
        image_size=(int(size[0]), int(size[1])),
        valid_roi_1=tuple(int(v) for v in vals["valid_roi_1"].ravel()[:4]),
        valid_roi_2=tuple(int(v) for v in vals["valid_roi_2"].ravel()[:4]),
        rms=float(vals["rms"]), fisheye=bool(int(vals["fisheye"])), **mats,
    )


def rectify_maps(calib: StereoCalibration) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Remap arrays ``(map1x, map1y, map2x, map2y)`` (float32, shape ``(h, w)``) of both cameras.

    For each rectified pixel the map gives the source pixel:
    ``cv2.initUndistortRectifyMap(K_i, D_i, R_i, P_i[:, :3], size)`` (or the fisheye variant).
    With R1 = R2 = I, P = K and zero distortion this is the identity map.
    """
    size = tuple(int(v) for v in calib.image_size)
    out = []
    for K, D, R, P in ((calib.camera_matrix_1, calib.dist_coeffs_1, calib.R1, calib.P1),
                       (calib.camera_matrix_2, calib.dist_coeffs_2, calib.R2, calib.P2)):
        if calib.fisheye:
            mx, my = cv2.fisheye.initUndistortRectifyMap(
                K, np.asarray(D).ravel()[:4].reshape(4, 1), R, P[:, :3], size, cv2.CV_32FC1)
        else:
            mx, my = cv2.initUndistortRectifyMap(K, D, R, P[:, :3], size, cv2.CV_32FC1)
        out += [mx, my]
    return tuple(out)


#: Image types bilinear ``cv2.remap`` interpolates in, by their largest grey-level step.
_LEVELS = {np.dtype(np.uint8): 255, np.dtype(np.uint16): 65535, np.dtype(np.int16): 65535}


def is_identity_map(map_x: np.ndarray, map_y: np.ndarray, dtype=np.uint8) -> bool:
    """Whether bilinear ``cv2.remap`` with these maps returns ``dtype`` images unchanged.

    Bilinear interpolation at ``(x + ex, y + ey)`` moves a pixel by at most
    ``(|ex| + |ey|)`` times the largest step between neighbours (255 grey levels for
    8 bit, 65535 for 16 bit) and rounds to the nearest level, so with every entry within
    a fifth of a level of its own pixel (``0.2 / 255`` px for 8 bit; at most 1/64 px,
    for a remap that rounds coordinates to 1/32 px) the input comes back bit for bit.
    An already rectified camera (``R = I``, ``P = K``, no distortion) has such maps up
    to floating-point error, so rectifying its images can be skipped. Float images are
    never passed through (a ``NaN`` or ``inf`` neighbour spreads): False.

    Examples
    --------
    >>> mx, my = np.meshgrid(np.arange(4, dtype=np.float32), np.arange(3, dtype=np.float32))
    >>> is_identity_map(mx + 1e-6, my), is_identity_map(mx + 0.01, my)
    (True, False)
    >>> is_identity_map(mx, my, np.float32)
    False
    """
    levels = _LEVELS.get(np.dtype(dtype))
    if levels is None or map_x.ndim != 2 or map_y.shape != map_x.shape:
        return False
    tol = min(0.2 / levels, 1.0 / 64)
    h, w = map_x.shape
    x = np.arange(w, dtype=np.float64)
    y = np.arange(h, dtype=np.float64)[:, None]
    return bool((np.abs(map_x - x) <= tol).all() and (np.abs(map_y - y) <= tol).all())


def rectify_pair(left: np.ndarray, right: np.ndarray,
                 maps: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                 interpolation: int = cv2.INTER_LINEAR) -> tuple[np.ndarray, np.ndarray]:
    """Rectify a stereo pair with the maps of :func:`rectify_maps` (``cv2.remap``, bilinear).

    Raises
    ------
    BVSError
        When the image size differs from the maps' size.
    """
    h, w = maps[0].shape[:2]
    for name, img in (("left", left), ("right", right)):
        if img.shape[:2] != (h, w):
            raise BVSError(f"{name} image is {img.shape[1]}x{img.shape[0]} but the calibration "
                           f"is for {w}x{h}")
    return (cv2.remap(left, maps[0], maps[1], interpolation, borderMode=cv2.BORDER_CONSTANT),
            cv2.remap(right, maps[2], maps[3], interpolation, borderMode=cv2.BORDER_CONSTANT))
