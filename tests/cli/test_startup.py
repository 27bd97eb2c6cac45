"""Every `bvs` call builds all subcommand parsers: that, and `import bvs`, must not import
the heavy packages (numba, OpenCV, matplotlib, Dask, the web server), which the
commands import when they run."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

HEAVY = ("numba", "cv2", "matplotlib", "dask", "distributed", "uvicorn", "starlette", "scipy")


def _imported_after(code: str) -> list[str]:
    """The HEAVY packages in ``sys.modules`` after running ``code`` in a fresh Python."""
    script = textwrap.dedent(code) + textwrap.dedent(f"""
        import json, sys
        print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))
        """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_bvs_is_light():
    assert _imported_after("import bvs") == []


@pytest.mark.parametrize("argv", [
    None,                                              # build the parser only
    ["run", "x.conf", "--no-shell"],
    ["config", "x.conf", "--check"],
    ["stereo", "l.png", "r.png", "-o", "out.npz"],     # defaults are not checked: no registry
    ["eval", "data", "--out", "o"],
    ["sweep", "data", "--grid", "ground.block_size=8,16", "--out", "o"],
    ["dataset", "check", "data"],
], ids=lambda a: "build" if a is None else a[0])
def test_building_and_parsing_import_no_heavy_package(argv):
    parse = "" if argv is None else f"parser.parse_args({argv!r})"
    assert _imported_after(f"""
        from bvs.cli.main import build_parser
        parser = build_parser()
        parser.format_help()
        {parse}
        """) == []


def test_the_check_sees_a_heavy_import():
    # the check can fail: a parser that needs the stereo registry imports OpenCV (its
    # matchers' parameters), though not numba: the ELAS presets come without the kernels
    assert _imported_after("""
        from bvs.cli.main import build_parser
        build_parser().parse_args(["stereo", "l.png", "r.png", "-o", "o.npz", "--preset",
                                   "thesis"])
        """) == ["cv2"]
