"""The Flower-Box dataset layout (thesis 4.2; the original FlowerBoxReader's paths).

=============================================  ===============================================
``DIR/img/VIDEO/frame_%05d.png``               left image
``DIR/img/VIDEO/frame_%05dR.png``              right image
``DIR/meta/section/VIDEO/frame_%05d.png``      label: accessible section 255, rest 0
``DIR/meta/disparities/VIDEO/frame_%05d.npz``  optional precomputed disparity (key ``D1``,
                                               else the first array)
``DIR/meta/gt_disparity/VIDEO/frame_%05d.png`` optional ground-truth disparity, uint16
                                               ``round(256·d)``, 0 = none
``DIR/videos.txt``                             optional video list (one a line, ``#``
                                               comments); otherwise every folder in ``img/``
``DIR/calib.yml``                              optional stereo calibration
=============================================  ===============================================

Labelled frames are those with a label file (thesis: every 5th from frame 30).

Writing a dataset (what ``bvs sim`` and ``bvs dataset import`` do)::

    from bvs.dataset import layout
    layout.write_frame(root, "Alley", 30, left, right, label=mask, gt_disparity=d)
    layout.write_videos(root, ["Alley"])
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

__all__ = [
    "CALIB", "DISPARITIES", "FRAME_RE", "GT_DISPARITY", "IMG", "INVALID", "LABELS", "VIDEOS",
    "calib_path", "decode_gt_disparity", "disparity_path", "encode_gt_disparity",
    "gt_disparity_path", "label_path", "left_path", "read_disparity", "read_gt_disparity",
    "read_image", "read_label", "right_path", "video_name_problem", "videos_path",
    "write_disparity",
    "write_frame", "write_gt_disparity", "write_image", "write_label", "write_videos",
]

IMG = "img"
LABELS = os.path.join("meta", "section")
DISPARITIES = os.path.join("meta", "disparities")
GT_DISPARITY = os.path.join("meta", "gt_disparity")
VIDEOS = "videos.txt"
CALIB = "calib.yml"
#: Invalid disparity value used when decoding (the ELAS convention).
INVALID = -10.0
#: Left-image (and label) file names; the right image adds ``R``.
FRAME_RE = re.compile(r"^frame_(\d{5,})\.png$")

PathLike = str | os.PathLike


def video_name_problem(name: str) -> str | None:
    """Why ``name`` cannot be a video folder name, or None if it can.

    A video name is one plain folder name: not empty, not ``.`` or ``..``, no path
    separator, no control character.

    Examples
    --------
    >>> video_name_problem("Sidewalk 2") is None
    True
    >>> video_name_problem("../x")
    "video name '../x' must be a plain folder name (no path separator)"
    """
    if not name or not name.strip():
        return "video name must not be empty"
    if name in (".", ".."):
        return f"video name {name!r} must be a plain folder name, not {name!r}"
    if "/" in name or "\\" in name or os.sep in name or (os.altsep and os.altsep in name):
        return f"video name {name!r} must be a plain folder name (no path separator)"
    if any(ord(c) < 32 for c in name):
        return f"video name {name!r} must not contain control characters"
    return None


def _name(frame: int, suffix: str = "", ext: str = ".png") -> str:
    return f"frame_{int(frame):05d}{suffix}{ext}"


def left_path(root: PathLike, video: str, frame: int) -> Path:
    """``DIR/img/VIDEO/frame_%05d.png``"""
    return Path(root, IMG, video, _name(frame))


def right_path(root: PathLike, video: str, frame: int) -> Path:
    """``DIR/img/VIDEO/frame_%05dR.png``"""
    return Path(root, IMG, video, _name(frame, "R"))


def label_path(root: PathLike, video: str, frame: int) -> Path:
    """``DIR/meta/section/VIDEO/frame_%05d.png``"""
    return Path(root, LABELS, video, _name(frame))


def disparity_path(root: PathLike, video: str, frame: int) -> Path:
    """``DIR/meta/disparities/VIDEO/frame_%05d.npz``"""
    return Path(root, DISPARITIES, video, _name(frame, ext=".npz"))


def gt_disparity_path(root: PathLike, video: str, frame: int) -> Path:
    """``DIR/meta/gt_disparity/VIDEO/frame_%05d.png``"""
    return Path(root, GT_DISPARITY, video, _name(frame))


def videos_path(root: PathLike) -> Path:
    return Path(root, VIDEOS)


def calib_path(root: PathLike) -> Path:
    return Path(root, CALIB)


# -- encoding -------------------------------------------------------------------------------

def encode_gt_disparity(disparity: np.ndarray) -> np.ndarray:
    """uint16 ``round(256·d)``; invalid (``< 0``, non-finite) and values that round to 0
    become 0 = none; values above 255.996 saturate.

    Examples
    --------
    >>> encode_gt_disparity(np.array([[1.5, -10.0, np.nan, 0.001]])).tolist()
    [[384, 0, 0, 0]]
    """
    d = np.asarray(disparity, dtype=np.float64)
    valid = np.isfinite(d) & (d >= 0)
    out = np.zeros(d.shape, np.uint16)
    out[valid] = np.clip(np.rint(d[valid] * 256.0), 0, 65535).astype(np.uint16)
    return out


def decode_gt_disparity(png: np.ndarray) -> np.ndarray:
    """float32 ``png / 256``, with 0 (none) decoded as :data:`INVALID`.

    Examples
    --------
    >>> decode_gt_disparity(np.array([[384, 0]], np.uint16)).tolist()
    [[1.5, -10.0]]
    """
    p = np.asarray(png)
    out = p.astype(np.float32) / np.float32(256.0)
    out[p == 0] = INVALID
    return out


# -- reading --------------------------------------------------------------------------------

def read_image(path: PathLike, grey: bool = False) -> np.ndarray:
    """An image as stored (``grey=True``: 8-bit single channel). Raises FileNotFoundError."""
    flag = cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_UNCHANGED
    img = cv2.imread(os.fspath(path), flag)
    if img is None:
        raise FileNotFoundError(f"{path}: cannot read image")
    return img


def read_label(path: PathLike) -> np.ndarray:
    """Label as a bool mask (pixels > 127 are accessible section)."""
    img = read_image(path, grey=True)
    return img > 127


def read_disparity(path: PathLike) -> np.ndarray:
    """Precomputed disparity from an ``.npz``: key ``D1``, else the first array (float32)."""
    with np.load(os.fspath(path)) as z:
        key = "D1" if "D1" in z.files else (z.files[0] if z.files else None)
        if key is None:
            raise ValueError(f"{path}: empty .npz")
        return np.asarray(z[key], dtype=np.float32)


def read_gt_disparity(path: PathLike) -> np.ndarray:
    """Ground-truth disparity PNG → float32, :data:`INVALID` where none."""
    png = cv2.imread(os.fspath(path), cv2.IMREAD_UNCHANGED)
    if png is None:
        raise FileNotFoundError(f"{path}: cannot read ground-truth disparity")
    if png.dtype != np.uint16 or png.ndim != 2:
        raise ValueError(f"{path}: ground-truth disparity must be a 16-bit single-channel PNG, "
                         f"got {png.dtype} with shape {png.shape}")
    return decode_gt_disparity(png)


# -- writing --------------------------------------------------------------------------------

def _write(path: Path, img: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(os.fspath(path), img):
        raise OSError(f"{path}: cannot write image")


def write_image(path: PathLike, image: np.ndarray) -> None:
    """Write an 8-bit grey or BGR image, creating folders."""
    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    _write(Path(path), img)


def write_label(path: PathLike, label: np.ndarray) -> None:
    """Write a label as 0/255 uint8 (input: bool or 0/255 or 0/1)."""
    lab = np.asarray(label)
    if lab.ndim != 2:
        raise ValueError(f"{path}: label must be 2-D, got shape {lab.shape}")
    lab = (lab > 127) if lab.dtype == np.uint8 and lab.max(initial=0) > 1 else lab.astype(bool)
    _write(Path(path), lab.astype(np.uint8) * 255)


def write_disparity(path: PathLike, disparity: np.ndarray) -> None:
    """Write a precomputed disparity ``.npz`` with key ``D1`` (float32, compressed)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(p, D1=np.asarray(disparity, dtype=np.float32))


