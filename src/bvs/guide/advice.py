"""Free path and obstacles in metres from a disparity map and an accessible-section mask.

The first half of the feedback thesis 5.1 asks for: what the user may do, in metres.
Reconstruction is the rectified-stereo triangulation behind ELAS (thesis 4.1.2,
[GRU11]); the ground plane is the one whose disparity gradient the thesis detector tests
(thesis 4.1.3: the gradient of a plane's disparity is linear in its normal).

The geometry (camera frame: x right, y down, z forward):

1. **Reconstruction.** A pixel ``(u, v)`` with disparity ``d > 0`` lies at
   ``P = Z·((u - cx)/f, (v - cy)/f, 1)`` with ``Z = f·B/d``.
2. **Ground plane** ``g·P = h`` (``g`` the unit vector toward the ground, ``h`` the camera
   height). Its disparity is linear in the image (see :func:`bvs.testing.scenes.ground_plane`):
   ``d = (B/h)·g·(u - cx, v - cy, f)``, so a least-squares fit ``d = a·u' + b·v' + c`` on
   the accessible pixels gives ``w = (a, b, c/f) = (B/h)·g``, i.e. ``h = B/|w|`` and
   ``g = w/|w|``. One refit drops the pixels more than ``PLANE_MAX_RESIDUAL_PX`` off the
   first fit. Too few accessible pixels, or a plane that is not below the camera, and the
   plane of ``previous`` is used instead.
3. **Ground coordinates.** ``forward`` is the optical axis projected onto the plane,
   ``right = g × forward``. A point has the ground position ``(P·right, P·forward)`` and the
   height ``h - g·P`` above the ground.
4. **Classes.** Accessible pixels are *walkable*; other pixels between
   ``OBSTACLE_MIN_HEIGHT`` and ``OBSTACLE_MAX_HEIGHT`` above the ground are *obstacles*
   (a kerb counts, a ceiling does not); the rest of the low pixels is *other ground*.
   The pixels are sampled on a grid about ``SAMPLE_COLUMNS`` = 256 columns wide (stride
   4 at 1028x768); nearer than ``THIN_HALF_M`` = 5 m every second sample is kept
   (checkerboard), nearer than ``THIN_QUARTER_M`` = 2.5 m every fourth: the near ground
   is still sampled every few centimetres.
5. **Corridors.** For each heading ``θ`` in ``[-45°, 45°]`` (step ``HEADING_STEP_DEG``,
   positive = right) the corridor of ``corridor_width`` along ``θ`` is cut into distance
   bins growing by ``BIN_RATIO``. Its *reach* ends at the first bin with
   ``MIN_POINTS`` obstacle points (at the nearest such point, moved nearer by the depth
   error of ``DISPARITY_MARGIN_PX`` = 0.25 px of disparity, ``Z²/(f·B)·0.25``: a safety
   margin of about 1 cm at 1.5 m for f = 400 px, B = 0.12 m), or where the accessible
   ground ends: the first seen bin that holds more other ground than walkable ground, or
   ``GAP_BINS`` bins in a row with nothing seen. The part before the first seen bin
   (hidden below the image) counts as free. A corridor with no walkable bin reaches 0
   (unless an obstacle is the first thing seen in it);
   every reach is capped at ``max_range``.
6. ``free_distance_m`` is the reach at ``θ = 0``; ``heading_deg`` is the ``θ`` of the
   furthest reach, ties (within ``TIE_TOLERANCE``) broken toward straight ahead (and,
   between ``±θ``, toward the previous heading, else to the right).
7. ``obstacles``: the obstacle points in polar bins of ``OBSTACLE_BIN_DEG`` over
   ``±90°``; the nearest ``MIN_POINTS`` cell of each angle, neighbouring angles at a
   similar range merged into one obstacle ``(bearing_deg, distance_m, width_m)``.

Temporal smoothing (``previous``; time constants at the nominal ``FRAME_RATE`` of 15 frames/s):

* ``free_distance_m`` falls at once (a new obstacle is never delayed) and rises with the
  time constant ``TAU_RISE_S`` = 0.5 s (a one-frame dropout does not clear the path);
* ``blocked`` has hysteresis: once blocked, the advice stays blocked until the free
  distance exceeds ``stop_distance + STOP_HYSTERESIS_M`` (0.5 m);
* the heading target switches to a new corridor only when that one reaches further than
  the current target's corridor by ``SWITCH_MARGIN`` (10 %, at least 0.5 m), or is nearer
  to straight ahead and reaches as far (a tie); the reported
  heading follows the target with the time constant ``TAU_HEADING_S`` = 0.3 s;
* obstacles are not smoothed (they are what the sensors see now).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from ..errors import BVSError
from .camera import Camera

__all__ = [
    "Advice", "Plane", "advise", "fit_ground_plane", "ground_point_to_image",
    "FRAME_RATE", "TAU_RISE_S", "TAU_HEADING_S", "STOP_HYSTERESIS_M", "SWITCH_MARGIN",
]

MAX_HEADING_DEG = 45.0
HEADING_STEP_DEG = 2.5
BIN_START_M = 0.25            # first distance bin [0, 0.25 m)
BIN_RATIO = 1.05              # each distance bin 5 % longer than the one before
GAP_BINS = 2                  # bins in a row with nothing seen end the ground
MIN_POINTS = 3                # sampled points a bin needs to count (noise rejection)
DISPARITY_MARGIN_PX = 0.25    # obstacles are put this much disparity nearer (matcher error)
THIN_HALF_M = 5.0             # nearer than this, every second sample point (checkerboard)
THIN_QUARTER_M = 2.5          # nearer than this, every fourth
OBSTACLE_MIN_HEIGHT = 0.10    # m above the ground: kerbs and boxes are obstacles
OBSTACLE_MAX_HEIGHT = 2.0     # m: up to head height (a sign at 1.9 m is one)
OBSTACLE_BIN_DEG = 2.0
MAX_OBSTACLES = 8
TIE_TOLERANCE = 0.05          # reaches within 5 % (at least TIE_MIN_M) of the best are ties
TIE_MIN_M = 0.25
SAMPLE_COLUMNS = 256          # pixels are sampled on a grid ~256 columns wide
MIN_PLANE_POINTS = 150        # sampled accessible pixels a plane fit needs
PLANE_MAX_RESIDUAL_PX = 1.0
PLANE_HEIGHT_RANGE = (0.2, 4.0)
PLANE_MIN_DOWN = 0.5          # g_y: the ground is below (tilts under 60 degrees)
LUT_SIZE = 4096

FRAME_RATE = 15.0
TAU_RISE_S = 0.5
TAU_HEADING_S = 0.3
STOP_HYSTERESIS_M = 0.5
SWITCH_MARGIN = 0.10


@dataclass(frozen=True)
class Plane:
    """The ground plane ``g·P = height_m`` in the camera frame (``g`` unit, toward the ground)."""

    normal: tuple[float, float, float]
    height_m: float

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(g, forward, right)``: forward = optical axis on the plane, right = g × forward."""
        g = np.asarray(self.normal, float)
        fwd = np.array([0.0, 0.0, 1.0]) - g[2] * g
        n = np.linalg.norm(fwd)
        fwd = fwd / n if n > 1e-9 else np.array([0.0, -1.0, 0.0])
        return g, fwd, np.cross(g, fwd)

    @property
    def pitch_deg(self) -> float:
        """How far the optical axis looks down, in degrees."""
        return math.degrees(math.asin(max(-1.0, min(1.0, self.normal[2]))))

    @property
    def roll_deg(self) -> float:
        """Camera roll about the optical axis, in degrees (positive: ground tilts right-down)."""
        return math.degrees(math.atan2(self.normal[0], self.normal[1]))


