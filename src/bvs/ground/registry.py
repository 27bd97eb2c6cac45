"""The registry of ground detectors: one name, typed parameters, one score function.

A detector turns a disparity map (and optionally the left image, the camera and its
state from the previous frame) into a **score map**: per pixel, higher = less
accessible. A pixel is predicted accessible at threshold ``t`` when ``score <= t``; the
detector's default operating threshold is the default of one of its parameters
(:attr:`Detector.threshold_param`). The thesis' critical threshold (thesis 4.3) is such
a score, so ``thesis`` is the reference entry; it also has a *block fast path*: its
score is constant over blocks and returned as :class:`BlockScore`, which the evaluation
sweeps at block level.

Built-in detectors (registered on first use): ``thesis`` (thesis 4.1.3-4.1.4),
``vdisparity`` (Labayrade et al. 2002), ``ransac_plane`` (Se & Brady 2002), ``normals``
(after Fan et al. 2021, 3F2N) and ``refined`` (this project; see docs/ground.md).

    >>> from bvs.ground import registry
    >>> det = registry.get("thesis")
    >>> det.default_threshold == float(np.pi / 8)
    True
    >>> y = np.mgrid[0:64, 0:64][0].astype(np.float32)
    >>> bool((det.score(0.2 * y) <= det.default_threshold).all())
    True
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..parameters import ParamSet
from ..suggest import did_you_mean
from .gradient import expand_blocks

__all__ = ["BlockScore", "Detector", "Output", "get", "names", "register"]


@dataclass(frozen=True)
class BlockScore:
    """A score that is constant over the blocks of a grid anchored at the bottom-left
    corner (:func:`bvs.ground.block_grid`, edge strips as :func:`bvs.ground.expand_blocks`).
    """

    values: np.ndarray
    block_size: int
    shape: tuple[int, int]

    def pixels(self) -> np.ndarray:
        """The score at pixel resolution."""
        return expand_blocks(self.values, self.shape, self.block_size)


@dataclass(frozen=True)
class Output:
    """What a detector returns for one frame.

    Exactly one of ``pixels`` (an ``(H, W)`` float map) and ``blocks`` is set; ``state``
    is handed back to the detector with the next frame (None for stateless ones);
    ``extra`` holds detector-specific results (e.g. the thesis' ``GroundResult``).
    """

    pixels: np.ndarray | None = None
    blocks: BlockScore | None = None
    state: Any = None
    extra: Any = None

    @property
    def score(self) -> np.ndarray:
        """The score map at pixel resolution (float)."""
        if self.pixels is not None:
            return self.pixels
        assert self.blocks is not None
        return self.blocks.pixels()


#: ``fn(disparity, params, *, image, camera, state) -> Output``; ``params`` is complete
#: and typed (defaults filled in by :meth:`Detector.resolve`).
ScoreFunction = Callable[..., Output]


@dataclass(frozen=True)
class Detector:
    """One registered ground detector.

    Parameters
    ----------
    name : str
        Registry name (``bvs eval --detector NAME``, ``GroundDetector.method``).
    params : ParamSet
        Its typed, documented parameters with defaults.
    fn : callable
        ``fn(disparity, params, *, image=None, camera=None, state=None) -> Output``.
    threshold_param : str
        The parameter whose value is the operating threshold of the score.
    summary : str
        One line for listings and the README.
    reference : str
        The publication it follows.
    needs_camera : bool
        True when ``fn`` needs a :class:`bvs.guide.Camera` (from the dataset's calib.yml).
    threshold_of : callable, optional
        ``params -> threshold`` when the threshold is not simply ``params[threshold_param]``
        (the thesis' ``max_deviation_degrees``).
    """

    name: str
    params: ParamSet
    fn: ScoreFunction
    threshold_param: str
    summary: str = ""
    reference: str = ""
    needs_camera: bool = False
    threshold_of: Callable[[Mapping[str, Any]], float] | None = field(default=None,
                                                                         repr=False)

    @property
    def section(self) -> str:
        """The ``--set`` section of its parameters: ``ground.NAME``."""
        return f"ground.{self.name}"

    @property
    def default_threshold(self) -> float:
        """The default operating threshold."""
        return self.threshold(self.resolve())

    def resolve(self, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """All parameters, defaults overridden by ``overrides`` (names or aliases, typed
        values as from :func:`bvs.parameters.parse_assignments`)."""
        out = self.params.defaults()
        for key, value in (overrides or {}).items():
            p = self.params.find(key, f"detector {self.name}")
            out[p.name] = p.typed(value, f"{self.section}.{p.name}")
        return out

    def threshold(self, params: Mapping[str, Any]) -> float:
        """The operating threshold under the complete parameters ``params``."""
        if self.threshold_of is not None:
            return float(self.threshold_of(params))
        return float(params[self.threshold_param])

    def run(self, disparity: np.ndarray, params: Mapping[str, Any] | None = None, *,
            image: np.ndarray | None = None, camera: Any = None, state: Any = None) -> Output:
        """Score one frame; ``params`` are overrides of the defaults."""
        if self.needs_camera and camera is None:
            raise ConfigError(f"detector {self.name}: needs the camera (a calibration file, "
                              "e.g. the dataset's calib.yml)")
        return self.fn(np.asarray(disparity), self.resolve(params), image=image,
                       camera=camera, state=state)

    def score(self, disparity: np.ndarray, params: Mapping[str, Any] | None = None,
              **kwargs: Any) -> np.ndarray:
        """The score map of one frame at pixel resolution (see :meth:`run`)."""
        return self.run(disparity, params, **kwargs).score

    def mask(self, disparity: np.ndarray, params: Mapping[str, Any] | None = None,
             **kwargs: Any) -> np.ndarray:
        """The accessible section at the operating threshold (bool, image size)."""
        full = self.resolve(params)
        out = self.run(disparity, full, **kwargs)
        t = self.threshold(full)
        if out.blocks is not None:     # compare per block, expand the booleans only
            b = out.blocks
            return expand_blocks(b.values <= t, b.shape, b.block_size)
        return out.pixels <= t

    def sources(self) -> list[Path]:
        """The source files its results depend on (for the evaluation cache key): the
        module of ``fn`` and the modules it imports from ``bvs.ground``."""
        mod = inspect.getmodule(self.fn)
        here = Path(__file__).parent
        files = {Path(__file__), here / "gradient.py", here / "section.py"}
        if mod is not None and getattr(mod, "__file__", None):
            files.add(Path(mod.__file__))
            for value in vars(mod).values():
                m = inspect.getmodule(value)
                f = getattr(m, "__file__", None) if m is not None else None
                if f and Path(f).parent == here:
                    files.add(Path(f))
        return sorted(files)


_REGISTRY: dict[str, Detector] = {}
_BUILTIN = ("thesis", "vdisparity", "plane", "normals", "refined")
_loaded = False


def register(detector: Detector) -> Detector:
    """Add a detector (a later registration under the same name replaces it)."""
    _REGISTRY[detector.name] = detector
    return detector


def _load_builtin() -> None:
    global _loaded
    if not _loaded:
        _loaded = True
        for mod in _BUILTIN:
            importlib.import_module(f"{__package__}.{mod}")


def names() -> list[str]:
    """Registered detector names, the thesis' first."""
    _load_builtin()
    return sorted(_REGISTRY, key=lambda n: (n != "thesis", n))


def get(name: str) -> Detector:
    """The detector called ``name``; a ConfigError with the closest name otherwise."""
    _load_builtin()
    key = name.strip().lower()
    if key not in _REGISTRY:
        raise ConfigError(f"unknown ground detector {name!r}{did_you_mean(key, names())}; "
                          f"known: {', '.join(names())}")
    return _REGISTRY[key]
