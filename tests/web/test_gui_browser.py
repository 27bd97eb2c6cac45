"""The live GUI in headless Chromium on real running systems: a Counter-style chain with
pools, and the figure 4.1 pipeline on a small ``bvs sim`` sample.

Skips when /usr/bin/chromium or playwright is missing, unless BVS_REQUIRE_BROWSER=1 or
BVS_REQUIRE_SHARED=1 is set, in which case it fails.
"""

from __future__ import annotations

import time

import pytest

import bvs
from bvs.cli.main import main
from bvs.web.gui import start_gui
from bvs.web.gui_screenshot import EXAMPLES, figure_4_1_overrides
from tests.support.browser import REBIND, headless_chromium, serve_html
from tests.support.framework import write_conf
from tests.web.conftest import SCALE


@pytest.fixture(scope="module")
def browser():
    with headless_chromium() as b:
        yield b


def _open(browser, srv):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(srv.url)
    page.wait_for_selector("#app[data-state=ready]", timeout=15000)
    return page, errors


def _command(page, click, expect_prefix):
    """Click a control; wait for the command's reply; return the shell message shown."""
    n = int(page.locator("#app").get_attribute("data-commands") or 0)
    click()
    page.wait_for_selector(f"#app[data-commands='{n + 1}']", timeout=30000)
    msg = page.locator("#app").get_attribute("data-last-message")
    assert msg.startswith(expect_prefix), msg
    assert page.locator("#message").inner_text() == msg
    return msg


