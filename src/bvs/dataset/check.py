"""``bvs dataset check``: what a dataset holds and what is wrong with it."""

from __future__ import annotations

import struct
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..text import plural
from . import layout
from .reader import Dataset, DatasetError, read_video_list

__all__ = ["CheckReport", "VideoSummary", "check", "png_size", "require"]

#: What each ``bvs eval --stereo`` source needs per labelled frame.
NEEDS = {
    "elas": ("right",),
    "sgbm": ("right",),
    "precomputed": ("disparity",),
    "gt": ("gt_disparity",),
    None: (),
}


def png_size(path: layout.PathLike) -> tuple[int, int] | None:
    """``(height, width)`` from a PNG header without decoding it; None if not a PNG."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    w, h = struct.unpack(">II", head[16:24])
    return int(h), int(w)


@dataclass
class VideoSummary:
    name: str
    frames: int = 0
    labels: int = 0
    disparities: int = 0
    gt_disparities: int = 0


@dataclass
class CheckReport:
    """Result of :func:`check`: per-video counts and a list of one-line problems."""

    root: Path
    videos: list[VideoSummary] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        """The report as plain data (``bvs dataset check --json``).

        Examples
        --------
        >>> CheckReport(Path("ds"), [VideoSummary("walk", 3, 1)], ["x: bad"]).to_dict()["ok"]
        False
        """
        return {"dataset": str(self.root), "ok": self.ok,
                "videos": [asdict(v) for v in self.videos],
                "frames": sum(v.frames for v in self.videos),
                "labelled": sum(v.labels for v in self.videos),
                "problems": list(self.problems)}

    def format(self, max_problems: int = 50) -> str:
        lines = [f"dataset {self.root}"]
        lines.append(f"  {'video':<24} {'frames':>7} {'labels':>7} {'disp':>6} {'gt':>6}")
        for v in self.videos:
            lines.append(f"  {v.name:<24} {v.frames:>7} {v.labels:>7} {v.disparities:>6} "
                         f"{v.gt_disparities:>6}")
        total = (sum(v.frames for v in self.videos), sum(v.labels for v in self.videos))
        lines.append(f"  {plural(len(self.videos), 'video')}, {plural(total[0], 'frame')}, "
                     f"{total[1]} labelled")
        if self.problems:
            lines.append(f"{plural(len(self.problems), 'problem')}:")
            lines.extend(f"  {p}" for p in self.problems[:max_problems])
            if len(self.problems) > max_problems:
                lines.append(f"  ... and {len(self.problems) - max_problems} more")
        else:
            lines.append("no problems found")
        return "\n".join(lines)


def check(root: layout.PathLike, stereo: str | None = None,
          videos: list[str] | None = None, max_problems: int | None = None) -> CheckReport:
    """Check a dataset folder.

    Reports per video the frame, label, disparity and ground-truth counts, and as
    problems: missing folders, a ``videos.txt`` that is not UTF-8 or names something
    other than a plain folder, videos without labels, a label without its left image,
    a missing right image (not with ``stereo`` "gt" or "precomputed"), an image whose
    header cannot be read, left and right images of different sizes (both named), a
    label, ground-truth or precomputed disparity whose size differs from its image, a
    non-binary label, a ground-truth disparity that is not uint16, and,
    with ``stereo``, what that ``bvs eval --stereo`` source lacks.

    The images, labels and disparities of the labelled frames (what ``bvs eval`` reads)
    are decoded in full, so truncated or damaged files are found; the other frames'
    images are checked by their PNG header only.

    Parameters
    ----------
    root : path
        Dataset folder.
    stereo : str, optional
        A ``bvs eval --stereo`` source (a stereo matcher, "precomputed" or "gt"): also
        require what it needs for every labelled frame.
    videos : list of str, optional
        Only these videos.
    max_problems : int, optional
        Stop early after this many problems (used to fail fast).
    """
    report = CheckReport(Path(root))
    try:
        ds = Dataset(root, videos)
    except DatasetError as exc:
        report.problems.append(str(exc))
        listed = layout.videos_path(root)
        if listed.is_file():      # report a broken video list too, not only the first fault
            try:
                read_video_list(listed)
            except DatasetError as bad_list:
                report.problems.append(str(bad_list))
        return report
    from ..stereo import registry  # every matcher needs the right image, like elas

    if stereo not in NEEDS and stereo not in registry.names():
        raise DatasetError(f"unknown disparity source {stereo!r}; one of "
                           f"{', '.join([*registry.names(), 'precomputed', 'gt'])}")
    needs = NEEDS.get(stereo, ("right",))
    try:
        names = ds.videos
    except DatasetError as exc:       # e.g. videos.txt that is not UTF-8 text
        report.problems.append(str(exc))
        return report
    if not names:
        report.problems.append(f"{ds.root / layout.IMG}: no videos")
    for name in names:
        if max_problems is not None and len(report.problems) >= max_problems:
            break
        bad_name = layout.video_name_problem(name)
        if bad_name:
            where = "--video" if ds._videos else layout.videos_path(ds.root)
            report.problems.append(f"{where}: {bad_name}")
            report.videos.append(VideoSummary(name))
            continue
        _check_video(ds, name, needs, stereo is None or "right" in needs, report)
    return report


def _image_size(path: Path) -> tuple[tuple[int, int] | None, str | None]:
    """``(height, width)`` from the PNG header, else by decoding; or a problem."""
    try:
        size = png_size(path)
        if size is not None:
            return size, None
    except OSError as exc:
        return None, f"{path}: unreadable image ({exc.strerror or exc})"
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        return None, f"{path}: unreadable image (not a PNG, or damaged)"
    return img.shape[:2], None


def _decoded(path: Path, what: str) -> tuple[np.ndarray | None, str | None]:
    """The whole image decoded (a truncated PNG fails here, not in its header)."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        return None, f"{path}: unreadable {what} (truncated or damaged)"
    return img, None


