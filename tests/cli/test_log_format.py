"""Every tool logs in the framework's format, ``[level|name] message``."""

from __future__ import annotations

import subprocess
import sys

from bvs.testing.scenes import make_dataset


def test_eval_logs_like_the_framework(tmp_path):
    ds = make_dataset(tmp_path / "ds")
    cmd = [sys.executable, "-m", "bvs.cli.main", "eval", str(ds), "--stereo", "gt",
           "--quiet", "--no-plots", "--workers", "1", "--out", str(tmp_path / "o")]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300)
    again = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300)
    lines = [ln for ln in again.stderr.splitlines() if "from the cache" in ln]
    assert lines and lines[0].startswith("[2|eval] "), again.stderr