def _until(cond, timeout=15.0, what="condition"):
    """Poll ``cond()`` (the page's CSP forbids the string predicates of wait_for_function)."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _round_shown(page):
    return int(page.locator("#app").get_attribute("data-round"))


def test_chain_graph_statistics_and_controls(browser, chain):
    s, srv, tmp_path = chain
    page, errors = _open(browser, srv)
    try:
        # the graph: every module id, pool and connection, labelled with connector names
        for mid, pool in (("s", "main"), ("k", "k"), ("r", "main")):
            node = page.locator(f'g.node[data-module="{mid}"][data-pool="{pool}"]')
            assert node.count() == 1 and mid in node.locator("text.id").text_content()
        assert page.locator("g.lane").evaluate_all("ls => ls.map(l => l.dataset.pool)") == [
            "main", "k"]
        assert page.locator('path.edge[data-from="s.out"][data-to="k.inValue"].cross').count()
        assert page.locator('path.edge[data-from="k.out"][data-to="r.in"]').count() == 1
        labels = page.locator("text.edge-label").all_text_contents()
        assert sorted(labels) == ["out → in", "out → inValue"]
        # x grows with data-flow depth
        xs = {m: page.locator(f'g.node[data-module="{m}"]').bounding_box()["x"] for m in "skr"}
        assert xs["s"] < xs["k"] < xs["r"]

        # run: the round number shown grows; pause stops the rounds
        _command(page, lambda: page.click("#b-run"), "running")
        first = _round_shown(page)
        _until(lambda: _round_shown(page) > first + 2, what="the round to grow")
        assert page.locator("#stats tr[data-module=k]").count() == 1
        msg = _command(page, lambda: page.click("#b-pause"), "paused at round")
        paused = s.info.round
        assert msg == f"paused at round {paused}" and not s.running
        time.sleep(0.5)
        assert s.info.round == paused
        _until(lambda: _round_shown(page) == paused, what="the paused round")

        # step 3 advances exactly 3 rounds
        page.fill("#step-n", "3")
        msg = _command(page, lambda: page.click("#b-step"), "round ")
        assert msg == f"round {paused + 3} (3 run)" and s.info.round == paused + 3

        # a viewport of k.out shows its value, and follows the rounds
        page.click('.port.out[data-key="k.out"]')
        vp = page.locator('.viewport[data-key="k.out"]')
        page.wait_for_selector('.viewport[data-key="k.out"][data-shown]', timeout=15000)
        assert vp.get_attribute("data-kind") == "text"
        assert vp.locator(".text").inner_text() == str(s.module("k").out.value)

        # set, through the form built from k's declared options
        page.click('g.node[data-module="k"] rect.box')
        row = page.locator('#module-panel tr[data-option="factor"]')
        assert row.locator("td.type").inner_text().startswith("int")
        assert row.locator("input.value").input_value() == "2"
        assert "multiplier" in row.inner_text()
        row.locator("input.value").fill("10")
        assert _command(page, lambda: row.locator("button").click(), "set for k") == "set for k"
        _command(page, lambda: page.click("#b-step"), "round ")     # 3 more rounds
        last = s.info.round - 1
        assert s.module("k").out.value == 10 * last                 # k read s's round last-1
        _until(lambda: vp.locator(".text").inner_text() == str(10 * last),
               what="the viewport to show the new value")

        # hot swap of an edited module
        lib = tmp_path / "mods" / "Scale.py"
        lib.write_text(SCALE.replace("self.factor * v)", "self.factor * v + 1)"))
        page.click('g.node[data-module="k"] rect.box')
        assert _command(page, lambda: page.click("#b-hotswap"), "hot swapped") == \
            "hot swapped k"
        page.fill("#step-n", "1")
        _command(page, lambda: page.click("#b-step"), "round ")
        assert s.module("k").out.value == 10 * (s.info.round - 1) + 1
        assert s.module("k").factor == 10                           # state kept

        # load a module spec, then unload it from its panel
        page.fill("#load-spec", "x(Twice).inValue(s.out)")
        assert _command(page, lambda: page.click("#b-load"), "loaded") == "loaded x"
        page.wait_for_selector('g.node[data-module="x"]', timeout=15000)
        assert page.locator('path.edge[data-from="s.out"][data-to="x.inValue"]').count() == 1
        page.click('g.node[data-module="x"] rect.box')
        assert _command(page, lambda: page.click("#b-unload"), "unloaded") == "unloaded x"
        page.wait_for_selector('g.node[data-module="x"]', state="detached", timeout=15000)
        assert "x" not in s.modules

        # the shell's messages for mistakes come back too
        page.fill("#cmd", "step zero")
        assert _command(page, lambda: page.click("#b-cmd"), "usage: step") == \
            "usage: step [N] (N >= 1 rounds)"
        assert not errors, errors
    finally:
        page.close()


def test_a_viewport_keeps_to_and_shows_the_rate_the_render_budget_gives_it(browser, chain):
    from bvs.web.gui_budget import MIN_FPS

    s, srv, _ = chain
    srv.gui.budget.share = 1e-9             # any frame costs more: the slowest rate
    s.step(3)
    page, errors = _open(browser, srv)
    try:
        page.click('.port.out[data-key="k.out"]')
        vp = page.locator('.viewport[data-key="k.out"]')
        _until(lambda: vp.get_attribute("data-fps") is not None, what="a first frame")
        assert float(vp.get_attribute("data-fps")) == MIN_FPS
        assert f"{MIN_FPS:.1f} fps (render budget)" in vp.locator(".info").inner_text()
        assert not errors
    finally:
        page.close()


def test_requests_without_token_from_a_foreign_host_or_origin_are_refused(browser, chain):
    s, srv, _ = chain
    page, _ = _open(browser, srv)
    try:
        got = page.evaluate("""async () => {
            const r = await fetch("/api/command", {method: "POST", body: '{"command": "run"}',
                                  headers: {"Content-Type": "application/json"}});
            const v = await fetch("/api/view/k/out.png");
            return [r.status, v.status]; }""")
        assert got == [401, 401] and not s.running
        # a rebinding name: Host refused, even with the token
        r = page.goto(f"http://{REBIND}:{srv.port}/#token={srv.token}")
        assert r.status == 400
        got = page.evaluate("""async (h) => {
            const r = await fetch("/api/system", {headers: {Authorization: h}});
            return r.status; }""", srv.headers()["Authorization"])
        assert got == 400
    finally:
        page.close()

    html = f"""<!doctype html><script>
    (async () => {{
      const T = "{srv.base_url}", out = {{}};
      const body = JSON.stringify({{command: "run"}});
      const tries = {{
        cors_json_token: () => fetch(T + "/api/command", {{method: "POST", body, headers: {{
            "Content-Type": "application/json", "Authorization": "Bearer {srv.token}"}}}}),
        nocors_text: () => fetch(T + "/api/command", {{method: "POST", mode: "no-cors", body,
            headers: {{"Content-Type": "text/plain"}}}}),
        read_system: () => fetch(T + "/api/system", {{headers: {{
            "Authorization": "Bearer {srv.token}"}}}}).then((r) => r.text()),
      }};
      for (const [k, fn] of Object.entries(tries)) {{
        try {{ const r = await fn(); out[k] = typeof r === "string" ? "READ:" + r : r.type; }}
        catch (e) {{ out[k] = "blocked"; }}
      }}
      window.results = out;
    }})();
    </script>""".encode()

    evil = serve_html(html)
    page = browser.new_page()
    try:
        page.goto(f"http://127.0.0.1:{evil.server_address[1]}/")
        _until(lambda: page.evaluate("() => window.results !== undefined"), 20)
        results = page.evaluate("window.results")
        assert not any(v.startswith("READ:") for v in results.values()), results
        time.sleep(0.3)
        assert not s.running and s.info.round == 0
    finally:
        page.close()
        evil.shutdown()
        evil.server_close()


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    root = tmp_path_factory.mktemp("sim")
    assert main(["sim", str(root), "--videos", "sidewalk", "--frames", "3", "--scale", "0.25",
                 "--supersample", "1", "--no-progress"]) == 0
    return root


def test_figure_4_1_graph_and_an_elas_viewport_that_changes(browser, sample, tmp_path):
    s = bvs.BVS(config=str(EXAMPLES / "ground_detection.conf"),
                overrides=figure_4_1_overrides(sample, tmp_path), log=False)
    srv = start_gui(s)
    page, errors = _open(browser, srv)
    try:
        for mid in ("cap", "calib", "elas", "ground", "vid"):
            assert page.locator(f'g.node[data-module="{mid}"][data-pool="main"]').count() == 1
        want = {("cap.out1", "calib.in1"), ("cap.out2", "calib.in2"),
                ("calib.out1", "elas.inL"), ("calib.out2", "elas.inR"),
                ("elas.outL", "ground.in"), ("calib.out1", "ground.inImage"),
                ("ground.out1", "vid.in1")}
        got = set(map(tuple, page.locator("path.edge").evaluate_all(
            "es => es.map(e => [e.dataset.from, e.dataset.to])")))
        assert got == want
        page.click('.port.out[data-key="elas.outL"]')
        vp = page.locator('.viewport[data-key="elas.outL"]')
        assert vp.get_attribute("data-shown") is None        # no round run yet
        shots = []
        for _ in range(2):
            seq = s.module("elas").outL.version
            s.step()
            page.wait_for_selector(f'.viewport[data-key="elas.outL"][data-shown="{seq + 1}"]',
                                   timeout=30000)
            assert vp.get_attribute("data-kind") == "colormap"
            assert "float32 192x257" in vp.locator(".info").inner_text()
            shots.append(page.evaluate("""() => {
                const img = document.querySelector('.viewport[data-key="elas.outL"] img');
                const c = document.createElement("canvas");
                c.width = img.naturalWidth; c.height = img.naturalHeight;
                const g = c.getContext("2d"); g.drawImage(img, 0, 0);
                return [c.width, c.height, Array.from(g.getImageData(0, 0, c.width,
                        c.height).data.filter((_, i) => i % 4 === 0))]; }"""))
        (w0, h0, a), (w1, h1, b) = shots
        assert (w0, h0) == (w1, h1) == (257, 192 + 22)        # the map and its colour bar
        assert a != b                                         # the image changed
        assert not errors, errors
    finally:
        page.close()
        srv.shutdown()
        s.quit()


PICTURES = '''
import numpy as np
import bvs

class Pictures(bvs.Module):
    outImage = bvs.Output(np.ndarray)
    outMask = bvs.Output(np.ndarray)

    def execute(self):
        r = self.info.round
        img = np.full((60, 80, 3), 40 + 20 * r, np.uint8)
        self.outImage.send(img)
        m = np.zeros((60, 80), np.uint8)
        m[30:] = 255
        self.outMask.send(m)
'''


def test_several_viewports_and_a_mask_over_an_image(browser, tmp_path):
    conf = write_conf(tmp_path, "modules = p(Pictures)\n")
    (tmp_path / "mods" / "Pictures.py").write_text(PICTURES)
    s = bvs.BVS(config=conf, log=False)
    srv = start_gui(s)
    page, errors = _open(browser, srv)
    try:
        s.step(2)
        page.click('.port.out[data-key="p.outImage"]')
        page.click('.port.out[data-key="p.outMask"]')
        for key in ("p.outImage", "p.outMask"):
            page.wait_for_selector(f'.viewport[data-key="{key}"][data-shown="2"]', timeout=15000)
        mask = page.locator('.viewport[data-key="p.outMask"]')
        assert mask.get_attribute("data-kind") == "mask"
        assert page.locator('.viewport[data-key="p.outImage"]').get_attribute(
            "data-kind") == "image"
        assert mask.locator("img.over").is_hidden()
        mask.locator("select").select_option("p.outImage")
        _until(lambda: mask.locator("img.over").is_visible(), what="the overlay")
        base, over = mask.locator("img").nth(0), mask.locator("img.over")
        image_src = page.locator('.viewport[data-key="p.outImage"] img').nth(0).get_attribute(
            "src")
        assert base.get_attribute("src") == image_src and over.get_attribute("src") != image_src
        # closing a viewport: the other one stays and its menu forgets the closed one
        page.click('.viewport[data-key="p.outImage"] .bar button')
        _until(lambda: page.locator(".viewport").count() == 1, what="the viewport to close")
        assert mask.locator("select option").all_text_contents() == ["over: –"]
        assert mask.locator("img.over").is_hidden()
        assert not errors, errors
    finally:
        page.close()
        srv.shutdown()
        s.quit()
