"""End-to-end test of ``bvs label`` in headless Chromium (Debian package ``chromium``).

Skips when /usr/bin/chromium or playwright is missing, unless BVS_REQUIRE_BROWSER=1 or
BVS_REQUIRE_SHARED=1 is set, in which case it fails.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from bvs.label import label_mask, serve

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
H, W = 60, 80


def _need(ok: bool, why: str) -> None:
    if ok:
        return
    if "1" in (os.environ.get("BVS_REQUIRE_BROWSER"), os.environ.get("BVS_REQUIRE_SHARED")):
        pytest.fail(why + " (required by BVS_REQUIRE_BROWSER/BVS_REQUIRE_SHARED)")
    pytest.skip(why + " (install it with: apt-get install -y chromium)")


@pytest.fixture(scope="module")
def browser():
    _need(Path(CHROMIUM).is_file(), f"{CHROMIUM} not found")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need(False, "python package playwright not installed")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


def make_dataset(root: Path) -> Path:
    rng = np.random.default_rng(1)
    for video, numbers in {"alpha": [30, 33, 35], "beta": [30]}.items():
        d = root / "img" / video
        d.mkdir(parents=True)
        for n in numbers:
            img = (rng.integers(0, 60, (H, W)) + np.linspace(60, 190, H)[:, None]).astype(np.uint8)
            cv2.imwrite(str(d / f"frame_{n:05d}.png"), img)
            cv2.imwrite(str(d / f"frame_{n:05d}R.png"), img)
    return root


INCLUDE = [[10, 59], [10, 20], [40, 12], [70, 20], [70, 59]]
BAND = [[0, 30], [79, 30], [79, 33], [0, 33]]          # exclude: cuts the include in two
NOTCH = [[30, 52], [50, 52], [40, 40]]                  # exclude inside the kept part
ISLAND = [[2, 2], [8, 2], [8, 8], [2, 8]]               # include, not connected to bottom


def test_label_frame_end_to_end(browser, tmp_path):
    srv = serve(make_dataset(tmp_path), port=0)
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    try:
        page.goto(srv.url)
        app = page.locator("#app")
        page.wait_for_selector("#app[data-state=ready]", timeout=10000)
        assert (app.get_attribute("data-video"), app.get_attribute("data-frame")) == ("alpha", "30")
        assert page.locator("#total").inner_text() == "0 / 3 frames labelled"
        box = page.locator("#canvas").bounding_box()
        assert box["width"] > 3 * W                          # scaled up for clicking

        def click(x, y):
            page.mouse.click(box["x"] + (x + 0.5) * box["width"] / W,
                             box["y"] + (y + 0.5) * box["height"] / H)

        def polygon(points, close="Enter"):
            for x, y in points:
                click(x, y)
            page.keyboard.press(close)

        polygon(INCLUDE[:3] + [[60, 5]])                 # a stray vertex ...
        assert app.get_attribute("data-polygons") == "1"  # ... oops, closed; undo the polygon
        page.keyboard.press("z")
        assert app.get_attribute("data-polygons") == "0"
        for x, y in INCLUDE:
            click(x, y)
        click(75, 2)
        page.keyboard.press("Backspace")                 # undo the last vertex
        assert app.get_attribute("data-vertices") == "5"
        page.keyboard.press("Enter")
        page.keyboard.press("e")
        assert app.get_attribute("data-mode") == "exclude"
        polygon(BAND)
        polygon(NOTCH, close="c")
        page.keyboard.press("m")
        assert app.get_attribute("data-mode") == "include"
        polygon(ISLAND)
        assert app.get_attribute("data-polygons") == "4"
        page.keyboard.press("s")
        page.wait_for_selector("#app[data-state=saved]", timeout=10000)

        polys = [{"mode": "include", "points": INCLUDE}, {"mode": "exclude", "points": BAND},
                 {"mode": "exclude", "points": NOTCH}, {"mode": "include", "points": ISLAND}]
        mpath = tmp_path / "meta/section/alpha/frame_00030.png"
        mask = cv2.imread(str(mpath), cv2.IMREAD_UNCHANGED)
        assert mask.dtype == np.uint8 and mask.shape == (H, W)
        np.testing.assert_array_equal(mask, label_mask((H, W), polys))
        assert set(np.unique(mask)) == {0, 255}
        assert not mask[:34].any()                       # above the band and the island: dropped
        assert (mask[59, 10:71] == 255).all() and not mask[59, :10].any()
        assert mask[45, 40] == 0 and mask[55, 40] == 255  # notch cut out
        doc = json.loads(mpath.with_suffix(".json").read_text())
        assert [(p["mode"], p["points"]) for p in doc["polygons"]] == [
            (p["mode"], [[float(x), float(y)] for x, y in p["points"]]) for p in polys]
        assert page.locator("#total").inner_text() == "1 / 3 frames labelled"
        assert "dropped" in page.locator("#status").inner_text()

        # next / previous: the saved polygons come back for editing
        page.keyboard.press("n")
        page.wait_for_selector("#app[data-frame='35'][data-state=ready]")
        assert app.get_attribute("data-polygons") == "0"
        page.keyboard.press("ArrowLeft")
        page.wait_for_selector("#app[data-frame='30'][data-state=ready]")
        assert app.get_attribute("data-polygons") == "4"

        # unsaved changes block the first navigation key press
        click(40, 50)
        page.keyboard.press("n")
        assert "unsaved" in page.locator("#status").inner_text()
        assert app.get_attribute("data-frame") == "30"
        page.keyboard.press("n")
        page.wait_for_selector("#app[data-frame='35'][data-state=ready]")
        np.testing.assert_array_equal(cv2.imread(str(mpath), cv2.IMREAD_UNCHANGED),
                                      label_mask((H, W), polys))

        # Ctrl+S saves an empty label (no accessible section); progress per video
        page.keyboard.press("Control+s")
        page.wait_for_selector("#app[data-state=saved]")
        assert not cv2.imread(str(tmp_path / "meta/section/alpha/frame_00035.png"), 0).any()
        assert page.locator("#total").inner_text() == "2 / 3 frames labelled"
        rows = page.locator("#videos tr").all_inner_texts()
        assert [" ".join(r.split()) for r in rows] == ["alpha 2/2", "beta 0/1"]
    finally:
        page.close()
        srv.shutdown()


def test_full_size_frame_scaled_down(browser, tmp_path):
    """A 1028x768 frame (thesis resolution) is shown smaller than 1:1; clicks still land on the
    intended pixels (within the display's pixel pitch) and the mask matches the saved polygons."""
    h, w = 768, 1028
    d = tmp_path / "img" / "walk"
    d.mkdir(parents=True)
    img = np.tile(np.linspace(40, 220, w, dtype=np.uint8), (h, 1))
    cv2.imwrite(str(d / "frame_00030.png"), img)
    srv = serve(tmp_path, port=0)
    page = browser.new_page(viewport={"width": 1000, "height": 640})
    try:
        page.goto(srv.url)
        page.wait_for_selector("#app[data-state=ready]", timeout=10000)
        box = page.locator("#canvas").bounding_box()
        k = box["width"] / w
        assert k < 1 and abs(box["height"] / h - k) < 0.01
        intended = [[100, 767], [100, 400], [500, 300], [900, 400], [900, 767]]
        island = [[20, 20], [200, 20], [200, 150]]
        for poly in (intended, island):
            for x, y in poly:
                py = box["y"] + (y + 0.5) * k
                if y == h - 1:     # click 15 px below the image: snaps to the bottom row
                    py = box["y"] + box["height"] + 15
                page.mouse.click(box["x"] + (x + 0.5) * k, py)
            page.keyboard.press("Enter")
        page.keyboard.press("Control+s")
        page.wait_for_selector("#app[data-state=saved]", timeout=10000)
        mpath = tmp_path / "meta/section/walk/frame_00030.png"
        doc = json.loads(mpath.with_suffix(".json").read_text())
        got = [p["points"] for p in doc["polygons"]]
        tol = 1 / k + 1
        for g, want in zip(got, (intended, island), strict=True):
            assert np.abs(np.array(g) - np.array(want)).max() <= tol
        assert got[0][0][1] == got[0][-1][1] == h - 1
        mask = cv2.imread(str(mpath), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(mask, label_mask((h, w), doc["polygons"]))
        assert mask[760, 500] == 255 and not mask[:200].any()   # island dropped
    finally:
        page.close()
        srv.shutdown()