@dataclass(frozen=True, eq=False)
class Advice:
    """What the guidance tells the user about one frame (see the module docstring).

    Attributes
    ----------
    free_distance_m : float
        How far the user can walk straight ahead inside the corridor (smoothed).
    heading_deg : float
        Direction of the best free corridor, 0 = straight ahead, positive = right (smoothed).
    blocked : bool
        ``free_distance_m < stop_distance`` (with hysteresis when ``previous`` was given).
    obstacles : tuple of (bearing_deg, distance_m, width_m)
        The nearest obstacles, nearest first (this frame, not smoothed).
    plane : Plane or None
        The ground plane used; ``plane_source`` says whether it was fitted to this frame,
        taken from the previous advice, or missing (``"fit"``, ``"previous"``, ``"none"``).
    headings_deg, reach_m : ndarray
        The corridors' headings and their reach in this frame (read-only).
    raw_free_distance_m, raw_heading_deg : float
        This frame's values before smoothing.
    target_heading_deg : float
        The heading the smoothed ``heading_deg`` moves toward (after the hysteresis).
    corridor_width, stop_distance, max_range : float
        The parameters the advice was computed with.
    frame : int
        0 for an advice without ``previous``, else ``previous.frame + 1``.
    """

    free_distance_m: float
    heading_deg: float
    blocked: bool
    obstacles: tuple[tuple[float, float, float], ...]
    plane: Plane | None
    plane_source: str                     # "fit", "previous" or "none"
    headings_deg: np.ndarray = field(repr=False)
    reach_m: np.ndarray = field(repr=False)
    raw_free_distance_m: float = 0.0
    raw_heading_deg: float = 0.0
    target_heading_deg: float = 0.0
    corridor_width: float = 0.8
    stop_distance: float = 1.5
    max_range: float = 10.0
    frame: int = 0

    def reach_at(self, heading_deg: float) -> float:
        """Reach of the corridor nearest to ``heading_deg`` in this frame."""
        k = int(np.argmin(np.abs(self.headings_deg - heading_deg)))
        return float(self.reach_m[k])


