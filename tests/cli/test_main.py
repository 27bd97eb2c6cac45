"""The ``bvs`` entry point: every listed subcommand must exist."""

from __future__ import annotations

import pytest

from bvs.cli import main as cli_main


def test_every_listed_subcommand_registers():
    parser = cli_main.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) >= {"run", "config", "modules"}
    assert len(sub.choices) >= len(cli_main.COMMANDS)


def test_a_missing_subcommand_module_fails_loudly(monkeypatch):
    monkeypatch.setattr(cli_main, "COMMANDS", (*cli_main.COMMANDS, "nosuchcommand"))
    with pytest.raises(ImportError, match="subcommand 'nosuchcommand'.*bvs.cli.cmd_nosuchcommand "
                                          "is missing"):
        cli_main.build_parser()


def test_a_reader_that_stops_reading_is_no_error():
    """`bvs config CONF --json | head -1`: stdout closed early is not an error message."""
    import os
    import subprocess

    from tests.support.cli import bvs_command

    read, write = os.pipe()
    os.close(read)   # the reader went away before bvs wrote a byte: every write is EPIPE
    try:
        proc = subprocess.run([*bvs_command(), "modules"], stdout=write,
                              stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write)
    assert "error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == 141, proc.stderr   # 128 + SIGPIPE, as a killed pipe writer
