"""StereoELAS: ELAS disparity maps of a rectified stereo pair (thesis section 4.1.2).

A thin adapter over :func:`bvs.elas.match`. ``preset`` picks the parameter set
(``thesis``, the original BVS module's settings, by default, as ``bvs stereo`` and
``bvs eval``); every ELAS parameter can be overridden by its own name
(``disp_max = 128``) in the config or with ``set`` at runtime. The parameter options are
derived from :class:`bvs.elas.Params`' fields, so a new field is a new option.

Geometry options:

- ``discardTopLines`` / ``discardBottomLines`` cut that many rows from the top /
  bottom of both images before matching (e.g. a car bonnet at the bottom). The outputs
  keep the input height; the cut rows are invalid (-10). (The original module cut the
  bottom rows when asked for the top ones and vice versa.)
- ``scalingFactor`` (0 < s <= 1) downscales both images before matching (cv2.INTER_AREA).
  The outputs then have the downscaled size, and their disparities are in pixels of that
  downscaled image: they are *not* multiplied back by 1/s.

``outR`` (the right disparity map) is post-processed and sent only when something is
connected to it.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

import bvs
from bvs import elas
from bvs.errors import BVSError
from bvs.parameters import attach
from bvs.stereo import receive_pair, registry, to_gray

_ELAS = registry.get("elas")


class StereoELAS(bvs.Module):
    """ELAS disparity (Geiger et al. 2010): float32 px, invalid = -10."""

    inL = bvs.Input(np.ndarray, doc="left rectified image (grey or BGR)")
    inR = bvs.Input(np.ndarray, doc="right rectified image (grey or BGR)")
    outL = bvs.Output(np.ndarray, doc="left disparity, float32 px, invalid -10")
    outR = bvs.Output(np.ndarray, doc="right disparity (computed only when connected)")

    preset = bvs.Option(str, _ELAS.default_preset, "parameter preset: " + "; ".join(
        f"{k} ({v})" for k, v in _ELAS.presets.items()), choices=tuple(_ELAS.presets))
    scalingFactor = bvs.Option(float, 1.0, "downscale both images by this factor before "
                               "matching (0 < s <= 1; outputs stay at that scale)")
    discardTopLines = bvs.Option(int, 0, "rows cut from the top before matching (output -10)")
    discardBottomLines = bvs.Option(int, 0, "rows cut from the bottom before matching "
                                    "(output -10)")
    # the 23 ELAS parameters (disp_max, ...) are attached below from elas.PARAMETERS,
    # i.e. from elas.Params' fields and their docs; unset (None) = the preset's value

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._params: elas.Params | None = None
        self.last_ms = 0.0

    def params(self) -> elas.Params:
        """The ELAS parameters: the preset with every option that is set."""
        if self._params is None:
            overrides = {p.name: getattr(self, p.name) for p in elas.PARAMETERS
                         if getattr(self, p.name) is not None}
            try:
                self._params = elas.Params.preset(self.preset).replace(**overrides)
            except ValueError as exc:
                raise BVSError(f"module {self.id!r}: {exc}") from None
        return self._params

    def setup(self) -> None:
        if _ELAS.compile_pending is not None and _ELAS.compile_pending():
            self.log.info("%s", _ELAS.compile_message)
        if not 0 < self.scalingFactor <= 1:
            raise BVSError(f"module {self.id!r}: option scalingFactor must be in (0, 1], got "
                           f"{self.scalingFactor}")
        if self.discardTopLines < 0 or self.discardBottomLines < 0:
            raise BVSError(f"module {self.id!r}: discardTopLines / discardBottomLines must "
                           "be >= 0")
        self.params()

    def on_option_changed(self, name: str, old, new) -> None:
        self._params = None

    def compute(self, left: np.ndarray, right: np.ndarray,
                want_right: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Disparity maps of one pair, with the module's geometry options applied."""
        left = to_gray(np.asarray(left), f"module {self.id!r}: input inL")
        right = to_gray(np.asarray(right), f"module {self.id!r}: input inR")
        if left.shape != right.shape:
            raise BVSError(f"module {self.id!r}: inL {left.shape} and inR {right.shape} differ "
                           "in size")
        h, w = left.shape
        top, bottom = self.discardTopLines, self.discardBottomLines
        if top + bottom > h - 16:
            raise BVSError(f"module {self.id!r}: discarding {top}+{bottom} of {h} rows leaves "
                           "too little to match")
        s = float(self.scalingFactor)
        out_h, out_w = max(1, round(h * s)), max(1, round(w * s))
        top_s, bottom_s = round(top * s), round(bottom * s)
        crop = slice(top, h - bottom)
        left, right = left[crop], right[crop]
        if s != 1.0:
            size = (out_w, out_h - top_s - bottom_s)
            left = cv2.resize(left, size, interpolation=cv2.INTER_AREA)
            right = cv2.resize(right, size, interpolation=cv2.INTER_AREA)
        p = self.params()
        if not want_right and not p.postprocess_only_left:
            p = p.replace(postprocess_only_left=True)  # D1 does not depend on D2's filters
        d1, d2 = elas.match(left, right, p)
        sub = 2 if p.subsampling else 1
        full_h, full_w = out_h // sub, out_w // sub
        r0 = top_s // sub

        def pad(d):
            out = np.full((full_h, full_w), -10.0, np.float32)
            rows = min(d.shape[0], full_h - r0)
            out[r0:r0 + rows, :d.shape[1]] = d[:rows, :full_w]
            return out

        return pad(d1), (pad(d2) if want_right else None)

    def execute(self) -> bvs.Status:
        pair = receive_pair(self.inL, self.inR)
        if pair is None:
            return bvs.Status.NOINPUT
        left, right = pair
        t0 = time.perf_counter()
        d1, d2 = self.compute(left, right, want_right=self.outR.active)
        self.last_ms = (time.perf_counter() - t0) * 1e3
        self.log.debug("ELAS %dx%d in %.1f ms", d1.shape[1], d1.shape[0], self.last_ms)
        self.outL.send(d1)
        if d2 is not None:
            self.outR.send(d2)
        return bvs.Status.OK


attach(StereoELAS, {p.name: bvs.Option(p.type, None, f"{p.doc} (unset: the preset's value)")
                    for p in elas.PARAMETERS})
