"""The README's screenshot of the live GUI on the figure 4.1 pipeline.

``python -m bvs.web.gui_screenshot docs/img/gui.png`` renders a small ``bvs sim`` sample
(or uses ``--sample DIR``), runs ``examples/ground_detection.conf`` on it with the GUI,
opens four viewports in headless Chromium (``/usr/bin/chromium`` through Playwright)
and saves the page. Needs the ``playwright`` package and a Chromium.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
CHROMIUM = "/usr/bin/chromium"
BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                "--disable-background-networking", "--disable-component-update"]


def figure_4_1_overrides(sample: Path, out: Path, loop: bool = True) -> list[str]:
    """``--set`` overrides that point examples/ground_detection.conf at ``sample``."""
    img = sample / "img" / "{FOLDER}"
    return [f"video.imageFiles={img}/frame_{{FRAME}}.png, {img}/frame_{{FRAME}}R.png",
            f"calib.directory={sample}", f"video_writer.videoFiles={out / 'gui.avi'}",
            f"video.loop={'on' if loop else 'off'}"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bvs.web.gui_screenshot")
    p.add_argument("png", type=Path)
    p.add_argument("--sample", type=Path, help="a bvs sim dataset (default: render one)")
    args = p.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from ..framework import BVS
    from ..sim import generate
    from .gui import start_gui

    with tempfile.TemporaryDirectory() as tmp:
        sample = args.sample
        if sample is None:
            sample = Path(tmp) / "sample"
            generate(sample, videos=["sidewalk"], frames=12, scale=0.5, seed=0, supersample=1,
                     progress=False)
        system = BVS(config=str(EXAMPLES / "ground_detection.conf"),
                     overrides=figure_4_1_overrides(sample.resolve(), Path(tmp)), log=False)
        srv = start_gui(system)
        try:
            system.step(2)
            with sync_playwright() as pw:
                b = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                       args=BROWSER_ARGS)
                page = b.new_page(viewport={"width": 1400, "height": 1000})
                page.goto(srv.url)
                page.wait_for_selector("#app[data-state=ready]")
                for key in ("cap.out1", "elas.outL", "ground.outMask", "ground.out1"):
                    page.click(f'.port.out[data-key="{key}"]')
                system.step(1)   # the mask is built once its viewport's tap reads it
                page.wait_for_selector('.viewport[data-key="ground.outMask"][data-shown]')
                page.select_option('.viewport[data-key="ground.outMask"] select', "cap.out1")
                page.click('g.node[data-module="ground"] rect.box')
                page.fill("#step-n", "3")
                page.click("#b-step")                      # a command and its reply
                page.wait_for_selector("#app[data-commands='1']", timeout=60000)
                page.click("#b-run")
                time.sleep(4)
                page.click("#b-pause")
                page.wait_for_selector("#app[data-commands='3']", timeout=60000)
                time.sleep(1.5)
                args.png.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(args.png), full_page=True)
                b.close()
        finally:
            srv.shutdown()
            system.quit()
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
