"""Write synthetic walks in the dataset layout of the thesis (issue 5 layout).

::

    OUTDIR/videos.txt                                   one video folder name per line
    OUTDIR/calib.yml                                    rig calibration (see below)
    OUTDIR/img/VIDEO/frame_%05d.png                     left view, 8-bit grey
    OUTDIR/img/VIDEO/frame_%05dR.png                    right view
    OUTDIR/meta/section/VIDEO/frame_%05d.png            accessible section 0/255, frames 30, 35, ...
    OUTDIR/meta/gt_disparity/VIDEO/frame_%05d.png       uint16 round(256·d), 0 = none, every frame

``calib.yml`` is an OpenCV FileStorage YAML with the keys of :mod:`bvs.calib.calibfile`
(``image_size``, ``camera_matrix_1``, ..., ``Q``, ``valid_roi_1/2``, ``rms``, ``fisheye``)
plus the simple keys ``fx, fy, cx, cy, baseline, image_width, image_height`` of the
rectified left camera.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

from ..dataset import layout
from ..errors import BVSError
from .camera import Rig
from .frame import SUPERSAMPLE, _rig, render_frame
from .guidance_walks import WALK_FRAMES
from .scenes import GUIDANCE_WALKS, SCENES, THESIS_VIDEOS, resolve_name


def _skew(t: np.ndarray) -> np.ndarray:
    x, y, z = np.asarray(t, float).ravel()
    return np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])


def write_calibration(path: str | os.PathLike, rig: Rig) -> None:
    """Write the rig's true calibration as ``calib.yml`` (CalibrationCV format + simple keys).

    ``E = [T]x R`` and ``F = K2^-T E K1^-1``; ``rms = 0`` for a synthetic rig.
    """
    from ..calib.calibfile import StereoCalibration, save_calibration

    E = _skew(rig.T) @ rig.R
    F = np.linalg.inv(rig.K2).T @ E @ np.linalg.inv(rig.K1)
    calib = StereoCalibration(
        image_size=tuple(rig.size), camera_matrix_1=rig.K1, dist_coeffs_1=rig.D1,
        camera_matrix_2=rig.K2, dist_coeffs_2=rig.D2, R=rig.R, T=rig.T.reshape(3, 1), E=E, F=F,
        R1=rig.R1, R2=rig.R2, P1=rig.P1, P2=rig.P2, Q=rig.Q, valid_roi_1=tuple(rig.roi1),
        valid_roi_2=tuple(rig.roi2), rms=0.0, fisheye=False)
    save_calibration(path, calib)
    fs = cv2.FileStorage(os.fspath(path), cv2.FILE_STORAGE_APPEND)
    try:
        fs.write("fx", float(rig.P1[0, 0]))
        fs.write("fy", float(rig.P1[1, 1]))
        fs.write("cx", float(rig.P1[0, 2]))
        fs.write("cy", float(rig.P1[1, 2]))
        fs.write("baseline", float(rig.baseline))
        fs.write("image_width", int(rig.size[0]))
        fs.write("image_height", int(rig.size[1]))
        fs.write("raw", int(rig.raw))
    finally:
        fs.release()
    # FILE_STORAGE_APPEND starts a second YAML document; merge it into one
    text = Path(path).read_text()
    Path(path).write_text(text.replace("\n...\n---\n", "\n", 1))


def disparity_png(d: np.ndarray) -> np.ndarray:
    """Disparity to uint16 ``round(256·d)``, 0 where there is none (``d <= 0``).

    Examples
    --------
    >>> disparity_png(np.array([[0.0, 1.5, 300.0]])).tolist()
    [[0, 384, 65535]]
    """
    return layout.encode_gt_disparity(d)


def _imwrite(path: Path, img: np.ndarray) -> None:
    if not cv2.imwrite(str(path), img, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
        raise BVSError(f"{path}: cannot write image")


def _write_all(files) -> None:
    for path, img in files:
        _imwrite(path, img)


def frame_counts(names: list[str], frames: int | str) -> dict[str, int]:
    """Frames to render per video: ``frames`` for each, or the thesis lengths (``"thesis"``;
    a guidance walk then gets its own length, 90 frames)."""
    if isinstance(frames, str) and frames.strip().lower() == "thesis":
        return {n: SCENES[n].thesis_frames or WALK_FRAMES for n in names}
    try:
        n = int(frames)
    except (TypeError, ValueError):
        raise BVSError(f"--frames must be a number or 'thesis', got '{frames}'") from None
    if n < 1:
        raise BVSError(f"--frames must be at least 1, got {n}")
    return {name: n for name in names}


def parse_videos(videos) -> list[str]:
    """Folder names from ``None``/``"all"``, a comma-separated string or a list of names.

    ``all`` stands for the 20 thesis videos, ``guidance`` for the guidance walks.
    """
    if videos is None or videos == "all" or videos == ["all"]:
        return list(THESIS_VIDEOS)
    if isinstance(videos, str):
        videos = [v for v in videos.split(",") if v.strip()]
    groups = {"all": THESIS_VIDEOS, "guidance": GUIDANCE_WALKS}
    out = []
    for v in videos:
        if v.strip().lower() in groups:
            out.extend(n for n in groups[v.strip().lower()] if n not in out)
            continue
        try:
            n = resolve_name(v)
        except KeyError:
            raise BVSError(f"unknown synthetic video '{v}' (known: {', '.join(SCENES)})") from None
        if n not in out:
            out.append(n)
    return out


def generate(outdir: str | os.PathLike, videos=None, frames: int | str = 90, scale: float = 1.0,
             seed: int = 0, raw: bool = False, *, supersample: int = SUPERSAMPLE,
             label_start: int = 30, label_step: int = 5, progress: bool = True) -> list[str]:
    """Render synthetic walks into ``outdir`` in the thesis dataset layout.

    Parameters
    ----------
    outdir : path
        Dataset directory (created).
    videos : None, "all", str or list of str
        Folder or display names (comma-separated in a string); ``None``/``"all"`` = the 20
        thesis videos, ``"guidance"`` = the guidance walks.
    frames : int or "thesis"
        Frames per video (15 frames/s); ``"thesis"`` gives each video the length of its
        Flower-Box original (figure 4.4: 137 to 884 frames, 7789 in all).
    scale : float
        1 → 1028x768 (``fx = 800``), 0.5 → 514x384.
    seed : int
        Same seed, same bytes.
    raw : bool
        Write unrectified, distorted views (ground truth stays rectified).
    supersample : int
        Anti-aliasing, ``supersample²`` rays per pixel (default 2; 1 = one ray through
        the pixel centre). Ground truth always comes from the pixel-centre ray.
    label_start, label_step : int
        Labelled frames are ``label_start, label_start + label_step, ...`` (thesis 4.2.2);
        the guidance walks are labelled on every frame.
    progress : bool
        Show a tqdm progress bar.

    Existing ``frame_*.png`` files in the folders of the videos written are removed first,
    so a shorter re-run leaves no stale frames behind.

    Returns
    -------
    list of str
        The video folder names written.
    """
    if not 0.05 <= scale <= 4:
        raise BVSError(f"--scale must be in [0.05, 4], got {scale}")
    if int(supersample) != supersample or not 1 <= supersample <= 8:
        raise BVSError(f"--supersample must be an integer in [1, 8], got {supersample}")
    names = parse_videos(videos)
    counts = frame_counts(names, frames)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rig = _rig(float(scale), bool(raw))
    write_calibration(layout.calib_path(out), rig)
    layout.write_videos(out, names)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=sum(counts.values()), unit="frame", desc="bvs sim")
    # PNG encoding (cv2 releases the GIL) of frame k overlaps the rendering of frame k+1
    pool = ThreadPoolExecutor(max_workers=1)
    pending = None
    try:
        for name in names:
            folders = [path(out, name, 0).parent for path in
                       (layout.left_path, layout.label_path, layout.gt_disparity_path)]
            for d in folders:
                d.mkdir(parents=True, exist_ok=True)
                for stale in d.glob("frame_[0-9][0-9][0-9][0-9][0-9]*.png"):
                    stale.unlink()  # frames of an earlier, longer run would mix in
            for k in range(counts[name]):
                f = render_frame(name, k, scale=scale, seed=seed, raw=raw,
                                 supersample=int(supersample))
                files = [(layout.left_path(out, name, k), f.left),
                         (layout.right_path(out, name, k), f.right),
                         (layout.gt_disparity_path(out, name, k), disparity_png(f.disparity))]
                if SCENES[name].guidance or (k >= label_start
                                             and (k - label_start) % label_step == 0):
                    files.append((layout.label_path(out, name, k), f.label))
                if pending is not None:
                    pending.result()
                pending = pool.submit(_write_all, files)
                if bar is not None:
                    if k == 0:
                        bar.set_postfix_str(name, refresh=False)
                    bar.update(1)
        if pending is not None:
            pending.result()
    finally:
        pool.shutdown(wait=True)
        if bar is not None:
            bar.close()
    return names
