"""Camera and stereo calibration from pattern detections (thesis 3.4.2).

Zhang's method as implemented by OpenCV: per-camera intrinsics with
``cv2.calibrateCamera`` (or ``cv2.fisheye.calibrate``), then the rig with
``cv2.stereoCalibrate`` (intrinsics fixed) and Bouguet's rectification
``cv2.stereoRectify``. Views whose reprojection error exceeds a threshold are
dropped and the solve is repeated.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import BVSError
from .calibfile import StereoCalibration
from .patterns import Detection

__all__ = ["CameraCalibration", "StereoReport", "calibrate_camera", "calibrate_single",
           "calibrate_stereo", "pair_detections", "view_errors"]

_log = logging.getLogger("bvs.calib")
_CRIT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-9)
MIN_VIEWS = 3


@dataclass
class CameraCalibration:
    """Intrinsics of one camera with the RMS and per-view RMS reprojection errors (px)."""

    K: np.ndarray
    D: np.ndarray
    rms: float
    view_errors: np.ndarray
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]
    fisheye: bool = False


def _obj(d: Detection) -> np.ndarray:
    return d.object_points.reshape(-1, 1, 3).astype(np.float32)


def _img(d: Detection) -> np.ndarray:
    return d.image_points.reshape(-1, 1, 2).astype(np.float32)


def view_errors(dets: list[Detection], K: np.ndarray, D: np.ndarray, rvecs, tvecs,
                fisheye: bool = False) -> np.ndarray:
    """Per-view RMS reprojection error ``sqrt(mean ||x - proj(X)||^2)`` in pixels."""
    out = []
    for d, r, t in zip(dets, rvecs, tvecs):
        if fisheye:
            p, _ = cv2.fisheye.projectPoints(_obj(d).astype(np.float64), r, t, K, D)
        else:
            p, _ = cv2.projectPoints(_obj(d), r, t, K, D)
        e = p.reshape(-1, 2) - d.image_points.reshape(-1, 2)
        out.append(float(np.sqrt(np.mean(np.sum(e * e, 1)))))
    return np.array(out)


def calibrate_camera(dets: list[Detection], image_size: tuple[int, int],
                     fisheye: bool = False, flags: int = 0) -> CameraCalibration:
    """Intrinsics ``K``, distortion ``D`` from ``dets`` (one per view) of one camera.

    ``image_size`` is ``(width, height)``. Pinhole model: ``k1 k2 p1 p2 k3``
    (Brown–Conrady); fisheye: ``k1..k4`` (Kannala–Brandt).
    """
    if len(dets) < MIN_VIEWS:
        raise BVSError(f"calibration needs at least {MIN_VIEWS} views, got {len(dets)}")
    obj, img = [_obj(d) for d in dets], [_img(d) for d in dets]
    size = (int(image_size[0]), int(image_size[1]))
    if fisheye:
        fl = (flags or 0) | cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        rms, K, D, rv, tv = cv2.fisheye.calibrate(
            [o.astype(np.float64) for o in obj], [i.astype(np.float64) for i in img], size,
            np.eye(3), np.zeros((4, 1)), flags=fl, criteria=_CRIT)
    else:
        rms, K, D, rv, tv = cv2.calibrateCamera(obj, img, size, None, None, flags=flags,
                                                criteria=_CRIT)
    errs = view_errors(dets, K, D, rv, tv, fisheye)
    return CameraCalibration(K, D, float(rms), errs, list(rv), list(tv), fisheye)


def pair_detections(d1: Detection | None, d2: Detection | None
                    ) -> tuple[Detection, Detection] | None:
    """Restrict two detections of one shot to the point ids both cameras saw (``None``
    when either is missing or fewer than 6 points are shared)."""
    if d1 is None or d2 is None:
        return None
    if len(d1.ids) == len(d2.ids) and np.array_equal(d1.ids, d2.ids):
        return d1, d2
    common, i1, i2 = np.intersect1d(d1.ids, d2.ids, return_indices=True)
    if len(common) < 6:
        return None
    return (Detection(d1.image_points[i1], d1.object_points[i1], common),
            Detection(d2.image_points[i2], d2.object_points[i2], common))


@dataclass
class StereoReport:
    """Result of :func:`calibrate_stereo`: the calibration and how it was reached."""

    calibration: StereoCalibration
    view_errors: np.ndarray            # (n_kept, 2) per-view RMS of camera 1 and 2
    kept: list[int]                    # indices of the views used at the end
    rejected: list[int] = field(default_factory=list)
    camera_rms: tuple[float, float] = (0.0, 0.0)

    def summary(self) -> str:
        c = self.calibration
        return (f"stereo RMS {c.rms:.3f} px over {len(self.kept)} views "
                f"(rejected {len(self.rejected)}: {self.rejected}); camera RMS "
                f"{self.camera_rms[0]:.3f} / {self.camera_rms[1]:.3f} px; baseline "
                f"{c.baseline:.4f}; f {c.camera_matrix_1[0, 0]:.1f} / "
                f"{c.camera_matrix_2[0, 0]:.1f} px")


def _essential(R: np.ndarray, T: np.ndarray, K1: np.ndarray, K2: np.ndarray):
    t = T.ravel()
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    E = tx @ R
    F = np.linalg.inv(K2).T @ E @ np.linalg.inv(K1)
    return E, F / F[2, 2] if abs(F[2, 2]) > 1e-12 else F


def _solve_stereo(d1, d2, size, fisheye, alpha):
    c1 = calibrate_camera(d1, size, fisheye)
    c2 = calibrate_camera(d2, size, fisheye)
    obj = [_obj(d) for d in d1]
    i1, i2 = [_img(d) for d in d1], [_img(d) for d in d2]
    if fisheye:
        fl = cv2.fisheye.CALIB_FIX_INTRINSIC | cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC
        o64 = [o.astype(np.float64) for o in obj]
        rms, K1, D1, K2, D2, R, T, rv, tv = cv2.fisheye.stereoCalibrate(
            o64, [i.astype(np.float64) for i in i1], [i.astype(np.float64) for i in i2],
            c1.K, c1.D, c2.K, c2.D, size, flags=fl, criteria=_CRIT)
        E, F = _essential(R, T, K1, K2)
        e1 = view_errors(d1, K1, D1, rv, tv, True)
        rv2 = [cv2.Rodrigues(R @ cv2.Rodrigues(r)[0])[0] for r in rv]
        tv2 = [R @ np.asarray(t).reshape(3, 1) + T.reshape(3, 1) for t in tv]
        e2 = view_errors(d2, K2, D2, rv2, tv2, True)
        pve = np.stack([e1, e2], 1)
        R1, R2, P1, P2, Q = cv2.fisheye.stereoRectify(
            K1, D1, K2, D2, size, R, T, cv2.CALIB_ZERO_DISPARITY, balance=1.0 - alpha
            if alpha >= 0 else 0.0)
        roi1 = roi2 = (0, 0, size[0], size[1])
    else:
        rms, K1, D1, K2, D2, R, T, E, F, _, _, pve = cv2.stereoCalibrateExtended(
            obj, i1, i2, c1.K, c1.D, c2.K, c2.D, size, None, None,
            flags=cv2.CALIB_FIX_INTRINSIC, criteria=_CRIT)
        R1, R2, P1, P2, Q, roi1, roi2 = cv2.stereoRectify(
            K1, D1, K2, D2, size, R, T, flags=cv2.CALIB_ZERO_DISPARITY, alpha=alpha)
    calib = StereoCalibration(
        (size[0], size[1]), K1, D1, K2, D2, R, np.asarray(T).reshape(3, 1), E, F, R1, R2,
        P1, P2, Q, tuple(int(v) for v in roi1), tuple(int(v) for v in roi2), float(rms),
        fisheye)
    return calib, np.asarray(pve).reshape(-1, 2), (c1.rms, c2.rms)


def calibrate_stereo(dets1: list[Detection], dets2: list[Detection],
                     image_size: tuple[int, int], fisheye: bool = False,
                     max_view_error: float = 1.0, alpha: float = 0.0,
                     log: logging.Logger | None = None) -> StereoReport:
    """Calibrate a stereo rig from paired detections (view ``i`` seen by both cameras).

    Steps: intrinsics of each camera (:func:`calibrate_camera`); extrinsics ``R, T``
    (``x2 = R x1 + T``) with ``cv2.stereoCalibrate(..., CALIB_FIX_INTRINSIC)``;
    rectification ``R1, R2, P1, P2, Q`` with ``cv2.stereoRectify`` (``alpha`` 0: only
    valid pixels, 1: all source pixels; ``CALIB_ZERO_DISPARITY``). Views whose per-view
    RMS (either camera) exceeds ``max_view_error`` px are rejected and everything is
    solved again, until no view is rejected (``max_view_error <= 0`` disables this).
    A view with ``None`` for either camera is skipped.
    """
    log = log or _log
    if len(dets1) != len(dets2):
        raise BVSError(f"stereo calibration needs as many views of camera 2 ({len(dets2)}) "
                       f"as of camera 1 ({len(dets1)})")
    pairs = [(i, pair_detections(a, b)) for i, (a, b) in enumerate(zip(dets1, dets2))]
    kept = [i for i, p in pairs if p is not None]
    pmap = dict(pairs)
    rejected: list[int] = []
    size = (int(image_size[0]), int(image_size[1]))
    while True:
        if len(kept) < MIN_VIEWS:
            raise BVSError(f"stereo calibration needs at least {MIN_VIEWS} usable views, "
                           f"{len(kept)} left ({len(rejected)} rejected as outliers)")
        d1 = [pmap[i][0] for i in kept]
        d2 = [pmap[i][1] for i in kept]
        calib, pve, cam_rms = _solve_stereo(d1, d2, size, fisheye, alpha)
        worst = pve.max(1)
        bad = [kept[j] for j in np.flatnonzero(worst > max_view_error)] \
            if max_view_error > 0 else []
        if not bad or len(kept) - len(bad) < MIN_VIEWS:
            break
        log.info("rejecting %d view(s) with reprojection error > %.2f px: %s", len(bad),
                 max_view_error, bad)
        rejected += bad
        kept = [i for i in kept if i not in bad]
    return StereoReport(calib, pve, kept, sorted(rejected), cam_rms)


def calibrate_single(dets: list[Detection], image_size: tuple[int, int],
                     fisheye: bool = False, max_view_error: float = 1.0,
                     alpha: float = 0.0, log: logging.Logger | None = None) -> StereoReport:
    """Calibrate one camera; the result is a :class:`StereoCalibration` with camera 2 =
    camera 1, ``R = I``, ``T = 0`` and ``P1 = P2`` the undistorted camera matrix
    (``cv2.getOptimalNewCameraMatrix`` with ``alpha``), so rectification = undistortion."""
    log = log or _log
    kept = list(range(len(dets)))
    rejected: list[int] = []
    size = (int(image_size[0]), int(image_size[1]))
    while True:
        c = calibrate_camera([dets[i] for i in kept], size, fisheye)
        bad = [kept[j] for j in np.flatnonzero(c.view_errors > max_view_error)] \
            if max_view_error > 0 else []
        if not bad or len(kept) - len(bad) < MIN_VIEWS:
            break
        log.info("rejecting %d view(s) with reprojection error > %.2f px", len(bad),
                 max_view_error)
        rejected += bad
        kept = [i for i in kept if i not in bad]
    if fisheye:
        newK = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(
            c.K, c.D, size, np.eye(3), balance=max(0.0, alpha))
        roi = (0, 0, size[0], size[1])
    else:
        newK, roi = cv2.getOptimalNewCameraMatrix(c.K, c.D, size, alpha)
    P = np.hstack([newK, np.zeros((3, 1))])
    calib = StereoCalibration(size, c.K, c.D, c.K.copy(), c.D.copy(), np.eye(3),
                              np.zeros((3, 1)), np.zeros((3, 3)), np.zeros((3, 3)), np.eye(3),
                              np.eye(3), P, P.copy(), np.zeros((4, 4)), tuple(map(int, roi)),
                              tuple(map(int, roi)), c.rms, fisheye)
    return StereoReport(calib, np.stack([c.view_errors, c.view_errors], 1), kept,
                        sorted(rejected), (c.rms, c.rms))
