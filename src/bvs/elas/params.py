"""The 23 ELAS parameters and their presets (Geiger et al., ACCV 2010; reference/elas.md)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields


@dataclass
class Params:
    """ELAS parameters. The defaults are the ROBOTICS preset.

    See ``reference/elas.md`` (table "Parameters (23) and the two presets") for the meaning
    of each field. Boolean switches accept ``0/1`` as well as ``False/True``; numbers may
    also be given as strings (``"128"``), as they come from config files.

    Examples
    --------
    >>> Params.middlebury().gamma
    5.0
    >>> Params.robotics().replace(disp_max=64).disp_max
    64
    """

    disp_min: int = 0
    disp_max: int = 255
    support_threshold: float = 0.85
    support_texture: int = 10
    candidate_stepsize: int = 5
    incon_window_size: int = 5
    incon_threshold: int = 5
    incon_min_support: int = 5
    add_corners: bool = False
    grid_size: int = 20
    beta: float = 0.02
    gamma: float = 3.0
    sigma: float = 1.0
    sradius: float = 2.0
    match_texture: int = 1
    lr_threshold: int = 2
    speckle_sim_threshold: float = 1.0
    speckle_size: int = 200
    ipol_gap_width: int = 3
    filter_median: bool = False
    filter_adaptive_mean: bool = True
    postprocess_only_left: bool = True
    subsampling: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            kind = {"int": int, "float": float, "bool": bool}[f.type]
            if isinstance(value, str):  # from a config file or --set name=value
                text = value.strip().lower()
                if kind is bool and text in ("true", "yes", "on", "false", "no", "off"):
                    value = text in ("true", "yes", "on")
                else:
                    try:
                        value = float(text)
                    except ValueError:
                        raise ValueError(f"ELAS parameter {f.name} must be a number, got "
                                         f"{value!r}") from None
            if kind is bool:
                if value not in (0, 1):
                    raise ValueError(f"ELAS parameter {f.name} must be 0/1 or a bool, got "
                                     f"{value!r}")
                value = bool(value)
            elif kind is int:
                if float(value) != int(value):
                    raise ValueError(f"ELAS parameter {f.name} must be an integer, got {value!r}")
                value = int(value)
            else:
                value = float(value)
            setattr(self, f.name, value)
        if self.disp_min < 0 or self.disp_max < self.disp_min:
            raise ValueError(
                f"ELAS needs 0 <= disp_min <= disp_max, got {self.disp_min}, {self.disp_max}")
        for name in ("candidate_stepsize", "grid_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"ELAS parameter {name} must be >= 1")
        if self.beta <= 0 or self.sigma <= 0 or self.gamma <= 0:
            raise ValueError("ELAS parameters beta, gamma and sigma must be > 0")

    @classmethod
    def robotics(cls) -> Params:
        """The ROBOTICS preset (libelas default): sparse, filtered output."""
        return cls()

    @classmethod
    def middlebury(cls) -> Params:
        """The MIDDLEBURY preset: dense output, gaps filled, median filter."""
        return cls(support_threshold=0.95, add_corners=True, gamma=5.0, sradius=3.0,
                   match_texture=0, ipol_gap_width=5000, filter_median=True,
                   filter_adaptive_mean=False, postprocess_only_left=False)

    @classmethod
    def thesis(cls) -> Params:
        """The settings of the original BVS ``StereoELAS`` module (Koester 2013).

        ROBOTICS with ``support_threshold`` 0.95, ``postprocess_only_left`` off,
        ``add_corners`` on and ``ipol_gap_width`` 30.
        """
        return cls(support_threshold=0.95, postprocess_only_left=False, add_corners=True,
                   ipol_gap_width=30)

    @classmethod
    def preset(cls, name: str) -> Params:
        """The preset called ``name`` (``robotics``, ``middlebury`` or ``thesis``)."""
        makers = {"robotics": cls.robotics, "middlebury": cls.middlebury, "thesis": cls.thesis}
        try:
            return makers[name.lower()]()
        except KeyError:
            raise ValueError(
                f"unknown ELAS preset {name!r}; choose one of {', '.join(makers)}") from None

    def replace(self, **overrides) -> Params:
        """A copy with some parameters changed; unknown names raise ValueError."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ValueError(f"unknown ELAS parameter(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **overrides)


PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Params))
