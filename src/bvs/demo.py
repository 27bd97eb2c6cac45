"""``make demo``: the thesis pipeline (figure 4.1) end to end on a synthetic sample.

1. Render a small sample with ``bvs sim`` (2 videos x 90 frames at 514x384),
   cached under ``data/sample/``.
2. Run the chain of ``examples/guidance.conf`` headless: capture, rectification, ELAS,
   ground detection (thesis figure 4.1), then Guide, Speech and Sonify (issue 12): a
   video of the accessible section with the advice drawn on it (corridor, heading
   arrow, free distance), and the guidance WAV (speech and sonification mixed; the
   speech only where espeak-ng exists).
3. Evaluate the detector on the sample with ELAS disparities (``bvs eval``).
4. Print where everything went and the x̄ row of the results table.

Run from the repository root: ``python -m bvs.demo``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

SAMPLE_VIDEOS = ["sidewalk", "flower_box"]
FRAMES = 90
SCALE = 0.5
# Thesis figure 4.14, row x̄, in the order of KEYS.
THESIS_MEAN = (0.852, 0.753, 0.873, 0.861, 0.842, 0.828, 0.837, 0.784)
KEYS = [("auc_roc", "∫ROC"), ("auc_pr", "∫PR"), ("f05_best", "F̂0.5"), ("f05_fixed", "F0.5"),
        ("f1_best", "F̂1"), ("f1_fixed", "F1"), ("acc_best", "Acc best"),
        ("acc_fixed", "Acc π/8")]


def _say(msg: str) -> None:
    print(f"[demo] {msg}", flush=True)


def _sample_stamp() -> str:
    """Identifies the sample: its settings and the renderer's source code."""
    import hashlib

    from . import sim

    h = hashlib.sha1(f"{SAMPLE_VIDEOS} {FRAMES} {SCALE} seed=0".encode())
    for src in sorted(Path(sim.__file__).parent.glob("*.py")):
        h.update(src.read_bytes())
    return h.hexdigest()


def make_sample(sample: Path) -> None:
    """Render the sample once; later runs reuse it while the renderer is unchanged."""
    from .sim import generate

    stamp_file = sample / ".bvs-sample-stamp"
    stamp = _sample_stamp()
    if stamp_file.exists() and stamp_file.read_text().strip() == stamp:
        _say(f"using the cached sample in {sample}")
        return
    _say(f"rendering {len(SAMPLE_VIDEOS)} synthetic walks x {FRAMES} frames into {sample}")
    generate(sample, videos=SAMPLE_VIDEOS, frames=FRAMES, scale=SCALE, seed=0)
    stamp_file.write_text(stamp + "\n")


def demo_config(conf: Path):
    """``examples/guidance.conf`` with the advice drawn over the ground detector's picture
    (``ground.out1`` with the image, instead of the bare left image), so that one video
    shows the accessible section and the advice. Unchanged if its lines differ."""
    import re

    from .config import Config

    text = conf.read_text()

    def edit(line: str) -> str:
        if re.match(r"\s*modules\s*\+?=\s*ground\(", line) and ".inImage(" not in line:
            return line.rstrip() + ".inImage(calib.out1)"
        if re.match(r"\s*modules\s*\+?=\s*guide\(", line):
            return line.replace(".inImage(calib.out1)", ".inImage(ground.out1)")
        return line

    text = "\n".join(edit(line) for line in text.splitlines()) + "\n"
    return Config.from_string(text, name=str(conf), base_dir=str(conf.parent))


def run_pipeline(conf: Path, out: Path) -> tuple[Path, Path | None]:
    """Run the guidance chain headless; return the video and the guidance WAV paths."""
    import cv2
    import numpy as np

    from .framework import BVS
    from .guide import audio, speech

    video = out / "ground_detection.avi"
    speech_wav, sonify_wav = out / "guidance_speech.wav", out / "guidance_sonify.wav"
    for stale in (speech_wav, sonify_wav):
        stale.unlink(missing_ok=True)
    overrides = [f"video_writer.videoFiles={video}", f"speech.wavFile={speech_wav}",
                 f"sonify.wavFile={sonify_wav}", "speech.play=off", "sonify.play=off"]
    with BVS(config=demo_config(conf), overrides=overrides) as system:
        guide = system.module("guide")
        snapshot = None
        while not system.stopped:
            if system.step(1) == 0:
                break
            if system.info.round == 45 and guide.out1.value is not None:
                snapshot = np.array(guide.out1.value)
        rounds = system.info.round
    if snapshot is not None:
        cv2.imwrite(str(out / "ground_detection_frame.png"), snapshot)
    _say(f"pipeline ran {rounds} rounds")
    why = speech.speech_unavailable()      # Speech then writes a silent track
    if why:
        _say(f"no speech in the guidance WAV: {why} (make speech installs espeak-ng)")
    parts = [p for p in ((sonify_wav,) if why else (speech_wav, sonify_wav)) if p.is_file()]
    if not parts:
        return video, None
    return video, audio.mix_wavs(parts, out / "guidance.wav")


def main() -> int:
    root = Path.cwd()
    sample = root / "data" / "sample"
    out = root / "out" / "demo"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    make_sample(sample)
    t1 = time.perf_counter()

    _say("running examples/guidance.conf (thesis figure 4.1 + Guide, Speech, Sonify) headless")
    video, wav = run_pipeline(root / "examples" / "guidance.conf", out)
    t2 = time.perf_counter()

    from .eval import evaluate

    _say("evaluating the ground detection with ELAS disparities (bvs eval)")
    results = evaluate(sample, out / "eval", stereo="elas", workers=min(2, os.cpu_count() or 1))
    t3 = time.perf_counter()

    mean = results["overall"]["mean"]
    weighted = results["overall"].get("frame_weighted_mean", {})
    print()
    print(f"video of the pipeline output : {video} (accessible section + advice)")
    print(f"one frame of it              : {out / 'ground_detection_frame.png'}")
    if wav is not None:
        print(f"guidance WAV (speech + sound) : {wav}")
    print(f"results table                : {out / 'eval' / 'table.md'} (and table.csv)")
    print(f"results as JSON              : {out / 'eval' / 'results.json'}")
    print(f"ROC/PR curves                : {out / 'eval' / 'plots' / 'roc_pr_grid.png'}")
    print(f"best/worst frame examples    : {out / 'eval' / 'examples'}")
    print("the same pipeline, live in the browser: "
          ".venv/bin/bvs run examples/ground_detection.conf --gui  (docs/gui.md)")
    print()
    header = " | ".join(f"{label:>8}" for _, label in KEYS)
    print(f"{'':<22}| {header}")
    print(f"{'x̄ (mean over videos)':<22}| " + " | ".join(f"{mean[k]:8.3f}" for k, _ in KEYS))
    if weighted:
        print(f"{'frame-weighted mean':<22}| "
              + " | ".join(f"{weighted[k]:8.3f}" for k, _ in KEYS))
    print(f"{'thesis x̄ (Flower-Box)':<22}| " + " | ".join(
        f"{v:8.3f}" for v in THESIS_MEAN))
    print()
    _say(f"done in {t3 - t0:.0f} s (sample {t1 - t0:.0f} s, pipeline {t2 - t1:.0f} s, "
         f"evaluation {t3 - t2:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
