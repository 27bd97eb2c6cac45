"""End-to-end test of ``bvs label`` in headless Chromium (Debian package ``chromium``).

Skips when /usr/bin/chromium or playwright is missing, unless BVS_REQUIRE_BROWSER=1 or
BVS_REQUIRE_SHARED=1 is set, in which case it fails.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from bvs.label import label_mask, serve
from tests.support.browser import REBIND, headless_chromium, serve_html

H, W = 60, 80


@pytest.fixture(scope="module")
def browser():
    with headless_chromium() as b:
        yield b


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


def _clicker(page):
    box = page.locator("#canvas").bounding_box()

    def polygon(points):
        for x, y in points:
            page.mouse.click(box["x"] + (x + 0.5) * box["width"] / W,
                             box["y"] + (y + 0.5) * box["height"] / H)
        page.keyboard.press("Enter")
    return polygon


def test_concurrent_edit_shows_reload_hint(browser, tmp_path):
    """Two tabs edit the same frame: the second save gets 409 and the page says to reload."""
    srv = serve(make_dataset(tmp_path), port=0)
    pages = [browser.new_page(viewport={"width": 1100, "height": 700}) for _ in range(2)]
    mpath = tmp_path / "meta/section/alpha/frame_00030.png"
    try:
        for p in pages:
            p.goto(srv.url)
            p.wait_for_selector("#app[data-state=ready]", timeout=10000)
        first, second = pages
        _clicker(first)(INCLUDE)
        first.keyboard.press("s")
        first.wait_for_selector("#app[data-state=saved]", timeout=10000)
        saved = mpath.read_bytes(), mpath.with_suffix(".json").read_bytes()
        _clicker(second)(ISLAND)
        second.keyboard.press("s")
        second.wait_for_selector("#app[data-state=error][data-conflict=stale]", timeout=10000)
        hint = second.locator("#status").inner_text()
        assert "not saved" in hint and "press r to reload" in hint
        assert (mpath.read_bytes(), mpath.with_suffix(".json").read_bytes()) == saved
        second.keyboard.press("r")                       # reload: the first tab's label
        second.wait_for_selector("#app[data-state=ready]", timeout=10000)
        app = second.locator("#app")
        assert app.get_attribute("data-polygons") == "1" and \
            app.get_attribute("data-conflict") is None
        _clicker(second)(NOTCH)
        second.keyboard.press("s")
        second.wait_for_selector("#app[data-state=saved]", timeout=10000)
        doc = json.loads(mpath.with_suffix(".json").read_text())
        assert [p["mode"] for p in doc["polygons"]] == ["include", "include"]
        first.keyboard.press("s")                        # now the first tab is stale
        first.wait_for_selector("#app[data-conflict=stale]", timeout=10000)
    finally:
        for p in pages:
            p.close()
        srv.shutdown()


def test_page_without_token_shows_how_to_open_it(browser, tmp_path):
    srv = serve(make_dataset(tmp_path), port=0)
    page = browser.new_page()
    try:
        page.goto(srv.base_url + "/")
        page.wait_for_selector("#app[data-state=error]", timeout=10000)
        assert "token" in page.locator("#status").inner_text()
    finally:
        page.close()
        srv.shutdown()


ATTACK = """<!doctype html><html><body>
<iframe name="sink" id="sink"></iframe>
<form id="f" method="POST" action="TARGET/api/save?video=alpha&frame=30" enctype="text/plain"
  target="sink"><input name='{"polygons": [], "overwrite": true, "x": "' value='"}'></form>
<script>
const T = "TARGET", save = T + "/api/save?video=alpha&frame=30";
const body = JSON.stringify({polygons: [], overwrite: true});
const tries = {
  nocors_text: () => fetch(save, {method: "POST", mode: "no-cors", body,
                                 headers: {"Content-Type": "text/plain"}}),
  nocors_form: () => fetch(save, {method: "POST", mode: "no-cors",
                                 body: new URLSearchParams({a: body})}),
  cors_json: () => fetch(save, {method: "POST", body,
                               headers: {"Content-Type": "application/json"}}),
  cors_json_token: () => fetch(save, {method: "POST", body, headers: {
      "Content-Type": "application/json", "Authorization": "Bearer REALTOKEN"}}),
  read_frames: () => fetch(T + "/api/frames").then((r) => r.text()),
  read_frames_token: () => fetch(T + "/api/frames",
                                 {headers: {"Authorization": "Bearer REALTOKEN"}})
      .then((r) => r.text()),
};
(async () => {
  const out = {};
  for (const [k, fn] of Object.entries(tries)) {
    try { const r = await fn(); out[k] = typeof r === "string" ? "READ:" + r : "opaque:" + r.type; }
    catch (e) { out[k] = "blocked"; }
  }
  await new Promise((res) => {
    document.getElementById("sink").onload = res;
    setTimeout(res, 3000);
    document.getElementById("f").submit();
  });
  window.results = out;
})();
</script></body></html>"""


def test_other_origin_cannot_change_a_label(browser, tmp_path):
    """A page from another local origin (another loopback port) tries every simple way to wipe
    a label (no-cors text/plain and form fetches, an HTML form POST, CORS JSON, even with the
    real token) and to read the frames: nothing changes, nothing is read."""
    srv = serve(make_dataset(tmp_path), port=0)
    polys = [{"mode": "include", "points": INCLUDE}]
    mpath = tmp_path / "meta/section/alpha/frame_00030.png"
    from bvs.label import dataset as ds
    from bvs.label.dataset import Frame
    ds.write_label(tmp_path, Frame("alpha", 30), label_mask((H, W), polys), polys)
    before = mpath.read_bytes(), mpath.with_suffix(".json").read_bytes()
    html = ATTACK.replace("TARGET", srv.base_url).replace("REALTOKEN", srv.token).encode()

    evil = serve_html(html)
    page = browser.new_page()
    try:
        page.goto(f"http://127.0.0.1:{evil.server_address[1]}/")
        page.wait_for_function("window.results !== undefined", timeout=20000)
        results = page.evaluate("window.results")
        assert not any(v.startswith("READ:") for v in results.values()), results
        assert (mpath.read_bytes(), mpath.with_suffix(".json").read_bytes()) == before
        # the label is still there, and the tool itself still works with its token
        page.goto(srv.url + "&video=alpha&frame=30")
        page.wait_for_selector("#app[data-state=ready]", timeout=10000)
        assert page.locator("#app").get_attribute("data-polygons") == "1"
    finally:
        page.close()
        evil.shutdown()
        evil.server_close()
        srv.shutdown()


def test_dns_rebinding_name_refused(browser, tmp_path):
    """A name that resolves to 127.0.0.1 (as after DNS rebinding) gets no data, not even
    with the token: the Host check refuses it."""
    srv = serve(make_dataset(tmp_path), port=0)
    page = browser.new_page()
    try:
        r = page.goto(f"http://{REBIND}:{srv.port}/#token={srv.token}")
        assert r.status == 400 and "Host" in r.text()
        got = page.evaluate("""async (h) => {
            const r = await fetch("/api/frames", {headers: {Authorization: h}});
            return [r.status, await r.text()]; }""", srv.headers()["Authorization"])
        assert got[0] == 400 and "frames" not in got[1]
        r = page.goto(srv.url)                            # the real address works
        assert r.status == 200
        page.wait_for_selector("#app[data-state=ready]", timeout=10000)
    finally:
        page.close()
        srv.shutdown()