# -- numba kernels -------------------------------------------------------------------

@numba.njit(cache=True, nogil=True)
def _plane_sums(disp, mask, stride, off, cx, cy, a, b, c, max_res):
    A = np.zeros((3, 3))
    y = np.zeros(3)
    n = 0
    h, w = disp.shape
    for v in range(off, h, stride):
        vv = v - cy
        for u in range(off, w, stride):
            if mask[v, u] == 0:
                continue
            d = disp[v, u]
            if not (d > 0.0 and d < 1e6):
                continue
            uu = u - cx
            if max_res > 0.0 and abs(a * uu + b * vv + c - d) > max_res:
                continue
            A[0, 0] += uu * uu
            A[0, 1] += uu * vv
            A[0, 2] += uu
            A[1, 1] += vv * vv
            A[1, 2] += vv
            A[2, 2] += 1.0
            y[0] += uu * d
            y[1] += vv * d
            y[2] += d
            n += 1
    A[1, 0] = A[0, 1]
    A[2, 0] = A[0, 2]
    A[2, 1] = A[1, 2]
    return A, y, n


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _atan2_fast(y, x):
    # atan2 for x > 0 to within 0.0015 rad (a rational approximation, odd in y)
    if x <= 0.0:
        return math.atan2(y, x)
    ay = abs(y)
    if ay <= x:
        t = ay / x
        a = t * (0.7853981634 + 0.2447 * (1.0 - t) + 0.0663 * t * (1.0 - t))
    else:
        t = x / ay
        a = 1.5707963268 - t * (0.7853981634 + 0.2447 * (1.0 - t) + 0.0663 * t * (1.0 - t))
    return a if y >= 0.0 else -a


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _accumulate(disp, mask, stride, off, f, B, cx, cy, g, h, fwd, right, theta, half_width,
                max_range, lut, nbins, hmin, hmax, ang_step, nang, disp_margin):
    K = theta.shape[0]
    counts = np.zeros((K, nbins, 3), np.int32)        # walkable, obstacle, other ground
    minobs = np.full((K, nbins), np.inf)
    pcount = np.zeros((nang, nbins), np.int32)
    pmin = np.full((nang, nbins), np.inf)
    sin_t = np.sin(theta)
    cos_t = np.cos(theta)
    th0 = theta[0]
    dth = theta[1] - theta[0] if K > 1 else 1.0
    lut_scale = lut.shape[0] / max_range
    rows, cols = disp.shape
    d_half = f * B / THIN_HALF_M          # disparities nearer than these depths are thinned
    d_quarter = f * B / THIN_QUARTER_M
    iv = -1
    for v in range(off, rows, stride):
        iv += 1
        vv = (v - cy) / f
        iu = -1
        for u in range(off, cols, stride):
            iu += 1
            d = disp[v, u]
            if not (d > 0.0 and d < 1e6):
                continue
            # near pixels are far denser than the bins need: keep 1 in 2 (checkerboard)
            # below THIN_HALF_M and 1 in 4 below THIN_QUARTER_M (MIN_POINTS counts the
            # points kept, so the noise rejection stays as strict)
            if d > d_half and ((iu & 1) | (iv & 1) if d > d_quarter else (iu + iv) & 1):
                continue
            Z = f * B / d
            X = (u - cx) / f * Z
            Y = vv * Z
            height = h - (g[0] * X + g[1] * Y + g[2] * Z)
            if mask[v, u] != 0:
                cls = 0
            elif height > hmin and height < hmax:
                cls = 1
            elif height <= hmin:
                cls = 2
            else:
                continue
            zf = fwd[0] * X + fwd[1] * Y + fwd[2] * Z
            xl = right[0] * X + right[1] * Y + right[2] * Z
            if zf <= 0.0:
                continue
            rho = math.sqrt(xl * xl + zf * zf)
            # obstacles are placed disp_margin px of disparity nearer (dZ = Z²/(f·B)·dd)
            margin = Z * Z / (f * B) * disp_margin
            if rho >= max_range * 1.5:
                continue
            phi = _atan2_fast(xl, zf)
            if cls == 1 and rho < max_range:
                a = int((phi + 0.5 * math.pi) / ang_step)
                if 0 <= a < nang:
                    bi = lut[min(int(rho * lut_scale), lut.shape[0] - 1)]
                    pcount[a, bi] += 1
                    if rho - margin < pmin[a, bi]:
                        pmin[a, bi] = rho - margin
            # corridors containing the point: |rho·sin(phi - theta)| <= half_width
            if rho <= half_width:
                klo, khi = 0, K - 1
            else:
                x = half_width / rho     # asin(x) <= x·(1 + x²/4) for x <= 0.7
                spread = x * (1.0 + 0.25 * x * x) if x <= 0.7 else math.asin(x)
                # one heading more on each side: _atan2_fast is off by up to 0.0015 rad
                klo = max(0, int(math.ceil((phi - spread - th0) / dth)) - 1)
                khi = min(K - 1, int(math.floor((phi + spread - th0) / dth)) + 1)
            for k in range(klo, khi + 1):
                s = xl * sin_t[k] + zf * cos_t[k]          # along the corridor
                if s <= 0.0 or s >= max_range:
                    continue
                if abs(xl * cos_t[k] - zf * sin_t[k]) > half_width:   # across it
                    continue
                bi = lut[min(int(s * lut_scale), lut.shape[0] - 1)]
                counts[k, bi, cls] += 1
                if cls == 1 and s - margin < minobs[k, bi]:
                    minobs[k, bi] = s - margin
    return counts, minobs, pcount, pmin


