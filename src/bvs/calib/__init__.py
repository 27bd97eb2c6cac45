"""Calibration: pattern detection, (stereo) calibration, rectification, calibration files.

Functional core of the CalibrationCV module (thesis section 3.4.2).
"""

from .calibfile import (
    REQUIRED_KEYS,
    StereoCalibration,
    load_calibration,
    rectify_maps,
    rectify_pair,
    save_calibration,
)

__all__ = [
    "REQUIRED_KEYS", "StereoCalibration", "load_calibration", "rectify_maps", "rectify_pair",
    "save_calibration",
]
