"""Accessible-section (ground) detection from a disparity map, thesis chapter 4.1.

Pure functions on numpy arrays, no framework dependency:

- :func:`detect` → :class:`GroundResult` (block gradients, angles, deviation,
  critical threshold, accessible blocks; pixel ``mask`` / ``score``);
- :func:`accessible_section` (bool mask), :func:`critical_threshold` (score map);
- the steps: :func:`kernel_bands`, :func:`block_gradients`, :func:`block_angles`,
  :func:`block_deviation`, :func:`critical_blocks`, :func:`accessible_blocks`,
  :func:`expand_blocks`;
- :func:`render` for the BGR visualisation of the GroundDetector module;
- :data:`PARAMETERS`: the detector's typed parameters, declared once (the
  GroundDetector options and ``bvs eval --set ground.*``), :func:`max_deviation`;
- :mod:`bvs.ground.registry`: every ground detector by name (``thesis``, the baselines
  ``vdisparity``, ``ransac_plane``, ``normals``, and ``refined``), see docs/ground.md.
"""

from . import registry
from .gradient import block_gradients, block_grid, expand_blocks, kernel_bands, valid_disparity
from .params import PARAMETERS, max_deviation
from .section import (
    DEFAULT_BLOCK_SIZE,
    DEFAULT_MAX_DEVIATION,
    DEFAULT_MIN_VALID_FRACTION,
    GroundResult,
    accessible_blocks,
    accessible_section,
    block_angles,
    block_deviation,
    critical_blocks,
    critical_threshold,
    detect,
)
from .visualise import PREDICTION_COLOURS, prediction_classes, render

__all__ = [
    "DEFAULT_BLOCK_SIZE", "DEFAULT_MAX_DEVIATION", "DEFAULT_MIN_VALID_FRACTION", "GroundResult",
    "PARAMETERS", "PREDICTION_COLOURS", "accessible_blocks", "accessible_section", "block_angles",
    "block_deviation", "block_gradients", "block_grid", "critical_blocks", "critical_threshold",
    "detect", "expand_blocks", "kernel_bands", "max_deviation", "prediction_classes", "registry",
    "render", "valid_disparity",
]
