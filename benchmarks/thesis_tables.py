"""Regenerate benchmarks/thesis_tables.md: thesis figures 4.14 and 4.15 on the
full 20-scene synthetic set, with ELAS disparities and with ground-truth disparities,
and the comparison of every registered ground detector on the same frames and
disparities (``bvs eval --detector thesis,...``), with the ROC comparison figures
docs/img/detectors_roc_{elas,gt}.png.

Ground truth separates detector failures from stereo failures (thesis 4.4). The
synthetic data differ from the Flower-Box dataset, so the thesis' own x̄ row is
shown for orientation only.

Run: .venv/bin/python benchmarks/thesis_tables.py [--frames 60] [--scale 0.5]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import time
from pathlib import Path

from bvs.eval import table_md
from bvs.eval.compare import compare, comparison_md
from bvs.ground import registry
from bvs.sim import generate

HERE = Path(__file__).resolve().parent
THESIS_MEAN = "| x̄ (thesis, Flower-Box) | 0.852 | 0.753 | 0.873 | 0.861 | 0.842 | 0.828 | " \
              "0.837 | 0.784 |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60, help="frames per video (labels from 30)")
    ap.add_argument("--scale", type=float, default=0.5, help="0.5 = 514x384, 1 = 1028x768")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", default=str(HERE.parent / "data" / "thesis_sim"),
                    help="dataset folder (rendered when missing)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()

    data = Path(args.data)
    t0 = time.perf_counter()
    if not (data / "videos.txt").exists():
        generate(data, videos="all", frames=args.frames, scale=args.scale, seed=args.seed)
    t_sim = time.perf_counter() - t0
    sections = []
    timings = {}
    comparisons = {}
    names = registry.names()
    for stereo in ("gt", "elas"):
        t = time.perf_counter()
        out = HERE.parent / "out" / f"thesis_tables_{stereo}"
        both = compare(data, out, names, stereo=stereo, workers=args.workers)
        results = both["detectors"]["thesis"]
        comparisons[stereo] = both["comparison"]
        img = HERE.parent / "docs" / "img" / f"detectors_roc_{stereo}.png"
        img.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(out / "plots" / "roc_pr_comparison.png", img)
        timings[stereo] = time.perf_counter() - t
        # Nest the report's own headings under this section's.
        md = [("#" + line) if line.startswith("## ") else line
              for line in table_md(results).splitlines()]
        # Put the thesis' x̄ row right under ours in the means table.
        for i, line in enumerate(md):
            if line.startswith("| x̄ (frame-weighted)"):
                md.insert(i + 1, THESIS_MEAN)
                break
        title = {"gt": "Ground-truth disparity (detector alone)",
                 "elas": "ELAS disparity (thesis StereoELAS settings)"}[stereo]
        sections += [f"## {title}", *md[1:], ""]
    cmp = ["## All detectors (bvs eval --detector " + ",".join(names) + ")", "",
           "Every registered detector on the same frames and disparities, each at its own",
           "default operating threshold t (thesis: π/8; the others' defaults were picked on",
           "other walks, `bvs sim --seed 1`, see docs/ground.md). Per-detector tables:",
           "`out/thesis_tables_{gt,elas}/NAME/table.md`.", ""]
    for stereo, title in (("elas", "ELAS disparity (thesis StereoELAS settings)"),
                          ("gt", "Ground-truth disparity (detectors alone)")):
        cmp += [f"### {title}", "", comparison_md(comparisons[stereo]),
                f"![ROC and PR of all detectors, {stereo}](../docs/img/detectors_roc_{stereo}.png)",
                ""]
    sections += cmp
    w, h = int(round(1028 * args.scale)), int(round(768 * args.scale))
    head = [
        "# Thesis tables on the synthetic 20-scene set",
        "",
        "Thesis figures 4.14 (means) and 4.15 (standard deviations), reproduced by",
        "`benchmarks/thesis_tables.py` on walks rendered by `bvs sim --videos all`",
        f"({args.frames} frames per video at {w}x{h}, seed {args.seed}; labelled frames every",
        "5th from 30). The data differ from the thesis' Flower-Box dataset: this is a sanity",
        "view, not a claim of equality. The thesis' x̄ row is given under ours.",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; date {datetime.date.today().isoformat()}; command "
        f"`.venv/bin/python benchmarks/thesis_tables.py --frames {args.frames} "
        f"--scale {args.scale}`. Rendering took {t_sim:.0f} s (0 when cached), evaluation "
        f"{timings['gt']:.0f} s (gt) and {timings['elas']:.0f} s (elas).",
        "",
    ]
    (HERE / "thesis_tables.md").write_text("\n".join(head + sections), encoding="utf-8")
    print(f"wrote {HERE / 'thesis_tables.md'}")


if __name__ == "__main__":
    main()
