"""The 23 ELAS parameters and their presets (Geiger et al., ACCV 2010; reference/elas.md).

This file is the one place both are declared: each field carries its one-line doc
(``metadata["doc"]``), :data:`PARAMETERS` derives the typed declarations from the
fields (the ``StereoELAS`` options and ``--set elas.NAME=VALUE`` read it), and
:data:`PRESETS` holds every preset as the fields it changes from the defaults.
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..parameters import Param, ParamSet

__all__ = ["DEFAULT_PRESET", "PARAMETERS", "PARAM_NAMES", "PRESETS", "PRESET_DOCS", "Params",
           "parameters_of"]


def _p(default: Any, doc: str) -> Any:
    return field(default=default, metadata={"doc": doc})


@dataclass
class Params:
    """ELAS parameters. The field defaults are libelas' ROBOTICS preset.

    Values are typed: ``int`` fields take integers, ``float`` fields numbers, ``bool``
    fields booleans. Text from a config file or ``--set`` is converted at that edge
    (:func:`bvs.config.convert` through :data:`PARAMETERS`), never here. See
    ``reference/elas.md`` (table "Parameters (23) and the two presets").

    Examples
    --------
    >>> Params.middlebury().gamma
    5.0
    >>> Params.robotics().replace(disp_max=64).disp_max
    64
    """

    disp_min: int = _p(0, "smallest disparity searched")
    disp_max: int = _p(255, "largest disparity searched")
    support_threshold: float = _p(0.85, "uniqueness ratio of support matches")
    support_texture: int = _p(10, "minimum texture of a support point candidate")
    candidate_stepsize: int = _p(5, "grid step of support candidates (px)")
    incon_window_size: int = _p(5, "consistency-filter window (grid cells)")
    incon_threshold: int = _p(5, "disparity difference counted as consistent")
    incon_min_support: int = _p(5, "consistent neighbours needed")
    add_corners: bool = _p(False, "add support points at the image corners")
    grid_size: int = _p(20, "cell size of the disparity candidate grid (px)")
    beta: float = _p(0.02, "image likelihood weight")
    gamma: float = _p(3.0, "prior constant")
    sigma: float = _p(1.0, "prior standard deviation (px)")
    sradius: float = _p(2.0, "prior search radius (sigmas)")
    match_texture: int = _p(1, "minimum texture for dense matching (0 = off)")
    lr_threshold: int = _p(2, "left/right consistency tolerance (px)")
    speckle_sim_threshold: float = _p(1.0, "disparity similarity within a speckle")
    speckle_size: int = _p(200, "segments smaller than this (px) are removed")
    ipol_gap_width: int = _p(3, "largest gap filled by interpolation (px)")
    filter_median: bool = _p(False, "final median filter")
    filter_adaptive_mean: bool = _p(True, "final adaptive mean filter")
    postprocess_only_left: bool = _p(True, "skip post-processing of the right map")
    subsampling: bool = _p(False, "match every second pixel and row (half size)")
    # Constants reference/elas.md does not give (or gives differently), with provenance.
    # "reference behaviour": read off libelas' outputs in shared/data/elas (both sets);
    # evidence in docs/elas.md. None of them is fitted to the oracle.
    match_border: int = _p(2, "pixels and match targets closer than this to the left/right "
                              "border are not matched (px; reference behaviour)")
    prior_max_slope: float = _p(0.7, "planes this steep along the rows, in either image, get "
                                     "no prior (reference/elas.md's 0.7; row slope only: "
                                     "reference behaviour)")
    amean_near: float = _p(2.0, "adaptive-mean neighbours closer than this (px) weigh 2 "
                                "(reference behaviour; reference/elas.md's 4-|d| does not fit)")
    amean_far: float = _p(8.0, "adaptive-mean neighbours closer than this (px) weigh 1, "
                               "farther ones 0 (reference behaviour)")
    # Not an ELAS parameter: how many numba threads one match uses (the maps do not
    # depend on it). 0: the cores not reserved for other work (bvs.elas.threads.resolve).
    threads: int = _p(0, "numba threads per match (0 = the cores not reserved for other "
                         "pools, see bvs.elas.threads)")

    def __post_init__(self) -> None:
        for f in fields(self):
            setattr(self, f.name, _typed(f.name, _KINDS[f.type], getattr(self, f.name)))
        if self.disp_min < 0 or self.disp_max < self.disp_min:
            raise ValueError(
                f"ELAS needs 0 <= disp_min <= disp_max, got {self.disp_min}, {self.disp_max}")
        for name in ("candidate_stepsize", "grid_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"ELAS parameter {name} must be >= 1")
        for name in ("match_border", "threads"):
            if getattr(self, name) < 0:
                raise ValueError(f"ELAS parameter {name} must be >= 0")
        if self.beta <= 0 or self.sigma <= 0 or self.gamma <= 0:
            raise ValueError("ELAS parameters beta, gamma and sigma must be > 0")

    @classmethod
    def robotics(cls) -> Params:
        """The ROBOTICS preset (libelas default): sparse, filtered output."""
        return cls.preset("robotics")

    @classmethod
    def middlebury(cls) -> Params:
        """The MIDDLEBURY preset: dense output, gaps filled, median filter."""
        return cls.preset("middlebury")

    @classmethod
    def thesis(cls) -> Params:
        """The settings of the original BVS ``StereoELAS`` module (Koester 2013), the
        default of ``bvs stereo``, ``bvs eval`` and the ``StereoELAS`` module.

        ROBOTICS with ``support_threshold`` 0.95, ``postprocess_only_left`` off,
        ``add_corners`` on and ``ipol_gap_width`` 30.
        """
        return cls.preset("thesis")

    @classmethod
    def preset(cls, name: str) -> Params:
        """The preset called ``name`` (one of :data:`PRESETS`, any case)."""
        try:
            changes = PRESETS[name.lower()]
        except (KeyError, AttributeError):
            raise ValueError(
                f"unknown ELAS preset {name!r}; choose one of {', '.join(PRESETS)}") from None
        return cls(**changes)

    def replace(self, **overrides) -> Params:
        """A copy with some parameters changed; unknown names raise ValueError."""
        unknown = sorted(set(overrides) - set(PARAM_NAMES))
        if unknown:
            from ..suggest import did_you_mean

            hint = did_you_mean(unknown[0], PARAM_NAMES) if len(unknown) == 1 else ""
            raise ValueError(f"unknown ELAS parameter(s): {', '.join(unknown)}{hint}")
        return dataclasses.replace(self, **overrides)


_KINDS = {"int": int, "float": float, "bool": bool}


def _typed(name: str, kind: type, value: Any) -> Any:
    """``value`` as ``kind``, refusing text and other types (parse at the edge)."""
    if kind is bool:
        if isinstance(value, bool | np.bool_):
            return bool(value)
    elif isinstance(value, bool | np.bool_):
        pass
    elif kind is int and isinstance(value, numbers.Integral):
        return int(value)
    elif kind is int and isinstance(value, numbers.Real):
        raise ValueError(f"ELAS parameter {name} must be an integer, got {value!r}")
    elif kind is float and isinstance(value, numbers.Real):
        return float(value)
    article = "an" if kind is int else "a"
    raise ValueError(f"ELAS parameter {name} must be {article} {kind.__name__}, got {value!r} "
                     f"({type(value).__name__}); text is converted where it is read "
                     "(bvs.config.convert)")


PRESETS: dict[str, dict[str, Any]] = {
    "thesis": {"support_threshold": 0.95, "postprocess_only_left": False,
               "add_corners": True, "ipol_gap_width": 30},
    "robotics": {},
    "middlebury": {"support_threshold": 0.95, "add_corners": True, "gamma": 5.0,
                   "sradius": 3.0, "match_texture": 0, "ipol_gap_width": 5000,
                   "filter_median": True, "filter_adaptive_mean": False,
                   "postprocess_only_left": False},
}
"""Every ELAS preset: the fields it changes from the defaults (ROBOTICS)."""

PRESET_DOCS: dict[str, str] = {
    "thesis": "the original BVS StereoELAS settings (Koester 2013)",
    "robotics": "libelas' ROBOTICS: sparse, filtered output",
    "middlebury": "libelas' MIDDLEBURY: dense output, gaps filled, median filter",
}

DEFAULT_PRESET = "thesis"
"""The preset of ``bvs stereo``, ``bvs eval`` and the ``StereoELAS`` module.

``Params()`` and ``match(params=None)`` keep the libelas defaults (ROBOTICS), the
reference the parity tests and benchmarks measure against."""

PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Params))

def parameters_of(cls: type = Params) -> ParamSet:
    """The typed declarations of a parameter dataclass' fields (type, default, doc)."""
    return ParamSet("ELAS parameter", tuple(
        Param(f.name, _KINDS[f.type], f.default, f.metadata.get("doc", ""))
        for f in fields(cls)))


PARAMETERS = parameters_of(Params)
"""The typed declarations derived from :class:`Params`' fields and docs."""
