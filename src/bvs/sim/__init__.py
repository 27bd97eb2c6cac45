"""Synthetic stereo walks with exact ground truth (``bvs sim``).

A procedural scene (ground with ramps, slopes, curbs and steps; boxes; vertical
cylinders; thin bars; moving pedestrian and cyclist slabs) is ray cast analytically for
both cameras of a stereo rig carried by a walking person. Textures are functions of the
surface point, so both views agree; ground-truth disparity is ``f·B/Z`` of the left
view, and the label is the directly accessible section (:mod:`bvs.sim.labels`).

Public API: :func:`generate` writes a dataset in the thesis layout, :func:`render_frame`
renders one frame in memory, :data:`SCENES` lists the 20 thesis videos
(:data:`THESIS_VIDEOS`) and the guidance walks (:data:`GUIDANCE_WALKS`,
:mod:`bvs.sim.guidance_walks`).
"""

from .camera import Rig, Walk, make_rig
from .frame import Frame, render_frame
from .labels import accessible_section
from .photometric import Photometric
from .scenes import GUIDANCE_WALKS, SCENES, THESIS_VIDEOS, resolve_name
from .writer import generate, write_calibration

__all__ = [
    "GUIDANCE_WALKS", "SCENES", "THESIS_VIDEOS", "Frame", "Photometric", "Rig", "Walk",
    "accessible_section", "generate", "make_rig", "render_frame", "resolve_name",
    "write_calibration",
]
