"""elas.Params: one declaration of the 23 parameters (types, defaults, docs) and presets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bvs import elas
from bvs.elas.params import _p, parameters_of


def test_parameters_are_derived_from_the_fields():
    fields = dataclasses.fields(elas.Params)
    assert [p.name for p in elas.PARAMETERS] == [f.name for f in fields] == list(
        elas.PARAM_NAMES)
    defaults = elas.Params()
    for p, f in zip(elas.PARAMETERS, fields, strict=True):
        assert p.type.__name__ == f.type and p.default == getattr(defaults, f.name)
        assert p.doc and p.doc == f.metadata["doc"]


def test_a_new_field_appears_in_the_declarations():
    @dataclasses.dataclass
    class More(elas.Params):
        new_knob: int = _p(7, "a knob added later")

    names = {p.name for p in parameters_of(More)}
    assert names - set(elas.PARAM_NAMES) == {"new_knob"}
    assert parameters_of(More).find("NEW_KNOB").doc == "a knob added later"


def test_presets_live_in_one_table():
    assert elas.DEFAULT_PRESET == "thesis"
    assert set(elas.PRESETS) == set(elas.PRESET_DOCS) == {"thesis", "robotics", "middlebury"}
    for name, changes in elas.PRESETS.items():
        p = elas.Params.preset(name)
        assert p == elas.Params().replace(**changes)
        assert set(changes) <= set(elas.PARAM_NAMES)
    assert elas.Params.thesis() == elas.Params.preset("thesis")
    assert elas.Params.robotics() == elas.Params()


def test_values_are_typed():
    p = elas.Params(disp_max=np.int64(64), beta=1, add_corners=np.bool_(True))
    assert (type(p.disp_max), type(p.beta), type(p.add_corners)) == (int, float, bool)
    for bad in ({"add_corners": 1}, {"disp_max": True}, {"disp_max": "64"},
                {"gamma": "3"}, {"filter_median": "on"}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            elas.Params(**bad)


def test_unknown_name_gets_a_suggestion():
    with pytest.raises(ValueError, match="did you mean 'disp_max'"):
        elas.Params().replace(dispmax=3)
