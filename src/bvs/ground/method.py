"""The ``GroundDetector`` module's side of the registry: options for every detector's
parameters, and one frame of a registered detector other than the thesis'.

Options are named ``<detector><Param>`` in camelCase (``refinedCell``,
``vdisparityMinVotes``, ``ransacPlaneMaxTilt``), derived from each detector's one
parameter declaration; the thesis keeps its own (``blockSize``, ``maxDeviation``, ...).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import registry
from .visualise import tint_mask

__all__ = ["check_method", "execute_method", "method_options", "option_name", "render_mask",
           "run_method"]


def _camel(text: str) -> str:
    head, *rest = text.split("_")
    return head + "".join(w[:1].upper() + w[1:] for w in rest)


def option_name(detector: str, param: str) -> str:
    """``("ransac_plane", "max_tilt")`` → ``"ransacPlaneMaxTilt"``."""
    p = _camel(param)
    return _camel(detector) + p[:1].upper() + p[1:]


def method_options(option_type: Any) -> dict[str, Any]:
    """``{option name: option_type(type, default, doc, min=, max=)}`` for the parameters
    of every registered detector but the thesis'."""
    out = {}
    for name in registry.names():
        if name == "thesis":
            continue
        for p in registry.get(name).params:
            out[option_name(name, p.name)] = option_type(
                p.type, p.default, f"{name}: {p.doc}", min=p.low, max=p.high)
    return out


def render_mask(mask: np.ndarray, disparity: np.ndarray | None = None,
                image: np.ndarray | None = None, alpha: float = 0.45) -> np.ndarray:
    """BGR overlay: ``mask`` tinted green over the image (or the coloured disparity)."""
    return tint_mask(mask, disparity, image, alpha)


def run_method(module: Any, disparity: np.ndarray, image: np.ndarray | None,
               camera: Any) -> tuple[np.ndarray, np.ndarray, registry.Output]:
    """Score one frame with ``module.method``, its options as parameters and its state
    kept on the module (``_ground_state``). Returns ``(mask, score, output)``."""
    det = registry.get(module.method)
    params = {p.name: getattr(module, option_name(det.name, p.name)) for p in det.params}
    out = det.run(disparity, params, image=image, camera=camera,
                  state=getattr(module, "_ground_state", None))
    module._ground_state = out.state
    score = out.score
    return score <= det.threshold(det.resolve(params)), score, out


def check_method(module: Any) -> Any:
    """At setup: the detector of ``module.method`` (a ModuleConfigError naming the
    option when unknown) and the camera from ``module.calibration`` when it needs one."""
    from ..errors import BVSError, ModuleConfigError

    try:
        det = registry.get(module.method)
    except BVSError as e:
        raise ModuleConfigError(module.id, "method", str(e)) from None
    module._ground_state = None
    module._ground_camera = None
    module._ground_method = module.method
    if det.needs_camera:
        if not module.calibration:
            raise ModuleConfigError(module.id, "calibration", f"detector {det.name} needs "
                                    "the camera: set calibration to a calibration file")
        from ..guide import Camera

        try:
            module._ground_camera = Camera.from_calibration(module.calibration)
        except BVSError as e:
            raise ModuleConfigError(module.id, "calibration", str(e)) from None
    return det


def execute_method(module: Any, disparity: np.ndarray, image: np.ndarray | None = None,
                   stamp: int | None = None) -> None:
    """One frame of a registered detector on the GroundDetector's outputs (``outAngles``
    is the thesis' only).

    ``image`` is the left image of the disparity's frame (the module matches it by
    capture stamp), None for none; every output is sent with ``stamp``, the disparity's
    (None: the framework's pass-on rule).
    """
    if getattr(module, "_ground_method", None) != module.method:   # set up, or changed
        check_method(module)
    mask, score, _ = run_method(module, disparity, image, module._ground_camera)
    if module.outMask.active:
        module.outMask.send(mask.astype(np.uint8) * 255, stamp=stamp)
    if module.outScore.active:
        module.outScore.send(score.astype(np.float32, copy=False), stamp=stamp)
    if module.out1.active:
        module.out1.send(render_mask(mask, disparity, image), stamp=stamp)