def _fmt_size(size: tuple[int, ...]) -> str:
    return f"{size[1]}x{size[0]}"


def _check_video(ds: Dataset, name: str, needs: tuple[str, ...], need_right: bool,
                 report: CheckReport) -> None:
    root = ds.root
    problems = report.problems
    img_dir = root / layout.IMG / name
    if not img_dir.is_dir():
        asked = "asked for" if ds._videos else f"listed in {layout.VIDEOS}"
        problems.append(f"{img_dir}: video folder missing ({asked})")
        report.videos.append(VideoSummary(name))
        return
    frames = ds.frames(name)
    labels = ds.labelled(name)
    disp_dir = root / layout.DISPARITIES / name
    gt_dir = root / layout.GT_DISPARITY / name
    n_disp = len(list(disp_dir.glob("frame_*.npz"))) if disp_dir.is_dir() else 0
    n_gt = len(list(gt_dir.glob("frame_*.png"))) if gt_dir.is_dir() else 0
    report.videos.append(VideoSummary(name, len(frames), len(labels), n_disp, n_gt))
    if not frames:
        problems.append(f"{img_dir}: no frame_%05d.png images")
    if not labels:
        problems.append(f"{root / layout.LABELS / name}: no labels for video {name!r}")
    frame_set = set(frames)
    sizes: dict[int, tuple[int, int]] = {}
    # every frame: readable headers, left and right of one size (cheap: headers only;
    # the labelled frames, which `bvs eval` reads, are decoded in full below)
    for f in frames:
        left = layout.left_path(root, name, f)
        lsize, problem = _image_size(left)
        if problem:
            problems.append(problem)
        elif lsize is not None:
            sizes[f] = lsize
        if not need_right:
            continue
        right = layout.right_path(root, name, f)
        if not right.is_file():
            problems.append(f"{right}: missing right image")
            continue
        rsize, problem = _image_size(right)
        if problem:
            problems.append(problem)
        elif lsize is not None and rsize != lsize:
            problems.append(f"{right}: right image is {_fmt_size(rsize)} but left image "
                            f"{left.name} is {_fmt_size(lsize)}")
    for f in labels:
        lab_path = layout.label_path(root, name, f)
        left = layout.left_path(root, name, f)
        if f not in frame_set:
            problems.append(f"{lab_path}: label without left image {left.name}")
            continue
        if f in sizes:     # header was readable: the pixels must be too
            _, problem = _decoded(left, "left image")
            if problem:
                problems.append(problem)
                sizes.pop(f)
        right = layout.right_path(root, name, f)
        if need_right and right.is_file():
            _, problem = _decoded(right, "right image")
            if problem:
                problems.append(problem)
        size = sizes.get(f)
        lab = cv2.imread(str(lab_path), cv2.IMREAD_UNCHANGED)
        if lab is None:
            problems.append(f"{lab_path}: unreadable label")
            continue
        if size is not None and lab.shape[:2] != size:
            problems.append(f"{lab_path}: label is {lab.shape[1]}x{lab.shape[0]}, "
                            f"image is {size[1]}x{size[0]}")
        if lab.ndim != 2 or lab.dtype != np.uint8:
            problems.append(f"{lab_path}: label must be 8-bit single channel, got "
                            f"{lab.dtype} with {1 if lab.ndim == 2 else lab.shape[2]} channels")
        else:
            values = np.unique(lab)
            if not np.isin(values, (0, 255)).all():
                bad = [int(v) for v in values if v not in (0, 255)][:5]
                problems.append(f"{lab_path}: label is not binary 0/255 (also has {bad})")
        gt = layout.gt_disparity_path(root, name, f)
        if gt.is_file():
            png = cv2.imread(str(gt), cv2.IMREAD_UNCHANGED)
            if png is None:
                problems.append(f"{gt}: unreadable ground-truth disparity (truncated or "
                                "damaged)")
            elif png.dtype != np.uint16 or png.ndim != 2:
                problems.append(f"{gt}: ground-truth disparity must be a 16-bit "
                                "single-channel PNG")
            elif size is not None and png.shape != size:
                problems.append(f"{gt}: ground-truth disparity is {_fmt_size(png.shape)}, "
                                f"image is {_fmt_size(size)}")
        if "gt_disparity" in needs and not gt.is_file():
            problems.append(f"{gt}: missing ground-truth disparity (needed by --stereo gt)")
        dp = layout.disparity_path(root, name, f)
        if "disparity" in needs and not dp.is_file():
            problems.append(f"{dp}: missing precomputed disparity "
                            "(needed by --stereo precomputed)")
        elif dp.is_file() and ("disparity" in needs or not needs):
            problem = _disparity_problem(dp, size, name, f)
            if problem:
                problems.append(problem)


def _disparity_problem(path: Path, size: tuple[int, int] | None, video: str,
                       frame: int) -> str | None:
    where = f"(video {video!r} frame {frame})"
    try:
        d = layout.read_disparity(path)
    except Exception as exc:  # noqa: BLE001 - any failure to read is the problem reported
        return f"{path}: unreadable precomputed disparity {where}: {type(exc).__name__}"
    if d.ndim != 2:
        return f"{path}: precomputed disparity must be 2-D, got shape {d.shape} {where}"
    if size is not None and d.shape != size:
        return (f"{path}: precomputed disparity is {_fmt_size(d.shape)}, image is "
                f"{_fmt_size(size)} {where}")
    return None


def require(root: layout.PathLike, stereo: str | None = None,
            videos: list[str] | None = None) -> CheckReport:
    """:func:`check`, raising :class:`DatasetError` with the first problems if any."""
    report = check(root, stereo, videos, max_problems=20)
    if not report.ok:
        shown = report.problems[:5]
        more = f" (and {len(report.problems) - 5} more; run `bvs dataset check`)" \
            if len(report.problems) > 5 else ""
        raise DatasetError(f"dataset {root} is not usable: " + "; ".join(shown) + more)
    return report
