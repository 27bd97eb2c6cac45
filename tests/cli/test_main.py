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
