"""README.md and docs/*.md as a new user reads them: every relative link resolves, and the
exit codes README lists for `bvs run` are the ones `bvs run --help` documents."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bvs.cli.cmd_run import EXIT_CODES

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _words(text: str) -> str:
    """Lower-case words only: markdown backticks, line breaks and punctuation aside."""
    return " ".join(re.findall(r"[a-z0-9]+", text.lower()))


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_resolve(page):
    text = page.read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)\s]+)\)", text) + re.findall(r'src="([^"]+)"', text)
    missing = [link for link in links if not re.match(r"[a-z]+:", link)
               and link.split("#")[0] and not (page.parent / link.split("#")[0]).exists()]
    assert not missing, f"{page.name}: links to missing files: {missing}"


def test_readme_lists_the_exit_codes_of_bvs_run():
    help_codes = dict(re.findall(r"^  (\d+)\s+(.*?)(?=^  \d+\s|^the last line)",
                                 EXIT_CODES, re.M | re.S))
    assert set(help_codes) == {"0", "1", "2", "130"}
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| (\d+) \| (.*) \|$", readme, re.M))
    assert set(rows) == set(help_codes), rows
    for code, meaning in help_codes.items():
        # the same words, but the help's "(Module.fault, e.g." may be shortened to "(e.g."
        want = _words(meaning.replace("Module.fault, ", ""))
        assert _words(rows[code]) == want, code
