"""Help texts of every `bvs` subcommand: no doubled `%%` in the rendered help, and every
positional and option has a help line."""

from __future__ import annotations

import argparse

import pytest

from bvs.cli.main import build_parser


def _parsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ("bvs",)):
    """``(path, parser, choice_helps)`` for the parser and every subparser below it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


def _all():
    return list(_parsers(build_parser()))


def _ids():
    return [" ".join(path) for path, _ in _all()]


@pytest.mark.parametrize("path,parser", _all(), ids=_ids())
def test_rendered_help_has_no_doubled_percent(path, parser):
    text = parser.format_help()
    assert "%%" not in text, f"{' '.join(path)} --help shows '%%'"
    assert "%(" not in text, f"{' '.join(path)} --help shows an unexpanded %(...)"


@pytest.mark.parametrize("path,parser", _all(), ids=_ids())
def test_every_argument_has_a_help_line(path, parser):
    missing = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction | argparse._VersionAction):
            continue
        if isinstance(action, argparse._SubParsersAction):
            # each subcommand gets its line in the parent's list
            for choice in action._choices_actions:
                if not (choice.help or "").strip():
                    missing.append(f"subcommand {choice.dest}")
            continue
        name = "/".join(action.option_strings) or action.metavar or action.dest
        if action.help == argparse.SUPPRESS:
            missing.append(f"{name} (hidden)")
        elif not (action.help or "").strip():
            missing.append(name)
    assert not missing, f"{' '.join(path)}: no help line for {', '.join(map(str, missing))}"


def test_the_walk_sees_every_subcommand():
    paths = {" ".join(p) for p, _ in _all()}
    for cmd in ("bvs run", "bvs eval", "bvs dataset import", "bvs dataset check", "bvs sim",
                "bvs modules", "bvs stereo", "bvs config"):
        assert cmd in paths


def test_the_checks_catch_a_bad_parser():
    p = argparse.ArgumentParser(prog="x", description="frame_%%05d.png")
    p.add_argument("dataset")
    p.add_argument("--rate", help="in %%")
    assert "%%" in p.format_help()                        # descriptions are not %-expanded
    assert [a.dest for a in p._actions if not a.help] == ["dataset"]
