"""ELAS stereo matching in Python + numba (Geiger, Roser & Urtasun, ACCV 2010).

``match(left, right, params=None, **overrides) -> (D1, D2)`` computes the left and
right disparity maps of a rectified grey pair; ``Params`` holds the 23 parameters,
:data:`PRESETS` the presets ``thesis`` (:data:`DEFAULT_PRESET`, the tools' default),
``robotics`` (the ``Params()`` defaults) and ``middlebury``, and :data:`PARAMETERS`
their typed declarations with docs (the ``StereoELAS`` options and ``--set elas.*``).

The stages live in one module each: :mod:`.descriptor`, :mod:`.support`,
:mod:`.triangulation`, :mod:`.grid`, :mod:`.dense`, :mod:`.postprocess`.
Hot loops are compiled with ``numba.njit(nogil=True, cache=True)``, so calls from
several threads run in parallel and the compiled code is cached on disk. The first call
in a process with an empty cache compiles for about 25 s (2-core machine);
:func:`compile_pending` tells beforehand, so the tools can say so. With the cache
filled, import takes 0.25 s and the first call 0.15 s. See ``docs/elas.md`` for the
speed, the parity with libelas and where the oracle corrected ``reference/elas.md``.
Importing the package loads only the parameters; :func:`match` and the kernels load numba
on first use (the pipeline of stages is :mod:`.matching`).
"""

from __future__ import annotations

import importlib
from typing import Any

from .params import DEFAULT_PRESET, PARAM_NAMES, PARAMETERS, PRESET_DOCS, PRESETS, Params

#: loaded on first use, since they import numba (``--help`` texts, configs and the
#: parameter tools need only the parameters): name -> (submodule, attribute or None)
_LAZY = {"match": ("matching", "match"), "resolve_params": ("matching", "resolve_params"),
         "compile_pending": ("cache", "compile_pending"),
         "COMPILE_MESSAGE": ("cache", "COMPILE_MESSAGE"), "threads": ("threads", None),
         "cache": ("cache", None)}

__all__ = ["COMPILE_MESSAGE", "DEFAULT_PRESET", "PARAMETERS", "PARAM_NAMES", "PRESETS",
           "PRESET_DOCS", "Params", "compile_pending", "match", "resolve_params", "threads"]


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module_name, attribute = _LAZY[name]
    module = importlib.import_module(f"{__name__}.{module_name}")
    value = module if attribute is None else getattr(module, attribute)
    globals()[name] = value     # once per name
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
