"""The live GUI in a second engine: headless Firefox (Debian's firefox-esr over Marionette)
on a real running chain with a pool: graph, live round number, run/pause/step, a
viewport. The full scenario is in test_gui_browser.py (Chromium); this one shows that
the page does not depend on Chromium.

Skips when firefox-esr is missing, unless BVS_REQUIRE_FIREFOX=1.
"""

from __future__ import annotations

import json

import pytest

from tests.support.firefox import headless_firefox


@pytest.fixture(scope="module")
def firefox():
    with headless_firefox() as ff:
        yield ff


def _app(ff, name):
    return ff.script(f"return document.getElementById('app').dataset[{json.dumps(name)}];")


def _command(ff, button, expect_prefix):
    n = int(_app(ff, "commands") or 0)
    ff.script(f"document.getElementById({json.dumps(button)}).click();")
    ff.until(f"return Number(document.getElementById('app').dataset.commands) > {n};",
             what=f"the reply to {button}")
    msg = _app(ff, "lastMessage")
    assert msg.startswith(expect_prefix), msg
    return msg


def test_gui_works_in_firefox(firefox, chain):
    s, srv, _ = chain
    ff = firefox
    ff.navigate(srv.url)
    ff.until("return document.getElementById('app').dataset.state === 'ready';",
             what="the page to be ready")
    # the graph: every module with its pool, the edges labelled by connector
    nodes = ff.script("return Array.from(document.querySelectorAll('g.node'))"
                      ".map(n => n.dataset.module + '@' + n.dataset.pool).sort();")
    assert nodes == ["k@k", "r@main", "s@main"]
    assert ff.script("return document.querySelectorAll("
                     "'path.edge[data-from=\"k.out\"][data-to=\"r.in\"]').length;") == 1

    # run: the round shown grows; pause stops the rounds; step 3 runs exactly 3
    _command(ff, "b-run", "running")
    first = int(_app(ff, "round"))
    ff.until(f"return Number(document.getElementById('app').dataset.round) > {first + 2};",
             what="the round to grow")
    msg = _command(ff, "b-pause", "paused at round")
    paused = s.info.round
    assert msg == f"paused at round {paused}" and not s.running
    ff.script("document.getElementById('step-n').value = '3';")
    assert _command(ff, "b-step", "round ") == f"round {paused + 3} (3 run)"
    assert s.info.round == paused + 3

    # a viewport of k.out shows the value the system holds
    ff.script("document.querySelector('.port.out[data-key=\"k.out\"]')"
              ".dispatchEvent(new MouseEvent('click', {bubbles: true}));")
    shown = ff.until("const v = document.querySelector('.viewport[data-key=\"k.out\"]"
                     "[data-shown]'); return v && v.querySelector('.text').textContent;",
                     what="the viewport of k.out")
    assert shown == str(s.module("k").out.value)
