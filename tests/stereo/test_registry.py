"""The stereo registry is the one list of matchers: every reader derives from it."""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import pytest

from bvs import elas
from bvs.errors import BVSError
from bvs.eval import frame as frame_mod
from bvs.eval.sources import DATASET_SOURCES, sources
from bvs.modules.StereoCV import StereoCV
from bvs.modules.StereoELAS import StereoELAS
from bvs.stereo import PARAMETERS, registry


def _choices(module, dest):
    parser = argparse.ArgumentParser()
    module.register(parser.add_subparsers())
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    (p,) = sub.choices.values()
    return next(a for a in p._actions if a.dest == dest).choices


def test_contents():
    names = registry.names()
    assert names[0] == "elas"
    assert {"elas", "sgbm", "sgbm3way", "bm", "hh", "hh4"} <= set(names)
    assert registry.get("ELAS").default_preset == elas.DEFAULT_PRESET == "thesis"
    assert set(registry.get("elas").presets) == set(elas.PRESETS)
    assert registry.get("elas").params is elas.PARAMETERS
    assert all(registry.get(n).params is PARAMETERS for n in registry.opencv_names())
    assert registry.sections() == {"elas": elas.PARAMETERS, "sgbm": PARAMETERS}
    with pytest.raises(BVSError, match="did you mean 'sgbm'"):
        registry.get("sgmb")


def test_every_reader_uses_it():
    from bvs.cli import cmd_eval, cmd_stereo

    assert tuple(_choices(cmd_stereo, "method")) == registry.names()
    assert tuple(_choices(cmd_stereo, "preset")) == tuple(elas.PRESETS)
    assert tuple(_choices(cmd_eval, "stereo")) == sources() == (*registry.names(),
                                                                *DATASET_SOURCES)
    cv_opts = {o.name: o for o in StereoCV.declared_options()}
    assert cv_opts["algorithm"].choices == registry.opencv_names()
    assert {p.name for p in PARAMETERS} <= set(cv_opts)
    assert all(cv_opts[p.name].default == p.default for p in PARAMETERS)
    el_opts = {o.name: o for o in StereoELAS.declared_options()}
    assert el_opts["preset"].default == registry.get("elas").default_preset
    assert el_opts["preset"].choices == tuple(registry.get("elas").presets)


def test_a_registered_matcher_reaches_eval_and_its_fingerprint(monkeypatch):
    def pair(left, right, preset, params):
        d = np.full(left.shape, float(params.get("numDisparities", 1)), np.float32)
        return d, d

    fake = dataclasses.replace(registry.get("bm"), name="fake", pair=pair, left_only=None,
                               packages=("bvs.testing",))
    monkeypatch.setitem(registry._REGISTRY, "fake", fake)
    assert "fake" in sources()
    left = np.zeros((20, 30), np.uint8)
    assert fake.match(left, left, numDisparities=32).max() == 32
    fp = frame_mod.code_fingerprint.__wrapped__     # uncached
    base = fp("fake")
    monkeypatch.setitem(registry._REGISTRY, "fake",
                        dataclasses.replace(fake, packages=("bvs.testing", "bvs.stereo")))
    assert fp("fake") != base                        # the entry's packages are hashed
    monkeypatch.setitem(registry._REGISTRY, "fake", fake)
    assert fp("fake") == base


def test_match_checks_names_and_presets():
    left = np.zeros((40, 60), np.uint8)
    with pytest.raises(BVSError, match="unknown SGBM parameter 'numdisp'"):
        registry.get("sgbm").match(left, left, numdisp=16)
    with pytest.raises(BVSError, match="no presets"):
        registry.get("sgbm").match(left, left, "thesis")
    with pytest.raises(BVSError, match="did you mean 'thesis'"):
        registry.get("elas").match(left, left, "thesys")
