"""The stereo matchers, declared once: ``bvs stereo --method``, ``bvs eval --stereo``,
the StereoELAS and StereoCV modules and the eval cache fingerprint all read this.

A matcher is a :class:`Method`: its name, the ``--set`` section of its parameters
(``elas`` or ``sgbm``), the typed parameters (:class:`bvs.parameters.ParamSet`), its
presets and default preset, and ``match`` / ``match_pair``. Adding a matcher is one
:func:`register` call (see ``DESIGN.md``, "Where a new thing goes").

Examples
--------
>>> get("elas").default_preset
'thesis'
>>> get("sgbm3way").section, get("sgbm3way").params is get("bm").params
('sgbm', True)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import BVSError
from ..parameters import ParamSet
from ..suggest import did_you_mean
from .params import ALGORITHMS as OPENCV_ALGORITHMS
from .params import PARAMETERS as OPENCV_PARAMETERS

__all__ = ["Method", "get", "names", "opencv_names", "register", "sections"]


@dataclass(frozen=True)
class Method:
    """One stereo matcher.

    ``pair(left, right, preset, params) -> (D1, D2)`` and optionally ``left_only(...)
    -> D1`` implement it; call :meth:`match` / :meth:`match_pair`, which check the
    preset and parameter names. Parameters are typed values (text is converted at the
    edge, by :meth:`parse` or the module options).
    """

    name: str
    doc: str
    section: str
    params: ParamSet
    pair: Callable[..., tuple[np.ndarray, np.ndarray]]
    left_only: Callable[..., np.ndarray] | None = None
    presets: Mapping[str, str] = field(default_factory=dict)  # name -> one-line doc
    default_preset: str | None = None
    grey: bool = True                       # matches grey images (colour is converted)
    packages: tuple[str, ...] = ()          # the code its results depend on (eval cache)
    compile_pending: Callable[[], bool] | None = None   # a slow first call is due
    compile_message: str = ""
    available: Callable[[], bool] = lambda: True

    def preset_name(self, preset: str | None) -> str | None:
        """``preset`` checked (any case), or the default one."""
        if preset is None:
            return self.default_preset
        if not self.presets:
            raise BVSError(f"stereo method {self.name!r} has no presets (got {preset!r})")
        key = preset.lower()
        if key not in self.presets:
            raise BVSError(f"unknown {self.name} preset {preset!r}"
                           f"{did_you_mean(key, self.presets)}; choose one of "
                           f"{', '.join(self.presets)}")
        return key

    def _check(self, params: Mapping[str, Any]) -> None:
        for name in params:
            if name not in self.params.names():
                self.params.find(name, f"stereo method {self.name}")  # raises, with a hint

    def match(self, left: np.ndarray, right: np.ndarray, preset: str | None = None,
              **params: Any) -> np.ndarray:
        """The left disparity map (float32 px, invalid -10)."""
        self._check(params)
        p = self.preset_name(preset)
        if self.left_only is not None:
            return self.left_only(left, right, p, params)
        return self.pair(left, right, p, params)[0]

    def match_pair(self, left: np.ndarray, right: np.ndarray, preset: str | None = None,
                   **params: Any) -> tuple[np.ndarray, np.ndarray]:
        """The left and right disparity maps (float32 px, invalid -10)."""
        self._check(params)
        return self.pair(left, right, self.preset_name(preset), params)

    def parse(self, assignments: list[str], origin: str = "--set") -> dict[str, Any]:
        """Typed parameters from ``SECTION.NAME=VALUE`` texts of this method's section."""
        from ..parameters import parse_assignments

        return parse_assignments(assignments, {self.section: self.params},
                                 unavailable=unavailable_sections(self), origin=origin
                                 )[self.section]


_REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    """Add a matcher (a name already taken is an error)."""
    if method.name in _REGISTRY:
        raise BVSError(f"stereo method {method.name!r} is already registered")
    _REGISTRY[method.name] = method
    return method


def names() -> tuple[str, ...]:
    """Every registered matcher, ELAS first."""
    return tuple(_REGISTRY)


def get(name: str) -> Method:
    """The matcher called ``name`` (any case); unknown names get the closest match."""
    try:
        return _REGISTRY[name.lower()]
    except KeyError:
        raise BVSError(f"unknown stereo method {name!r}{did_you_mean(name, _REGISTRY)}; "
                       f"choose one of {', '.join(_REGISTRY)}") from None


def opencv_names() -> tuple[str, ...]:
    """The OpenCV matchers (the StereoCV module's ``algorithm`` choices)."""
    return tuple(n for n, m in _REGISTRY.items() if m.params is OPENCV_PARAMETERS)


def sections() -> dict[str, ParamSet]:
    """Every ``--set`` section of the matchers and its parameters."""
    out: dict[str, ParamSet] = {}
    for m in _REGISTRY.values():
        out.setdefault(m.section, m.params)
    return out


def unavailable_sections(method: Method) -> dict[str, str]:
    """The other matchers' sections, with what they need, for ``--set`` messages."""
    out: dict[str, str] = {}
    for section in sections():
        if section != method.section:
            users = [n for n, m in _REGISTRY.items() if m.section == section]
            out[section] = (f"{section} parameters are for the stereo method(s) "
                            f"{', '.join(users)}, not {method.name}")
    return out


# -- ELAS -------------------------------------------------------------------------------

def _elas_pair(left, right, preset, params):
    from .. import elas  # lazy: numba compiles on first use

    return elas.match(left, right, elas.Params.preset(preset), **params)


def _elas_pending() -> bool:
    from .. import elas

    return elas.compile_pending()


def _register_elas() -> None:
    from ..elas.cache import COMPILE_MESSAGE
    from ..elas.params import DEFAULT_PRESET, PARAMETERS, PRESET_DOCS

    register(Method(
        "elas", "ELAS (Geiger et al. 2010), numba", "elas", PARAMETERS, _elas_pair,
        presets=PRESET_DOCS, default_preset=DEFAULT_PRESET, grey=True,
        packages=("bvs.elas",), compile_pending=_elas_pending,
        compile_message=COMPILE_MESSAGE))


# -- OpenCV -------------------------------------------------------------------------------

_OPENCV_DOCS = {
    "sgbm": "OpenCV semi-global matching, 5 paths (Hirschmüller 2008)",
    "sgbm3way": "OpenCV semi-global matching, 3-way (faster)",
    "hh": "OpenCV semi-global matching, full 8 paths",
    "hh4": "OpenCV semi-global matching, 4 paths",
    "bm": "OpenCV block matching (Konolige 1997)",
    "cuda_bm": "OpenCV CUDA block matching",
    "cuda_bp": "OpenCV CUDA belief propagation",
    "cuda_csbp": "OpenCV CUDA constant-space belief propagation",
}


def _cuda_available() -> bool:
    from . import matchers

    return matchers.cuda_available()


def _opencv(name: str) -> Method:
    # The declarations come from .params; .matchers (OpenCV) is imported when matching.
    def pair(left, right, preset, params):
        from . import matchers

        return matchers.match_pair(left, right, name, **params)

    def left_only(left, right, preset, params):
        from . import matchers

        return matchers.match(left, right, name, **params)

    available = _cuda_available if name.startswith("cuda") else (lambda: True)
    return Method(name, _OPENCV_DOCS[name], "sgbm", OPENCV_PARAMETERS, pair, left_only,
                  grey=name == "bm" or name.startswith("cuda"), packages=("bvs.stereo",),
                  available=available)


_register_elas()
for _name in OPENCV_ALGORITHMS:
    register(_opencv(_name))