@numba.njit(cache=True, nogil=True)
def _reach(counts, minobs, lower, max_range, min_points, gap_bins):
    K, nb = counts.shape[0], counts.shape[1]
    out = np.zeros(K)
    for k in range(K):
        end = max_range
        seen = False
        walked = False
        gap = 0
        gap_start = 0
        for b in range(nb):
            walk = counts[k, b, 0]
            obs = counts[k, b, 1]
            other = counts[k, b, 2]
            if obs >= min_points:
                end = min(minobs[k, b], max_range)
                if not seen:            # the ground before it is hidden below the image
                    walked = True
                break
            total = walk + other
            if total == 0:
                if seen:
                    if gap == 0:
                        gap_start = b
                    gap += 1
                    if gap >= gap_bins:
                        end = lower[gap_start]
                        break
                continue
            gap = 0
            seen = True
            if other > walk and other >= min_points:
                end = lower[b]
                break
            if walk > 0:
                walked = True
        out[k] = end if walked else 0.0
    return out


# -- the core ------------------------------------------------------------------------

def _bins(max_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower edges of the distance bins and a look-up table distance -> bin."""
    n = int(math.ceil(math.log(max_range / BIN_START_M) / math.log(BIN_RATIO)))
    lower = np.concatenate([[0.0], BIN_START_M * BIN_RATIO ** np.arange(max(n, 0))])
    s = (np.arange(LUT_SIZE) + 0.5) * max_range / LUT_SIZE
    lut = (np.searchsorted(lower, s, side="right") - 1).astype(np.int32)
    return lower, lut


def _stride(shape: tuple[int, int]) -> tuple[int, int]:
    stride = max(1, int(round(shape[1] / SAMPLE_COLUMNS)))
    return stride, stride // 2


def _as_mask(accessible: np.ndarray, shape) -> np.ndarray:
    m = np.asarray(accessible)
    if m.shape[:2] != tuple(shape):
        raise BVSError(f"advise: the accessible mask is {m.shape[1]}x{m.shape[0]} but the "
                       f"disparity map is {shape[1]}x{shape[0]}")
    if m.ndim == 3:
        m = m[..., 0]
    if m.dtype == np.bool_:
        m = m.view(np.uint8)
    return m


def fit_ground_plane(disparity: np.ndarray, accessible: np.ndarray, camera: Camera,
                     stride: int | None = None) -> Plane | None:
    """Fit the ground plane to the accessible pixels, in disparity space.

    ``d = a·u' + b·v' + c`` by least squares (``u' = u - cx``, ``v' = v - cy``), refitted
    once without the pixels more than ``PLANE_MAX_RESIDUAL_PX`` off; then
    ``(a, b, c/f) = (B/h)·g`` gives the camera height ``h`` and the ground direction ``g``.

    Returns
    -------
    Plane or None
        None when fewer than ``MIN_PLANE_POINTS`` sampled pixels are accessible, or the
        plane is not plausibly the ground below the camera.

    Examples
    --------
    >>> from bvs.testing.scenes import ground_plane
    >>> d = ground_plane((192, 256), focal=200.0, baseline=0.12, height=1.4, pitch=0.4)
    >>> p = fit_ground_plane(d, d > 0, Camera(200.0, 0.12, 127.5, 95.5))
    >>> round(p.height_m, 3), round(p.pitch_deg, 1)
    (1.4, 22.9)
    """
    disparity = np.asarray(disparity)
    mask = _as_mask(accessible, disparity.shape)
    if stride is None:
        stride, off = _stride(disparity.shape)
    else:
        off = stride // 2
    coef = (0.0, 0.0, 0.0)
    for max_res in (0.0, PLANE_MAX_RESIDUAL_PX):
        A, y, n = _plane_sums(disparity, mask, stride, off, camera.cx, camera.cy, *coef,
                              max_res)
        if n < MIN_PLANE_POINTS:
            return None
        try:
            coef = tuple(np.linalg.solve(A, y))
        except np.linalg.LinAlgError:
            return None
    w = np.array([coef[0], coef[1], coef[2] / camera.focal_px])
    norm = float(np.linalg.norm(w))
    if not norm > 0:
        return None
    g = w / norm
    height = camera.baseline_m / norm
    if not (PLANE_HEIGHT_RANGE[0] <= height <= PLANE_HEIGHT_RANGE[1]) or g[1] < PLANE_MIN_DOWN:
        return None
    return Plane((float(g[0]), float(g[1]), float(g[2])), float(height))


def _obstacles(pcount, pmin, max_range) -> tuple[tuple[float, float, float], ...]:
    nang = pcount.shape[0]
    ok = pcount >= MIN_POINTS
    first = np.where(ok.any(axis=1), ok.argmax(axis=1), -1)
    near = np.full(nang, np.inf)
    rows = np.nonzero(first >= 0)[0]
    near[rows] = pmin[rows, first[rows]]
    found = []
    a = 0
    while a < nang:
        if not np.isfinite(near[a]):
            a += 1
            continue
        start, r_min, prev = a, near[a], near[a]
        a += 1
        while a < nang and np.isfinite(near[a]) and \
                abs(near[a] - prev) <= max(0.3, 0.15 * min(near[a], prev)):
            prev = near[a]
            r_min = min(r_min, prev)
            a += 1
        span = (a - start) * OBSTACLE_BIN_DEG
        bearing = -90.0 + (start + a) / 2 * OBSTACLE_BIN_DEG
        width = 2.0 * r_min * math.tan(math.radians(span) / 2)
        if r_min <= max_range:
            found.append((round(float(bearing), 2), round(float(r_min), 3),
                          round(float(width), 3)))
    found.sort(key=lambda o: o[1])
    return tuple(found[:MAX_OBSTACLES])


def _choose_heading(headings, reach, previous_heading) -> float:
    best = float(reach.max())
    tol = max(TIE_MIN_M, TIE_TOLERANCE * best)
    cand = np.nonzero(reach >= best - tol)[0]
    absd = np.abs(headings[cand])
    cand = cand[absd <= absd.min() + 1e-9]
    if len(cand) > 1:
        ref = 1.0 if previous_heading is None else previous_heading
        cand = cand[np.argsort(np.abs(headings[cand] - ref), kind="stable")]
    return float(headings[cand[0]])


def _alpha(tau_s: float) -> float:
    return 1.0 if tau_s <= 0 else 1.0 - math.exp(-1.0 / (FRAME_RATE * tau_s))


def advise(disparity: np.ndarray, accessible: np.ndarray, camera: Camera, *,
           corridor_width: float = 0.8, stop_distance: float = 1.5, max_range: float = 10.0,
           previous: Advice | None = None) -> Advice:
    """Free distance, heading and obstacles for one frame (see the module docstring).

    Parameters
    ----------
    disparity : ndarray (H, W)
        Left disparity map in pixels; values ``<= 0`` (or NaN) are invalid.
    accessible : ndarray (H, W), bool or uint8
        The accessible section (non-zero = accessible), e.g. GroundDetector's ``outMask``.
    camera : Camera
        The rectified left camera (``Camera.from_calibration``).
    corridor_width : float
        Width in metres of the corridor the user needs (0.8 m: a person with a cane).
    stop_distance : float
        ``blocked`` when the free distance is below it (metres).
    max_range : float
        Distances are capped here (metres).
    previous : Advice, optional
        The last frame's advice: smoothing, hysteresis and the ground-plane fallback.

    Returns
    -------
    Advice
        ``free_distance_m``, ``heading_deg`` (positive = right), ``blocked``, ``obstacles``
        as ``(bearing_deg, distance_m, width_m)`` nearest first, and the plane used.

    Examples
    --------
    >>> from bvs.testing.scenes import ground_plane
    >>> d = ground_plane((192, 256), focal=200.0, baseline=0.12, height=1.4, pitch=0.4)
    >>> a = advise(d, d > 0, Camera(200.0, 0.12, 127.5, 95.5))
    >>> a.free_distance_m, a.heading_deg, a.blocked
    (10.0, 0.0, False)
    """
    disparity = np.asarray(disparity)
    if disparity.ndim != 2:
        raise BVSError(f"advise: the disparity map must be 2-D, got shape {disparity.shape}")
    if disparity.dtype.kind != "f":
        disparity = disparity.astype(np.float32)
    if not (corridor_width > 0 and stop_distance >= 0 and max_range > BIN_START_M):
        raise BVSError(f"advise: corridor_width ({corridor_width}) must be > 0, stop_distance "
                       f"({stop_distance}) >= 0 and max_range ({max_range}) > {BIN_START_M}")
    mask = _as_mask(accessible, disparity.shape)
    stride, off = _stride(disparity.shape)
    n = int(round(MAX_HEADING_DEG / HEADING_STEP_DEG))
    headings = np.arange(-n, n + 1) * HEADING_STEP_DEG
    plane = fit_ground_plane(disparity, mask, camera, stride)
    source = "fit"
    if plane is None and previous is not None and previous.plane is not None:
        plane, source = previous.plane, "previous"
    frame = 0 if previous is None else previous.frame + 1
    common = dict(corridor_width=corridor_width, stop_distance=stop_distance,
                  max_range=max_range, frame=frame)
    if plane is None:
        reach = np.zeros(len(headings))
        reach.flags.writeable = False
        headings.flags.writeable = False
        return Advice(0.0, 0.0, True, (), None, "none", headings, reach, 0.0, 0.0, 0.0,
                      **common)
    lower, lut = _bins(max_range)
    g, fwd, right = plane.axes
    nang = int(round(180.0 / OBSTACLE_BIN_DEG))
    counts, minobs, pcount, pmin = _accumulate(
        disparity, mask, stride, off, camera.focal_px, camera.baseline_m, camera.cx, camera.cy,
        g, plane.height_m, fwd, right, np.radians(headings), corridor_width / 2, max_range, lut,
        len(lower), OBSTACLE_MIN_HEIGHT, OBSTACLE_MAX_HEIGHT, math.radians(OBSTACLE_BIN_DEG),
        nang, DISPARITY_MARGIN_PX)
    reach = _reach(counts, minobs, lower, max_range, MIN_POINTS, GAP_BINS)
    k0 = n
    raw_free = float(reach[k0])
    prev_heading = None if previous is None else previous.target_heading_deg
    raw_heading = _choose_heading(headings, reach, prev_heading)
    free, target, heading = raw_free, raw_heading, raw_heading
    if previous is not None:
        if free > previous.free_distance_m:         # rise slowly, fall at once
            free = previous.free_distance_m + _alpha(TAU_RISE_S) * (
                free - previous.free_distance_m)
        k_prev = int(np.argmin(np.abs(headings - previous.target_heading_deg)))
        k_raw = int(np.argmin(np.abs(headings - raw_heading)))
        margin = max(0.5, SWITCH_MARGIN * reach[k_prev])
        tol = max(TIE_MIN_M, TIE_TOLERANCE * reach[k_prev])
        better = reach[k_raw] > reach[k_prev] + margin
        straighter = abs(raw_heading) < abs(headings[k_prev]) and \
            reach[k_raw] >= reach[k_prev] - tol
        target = raw_heading if better or straighter else float(headings[k_prev])
        heading = previous.heading_deg + _alpha(TAU_HEADING_S) * (
            target - previous.heading_deg)
    threshold = stop_distance + (STOP_HYSTERESIS_M if previous is not None and
                                 previous.blocked else 0.0)
    blocked = free < threshold
    reach.flags.writeable = False
    headings.flags.writeable = False
    return Advice(round(free, 4), round(heading, 4), bool(blocked),
                  _obstacles(pcount, pmin, max_range), plane, source, headings, reach,
                  raw_free, raw_heading, target, **common)


def ground_point_to_image(plane: Plane, camera: Camera, right_m, forward_m) -> np.ndarray:
    """Image positions ``(u, v)`` (N, 2) of ground points given in ground coordinates.

    NaN where the point is behind the camera.
    """
    g, fwd, right = plane.axes
    r = np.atleast_1d(np.asarray(right_m, float))
    s = np.atleast_1d(np.asarray(forward_m, float))
    P = r[:, None] * right + s[:, None] * fwd + plane.height_m * g
    Z = P[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(Z > 1e-3, camera.focal_px * P[:, 0] / Z + camera.cx, np.nan)
        v = np.where(Z > 1e-3, camera.focal_px * P[:, 1] / Z + camera.cy, np.nan)
    return np.stack([u, v], axis=1)
