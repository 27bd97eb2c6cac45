"""bvs.cli.lazy: choices and help texts read only when used or shown."""

from __future__ import annotations

import argparse

import pytest

from bvs.cli.lazy import Choices, Help, HelpFormatter


def _parser(calls: list[str]) -> argparse.ArgumentParser:
    def values():
        calls.append("choices")
        return ("a", "b")

    def text():
        calls.append("help")
        return "one of a, b (100 % lazy)"

    p = argparse.ArgumentParser(prog="t", formatter_class=HelpFormatter)
    p.add_argument("--x", choices=Choices(values), metavar="X", help=Help("one of", text))
    return p


def test_nothing_is_read_to_build_or_to_parse_without_the_option():
    calls: list[str] = []
    assert _parser(calls).parse_args([]).x is None
    assert calls == []


def test_choices_are_read_once_when_the_option_is_given(capsys):
    calls: list[str] = []
    p = _parser(calls)
    assert p.parse_args(["--x", "b"]).x == "b"
    with pytest.raises(SystemExit):
        p.parse_args(["--x", "c"])
    assert "invalid choice: 'c' (choose from 'a', 'b')" in capsys.readouterr().err
    assert calls == ["choices"]


def test_help_is_rendered_when_shown_with_a_literal_percent():
    calls: list[str] = []
    text = _parser(calls).format_help()
    assert "one of a, b (100 % lazy)" in text
    assert "help" in calls      # (argparse also reads the choices to show a help)


def test_the_stand_in_is_the_help_line_for_code_that_only_reads_it():
    h = Help("short", lambda: "long")
    assert isinstance(h, str) and h.strip() == "short" and h.render() == "long"
