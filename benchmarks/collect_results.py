"""Assemble benchmarks/RESULTS.md from the per-area result files RESULTS-<area>.md.

Each benchmark script's latest figures live in its own RESULTS-<area>.md (with the
machine, date and command); this script puts them together in one page.
Run: .venv/bin/python benchmarks/collect_results.py
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ["framework", "elas", "ground", "sim", "eval"]


def main() -> None:
    parts = sorted(HERE.glob("RESULTS-*.md"),
                   key=lambda p: (ORDER.index(p.stem[8:]) if p.stem[8:] in ORDER else 99, p.name))
    lines = ["# Benchmark results", "",
             "Latest measured figures, one section per benchmark script. Each section names",
             "its machine, date and command. Regenerate this page with",
             "`.venv/bin/python benchmarks/collect_results.py`.", ""]
    for p in parts:
        lines += [f"<!-- from {p.name} -->", p.read_text(encoding="utf-8").strip(), ""]
    (HERE / "RESULTS.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {HERE / 'RESULTS.md'} from {len(parts)} file(s)")


if __name__ == "__main__":
    main()
