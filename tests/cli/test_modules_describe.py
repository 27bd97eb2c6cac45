"""``bvs modules --describe`` of a library whose connectors come from its options, and of
its shell commands."""

from __future__ import annotations

import json

from bvs.cli.main import main


def test_describe_player_names_its_dynamic_outputs_and_commands(capsys):
    assert main(["modules", "--describe", "Player"]) == 0
    out = capsys.readouterr().out
    assert "    outputs out1..outN, one per channel: those listed in `channels`" in out
    assert any(ln.split()[:3] == ["seek", "SECONDS", "continue"] for ln in out.splitlines())
    assert any(ln.split()[:3] == ["skip", "[N]", "leave"] for ln in out.splitlines())
    assert out.index("shell commands:") < out.index("options:")
    assert main(["modules", "--describe", "Player", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["dynamic_connectors"].startswith("outputs out1..outN")
    assert sorted(data["commands"]) == ["back", "rate", "rewind", "seek", "skip"]
    assert main(["modules", "--describe", "Counter", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["dynamic_connectors"] == "" and data["commands"] == {}
