"""Calibration: pattern detection, (stereo) calibration, rectification, calibration files.

Functional core of the CalibrationCV module (thesis section 3.4.2).
"""

from .calibfile import (
    REQUIRED_KEYS,
    StereoCalibration,
    is_identity_map,
    load_calibration,
    rectify_maps,
    rectify_pair,
    save_calibration,
)
from .calibrate import (
    CameraCalibration,
    StereoReport,
    calibrate_camera,
    calibrate_single,
    calibrate_stereo,
    pair_detections,
    view_errors,
)
from .guide import CalibrationGuide, serpentine_order
from .patterns import PATTERNS, Detection, PatternSpec, detect, detect_two_stage, render_pattern
from .session import CalibrationSession, StepResult
from .shots import SHOT_PATTERN, draw_grid_overlay, load_shots, save_shot

__all__ = [
    "PATTERNS", "REQUIRED_KEYS", "SHOT_PATTERN", "CalibrationGuide", "CalibrationSession",
    "CameraCalibration", "StepResult",
    "Detection", "PatternSpec", "StereoCalibration", "StereoReport", "calibrate_camera",
    "calibrate_single", "calibrate_stereo", "detect", "detect_two_stage", "draw_grid_overlay",
    "is_identity_map",
    "load_calibration", "load_shots", "pair_detections", "rectify_maps", "rectify_pair",
    "render_pattern", "save_calibration", "save_shot", "serpentine_order", "view_errors",
]
