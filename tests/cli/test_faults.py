"""Fault injection at the command line: a table of bad inputs, each run as a user would run
it (a fresh ``bvs`` process). Where a fault happened, no case may exit 0, and none may
answer with a Python traceback; the message must name what is at fault."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from tests.support.framework import write_conf


@dataclass
class Case:
    """One bad input: the ``bvs`` arguments, the files it needs, and what the answer names."""

    name: str
    argv: list[str]
    files: dict[str, str | bytes] = field(default_factory=dict)
    expect_rc: int | None = None        # None: any non-zero code
    mentions: tuple[str, ...] = ()      # substrings of stdout+stderr (case-insensitive)


def _conf(body: str) -> str:
    return textwrap.dedent(body).lstrip()


COUNTER = "[bvs]\nmodules = c(Counter)\nlogStatistics = off\n[c]\nlimit = 3\n"

CASES = [
    Case("run: config file missing", ["run", "missing.conf", "--no-shell"],
         mentions=("missing.conf",)),
    Case("run: syntax error", ["run", "bad.conf", "--no-shell"],
         {"bad.conf": "[bvs\nmodules = c(Counter)\n"}, mentions=("bad.conf",)),
    Case("run: unknown library", ["run", "lib.conf", "--no-shell"],
         {"lib.conf": "[bvs]\nmodules = c(Countr)\n"}, mentions=("Countr", "Counter")),
    Case("run: unknown connector", ["run", "wire.conf", "--no-shell"],
         {"wire.conf": _conf("""
             [bvs]
             modules = c(Counter)
             modules += m(Multiply).inValue(c.outt)
             """)}, mentions=("outt", "wire.conf")),
    Case("run: a system without modules", ["run", "e.conf", "--no-shell"],
         {"e.conf": "[bvs]\nlogStatistics = off\n"}, mentions=("no modules",)),
    Case("run: negative rounds", ["run", "c.conf", "--no-shell", "--rounds", "-1"],
         {"c.conf": COUNTER}, mentions=("rounds",)),
    Case("run: negative workers", ["run", "c.conf", "--no-shell", "--workers", "-3"],
         {"c.conf": COUNTER}, mentions=("workers",)),
    Case("run: negative minRoundTime", ["run", "m.conf", "--no-shell"],
         {"m.conf": COUNTER + "[bvs]\nminRoundTime = -100\n"}, mentions=("minRoundTime",)),
    Case("run: negative Counter limit", ["run", "l.conf", "--no-shell"],
         {"l.conf": "[bvs]\nmodules = c(Counter)\n[c]\nlimit = -5\n"}, mentions=("limit",)),
    Case("run: a boolean that is no boolean", ["run", "b.conf", "--no-shell"],
         {"b.conf": "[bvs]\nmodules = c(Counter)\nlogStatistics = maybe\n"},
         mentions=("logStatistics", "maybe")),
    Case("run: include loop", ["run", "a.conf", "--no-shell"],
         {"a.conf": "source b.conf\n", "b.conf": "source a.conf\n"}, mentions=("a.conf",)),
    Case("run: includes too deep", ["run", "deep0.conf", "--no-shell"],
         {f"deep{i}.conf": f"source deep{i + 1}.conf\n" for i in range(100)}
         | {"deep100.conf": COUNTER}, mentions=("include",)),
    Case("run: set on an option that does not exist", ["run", "c.conf", "--no-shell",
                                                       "--set", "c.limmit=3"],
         {"c.conf": COUNTER}, mentions=("limmit",)),
    Case("run: set without '='", ["run", "c.conf", "--no-shell", "--set", "c.limit"],
         {"c.conf": COUNTER}, mentions=("c.limit",)),
    Case("config --check: typo of modules", ["config", "t.conf", "--check"],
         {"t.conf": "[bvs]\nmodules = c(Counter)\nmodule += p(Printer).in(c.out)\n"},
         mentions=("module", "modules")),
    Case("config --check: unused section", ["config", "s.conf", "--check"],
         {"s.conf": COUNTER + "[scalr]\nfactor = 2\n"}, mentions=("scalr",)),
    Case("modules: unknown library", ["modules", "--describe", "Countr"],
         mentions=("Countr",)),
    Case("new-module: shadows a built-in", ["new-module", "Counter", "--dir", "mods"],
         mentions=("Counter",)),
    Case("stereo: missing images", ["stereo", "nol.png", "nor.png", "-o", "d.npz"],
         mentions=("nol.png",)),
    Case("stereo: unknown ELAS parameter", ["stereo", "l.png", "r.png", "-o", "d.npz",
                                             "--set", "elas.supprot_threshold=0.9"],
         mentions=("supprot_threshold",)),
    Case("stereo: bad boolean", ["stereo", "l.png", "r.png", "-o", "d.npz",
                                  "--set", "elas.subsampling=maybe"],
         mentions=("subsampling", "maybe")),
    Case("eval: dataset missing", ["eval", "nodata", "--out", "res"], mentions=("nodata",)),
    Case("dataset check: non-UTF-8 videos.txt", ["dataset", "check", "ds"],
         {"ds/videos.txt": b"caf\xe9\xff\n"}, mentions=("videos.txt",)),
    Case("dataset import: a path as name", ["dataset", "import", "a.avi", "b.avi", "--out",
                                            "ds", "--name", "../evil"], mentions=("name",)),
    Case("dataset import: negative start", ["dataset", "import", "a.avi", "b.avi", "--out",
                                            "ds", "--name", "walk", "--start", "-4"],
         mentions=("start",)),
    Case("label: dataset missing", ["label", "nodata", "--no-browser"], mentions=("nodata",)),
    Case("run: video writer with a FOURCC it refuses", ["run", "w.conf", "--no-shell"],
         {"w.conf": _conf("""
             [bvs]
             modules = cap(CaptureCV.src)
             modules += vid(CaptureCV.sink).in1(cap.out1)
             [src]
             mode = image
             numNodes = 1
             imageFiles = frame_{FRAME}.png
             [sink]
             mode = record
             numNodes = 1
             videoFiles = out.avi
             recordFOURCC = QQQQ
             """)}, expect_rc=1, mentions=("vid", "recordFOURCC")),
]


def _write(tmp_path: Path, files: dict[str, str | bytes]) -> None:
    for rel, content in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")


def _images(tmp_path: Path) -> None:
    import cv2

    rng = np.random.default_rng(0)
    img = rng.integers(0, 255, (48, 64), dtype=np.uint8)
    for name in ("l.png", "r.png", "frame_00000.png", "frame_00001.png"):
        cv2.imwrite(str(tmp_path / name), img)


def bvs(tmp_path: Path, argv: list[str], timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run([sys.executable, "-m", "bvs.cli.main", *argv], cwd=tmp_path,
                          capture_output=True, text=True, timeout=timeout, env=env,
                          stdin=subprocess.DEVNULL)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_bad_input_fails_cleanly(tmp_path, case):
    _images(tmp_path)
    _write(tmp_path, case.files)
    proc = bvs(tmp_path, case.argv)
    out = proc.stdout + proc.stderr
    assert "Traceback" not in out, out
    if case.expect_rc is None:
        assert proc.returncode != 0, out
    else:
        assert proc.returncode == case.expect_rc, out
    for word in case.mentions:
        assert word.lower() in out.lower(), f"{word!r} not named in:\n{out}"


MODULE_FAULTS = [
    ("a module raises (onError = skip)", "s(Status)\n[s]\nscript = OK, RAISE\n"),
    ("a module raises (onError = unload)", "s(Status)\n[s]\nscript = RAISE\nonError = unload\n"),
    ("a module raises (onError = shutdown)",
     "s(Status)\n[s]\nscript = RAISE\nonError = shutdown\n"),
]


@pytest.mark.parametrize("body", [b for _, b in MODULE_FAULTS], ids=[n for n, _ in MODULE_FAULTS])
def test_module_exception_ends_the_run_with_1(tmp_path, body):
    conf = write_conf(tmp_path, "modules = " + body)
    proc = bvs(tmp_path, ["run", str(conf), "--no-shell", "--rounds", "4"])
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    summary = [line for line in out.splitlines() if line.startswith("bvs: ")]
    assert summary and "exception" in summary[-1] and "s: 1" in summary[-1], out


def test_a_clean_run_stays_0(tmp_path):
    _write(tmp_path, {"c.conf": COUNTER})
    proc = bvs(tmp_path, ["run", "c.conf", "--no-shell"])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
