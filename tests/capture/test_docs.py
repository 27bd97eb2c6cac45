"""docs/modules.md documents every option of the base modules."""

from pathlib import Path

import pytest

from bvs.modules.CalibrationCV import CalibrationCV
from bvs.modules.CaptureCV import CaptureCV
from bvs.modules.StereoCV import StereoCV

DOC = Path(__file__).resolve().parents[2] / "docs" / "modules.md"


@pytest.mark.parametrize("cls", [CaptureCV, CalibrationCV, StereoCV])
def test_every_option_documented(cls):
    text = DOC.read_text()
    section = text[text.index(f"## {cls.__name__}"):]
    missing = [o.name for o in cls.declared_options()
               if o.name != "onError" and f"| `{o.name}` |" not in section]
    assert not missing, f"{cls.__name__} options missing from docs/modules.md: {missing}"