def write_gt_disparity(path: PathLike, disparity: np.ndarray) -> None:
    """Write a ground-truth disparity PNG (see :func:`encode_gt_disparity`)."""
    _write(Path(path), encode_gt_disparity(disparity))


def write_frame(root: PathLike, video: str, frame: int, left: np.ndarray,
                right: np.ndarray | None = None, *, label: np.ndarray | None = None,
                disparity: np.ndarray | None = None,
                gt_disparity: np.ndarray | None = None) -> None:
    """Write one frame and whatever goes with it into the layout under ``root``.

    Parameters
    ----------
    root : path
        Dataset folder ``DIR``.
    video : str
        Video name (folder under ``img/``).
    frame : int
        Frame number (file ``frame_%05d``).
    left, right : ndarray
        8-bit grey or BGR images (right optional).
    label : ndarray, optional
        Accessible-section mask (bool or 0/255), written as 0/255.
    disparity : ndarray, optional
        Precomputed disparity (float, negative = invalid) → ``meta/disparities/*.npz``.
    gt_disparity : ndarray, optional
        Ground-truth disparity (float, negative/non-finite = none) → uint16 PNG.
    """
    write_image(left_path(root, video, frame), left)
    if right is not None:
        write_image(right_path(root, video, frame), right)
    if label is not None:
        write_label(label_path(root, video, frame), label)
    if disparity is not None:
        write_disparity(disparity_path(root, video, frame), disparity)
    if gt_disparity is not None:
        write_gt_disparity(gt_disparity_path(root, video, frame), gt_disparity)


def write_videos(root: PathLike, videos: Iterable[str]) -> Path:
    """Write ``DIR/videos.txt`` (one name a line)."""
    p = videos_path(root)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("".join(f"{v}\n" for v in videos))
    return p
