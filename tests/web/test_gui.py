"""bvs.web.gui over a real server: /api/system, views (404/204/200, rendering, waiting),
commands (the shell's messages), the security layer's refusals, the SSE stream, quitting,
and the `bvs run --gui` / shell `gui` entry points."""

from __future__ import annotations

import json
import os
import re
import socket
import sys
import threading
import time

import cv2
import httpx
import numpy as np
import pytest

import bvs
from bvs.cli.main import main
from bvs.shell import Shell
from bvs.web.gui import gui_line, start_gui, stop_guis
from bvs.web.gui_render import BAR_HEIGHT
from tests.support.framework import system, write_conf

CHAIN = "modules = s(Src)\nmodules += t(Twice).inValue(s.out)\nmodules += r(Rec).in(t.out)\n"

PICTURES = '''
import logging
import numpy as np
import bvs

class Pictures(bvs.Module):
    """A BGR image, a disparity map with -10 holes, a bool mask and a dict each round."""
    outImage = bvs.Output(np.ndarray)
    outDisp = bvs.Output(np.ndarray)
    outMask = bvs.Output(np.ndarray)
    outInfo = bvs.Output(dict)
    gain = bvs.Option(float, 1.0, "disparity gain")

    def execute(self):
        r = self.info.round
        img = np.zeros((60, 80, 3), np.uint8)
        img[:, :, 2] = 200
        img[10:20, 10 + r:20 + r] = 255
        self.outImage.send(img)
        d = np.tile(np.linspace(1, 30, 80, dtype=np.float32), (60, 1)) * self.gain
        d[:, :5] = -10
        self.outDisp.send(d)
        m = np.zeros((60, 80), bool)
        m[30:] = True
        self.outMask.send(m)
        self.outInfo.send({"round": r, "gain": self.gain})
        if r == 1:
            self.log.warning("round one passed")
'''


def pictures(tmp_path, body="modules = p(Pictures)\n"):
    path = write_conf(tmp_path, body)
    (tmp_path / "mods" / "Pictures.py").write_text(PICTURES)
    return bvs.BVS(config=path, log=False)


@pytest.fixture
def gui(tmp_path):
    """(system, server, client) for the Src -> Twice -> Rec chain."""
    s = system(tmp_path, CHAIN)
    srv = start_gui(s)
    client = httpx.Client(base_url=srv.base_url, headers=srv.headers(), timeout=20)
    yield s, srv, client
    client.close()
    srv.shutdown()
    s.quit()


def cmd(client, line):
    r = client.post("/api/command", json={"command": line})
    assert r.status_code == 200, r.text
    return r.json()


def test_url_line_and_page(gui):
    s, srv, client = gui
    assert re.fullmatch(r"BVS GUI: http://127\.0\.0\.1:\d+/#token=[\w-]{40,}", gui_line(srv))
    page = httpx.get(srv.base_url + "/")                   # public: no token needed
    assert page.status_code == 200 and 'src="/static/gui/gui.js"' in page.text
    for name in ("gui.js", "gui.css"):
        assert httpx.get(f"{srv.base_url}/static/gui/{name}").status_code == 200
    assert httpx.get(srv.base_url + "/static/gui/../gui.py").status_code == 404


def test_api_system_has_round_graph_and_statistics(gui):
    s, srv, client = gui
    s.step(2)
    d = client.get("/api/system").json()
    assert d["round"] == 2 and d["statistics"]["round"] == 2
    assert [m["id"] for m in d["modules"]] == ["s", "t", "r"]
    assert {(c["from"], c["to"]) for c in d["connections"]} == {("s", "t"), ("t", "r")}
    assert d["pools"] == {"main": ["s", "t", "r"]}
    assert d["statistics"]["modules"]["t"]["rounds"] == 2
    assert d["gui"]["fps"] == 10


def test_view_404_204_200(gui):
    s, srv, client = gui
    r = client.get("/api/view/nope/out.png")
    assert r.status_code == 404 and "no module 'nope'" in r.json()["error"]
    r = client.get("/api/view/t/outt.png")
    assert r.status_code == 404 and "has no output 'outt'" in r.json()["error"]
    assert client.get("/api/view/t/out.gif").status_code == 404
    assert client.get("/api/view/t/out.png").status_code == 204    # no value yet
    s.step(3)
    r = client.get("/api/view/t/out.png")
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert r.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert (r.headers["x-bvs-round"], r.headers["x-bvs-seq"]) == ("2", "3")
    assert r.headers["x-bvs-kind"] == "text" and r.headers["x-bvs-text"] == "6"
    j = client.get("/api/view/t/out.jpg")
    assert j.status_code == 200 and j.content[:2] == b"\xff\xd8"
    assert client.get("/api/view/t/out.png?mode=bogus").status_code == 400


def _png(r):
    return cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_UNCHANGED)


def test_rendering_image_disparity_mask_and_text(tmp_path):
    with pictures(tmp_path) as s:
        srv = start_gui(s)
        try:
            c = httpx.Client(base_url=srv.base_url, headers=srv.headers(), timeout=20)
            s.step(2)
            r = c.get("/api/view/p/outImage.png")
            img = _png(r)
            assert r.headers["x-bvs-kind"] == "image" and r.headers["x-bvs-shape"] == "60x80x3"
            np.testing.assert_array_equal(img, s.module("p").outImage.value)   # as it is
            small = _png(c.get("/api/view/p/outImage.png?w=40&h=40"))
            assert small.shape == (30, 40, 3)                                  # scaled down
            r = c.get("/api/view/p/outDisp.png")
            disp = _png(r)
            assert r.headers["x-bvs-kind"] == "colormap"
            lo = np.linspace(1, 30, 80, dtype=np.float32)[5]                  # -10 left out
            assert r.headers["x-bvs-range"] == f"{lo:.6g},30"                  # valid range
            assert disp.shape == (60 + BAR_HEIGHT, 80, 3)                      # + colour bar
            holes = disp[:60, :5]
            assert set(np.unique(holes)) == {90, 150}                          # checkerboard
            assert not np.array_equal(disp[30, 10], disp[30, 70])              # mapped
            r = c.get("/api/view/p/outMask.png")
            mask = _png(r)
            assert r.headers["x-bvs-kind"] == "mask" and mask.shape == (60, 80, 4)
            assert (mask[:30, :, 3] == 0).all() and (mask[30:, :, 3] > 0).all()
            r = c.get("/api/view/p/outInfo.png")
            assert r.headers["x-bvs-kind"] == "text"
            assert "'round': 1" in httpx.URL("?q=" + r.headers["x-bvs-text"]).params["q"]
        finally:
            srv.shutdown()


def test_a_value_is_rendered_once_per_size_and_encoded_once_per_format(tmp_path, monkeypatch):
    from bvs.web import gui, gui_render

    calls = {"render": 0, "encode": 0}
    render, encode = gui_render.render, gui_render.encode

    def counting_render(*a, **k):
        calls["render"] += 1
        return render(*a, **k)

    def counting_encode(*a, **k):
        calls["encode"] += 1
        return encode(*a, **k)

    monkeypatch.setattr(gui_render, "render", counting_render)
    monkeypatch.setattr(gui_render, "encode", counting_encode)
    with pictures(tmp_path) as s:
        # no frame-rate limit and no render budget: only the caching counts
        app = gui.GuiApp(s, fps=1e9, render_share=1e9)
        try:
            v = app.view("p", "outDisp")
            s.step()
            first = app.frame(v, "jpg", None, 64, 48)
            assert app.frame(v, "jpg", None, 64, 48) == first     # same frame asked twice
            assert calls == {"render": 1, "encode": 1}
            png = app.frame(v, "png", None, 64, 48)               # other format: encoded,
            assert calls == {"render": 1, "encode": 2}            # not rendered again
            assert png[1]["X-BVS-Seq"] == first[1]["X-BVS-Seq"]
            app.frame(v, "jpg", None, 32, 24)                     # other size: rendered
            assert calls == {"render": 2, "encode": 3}
            s.step()                                              # a newer value: both
            newer = app.frame(v, "jpg", None, 64, 48)
            assert calls == {"render": 3, "encode": 4}
            assert int(newer[1]["X-BVS-Seq"]) > int(first[1]["X-BVS-Seq"])
        finally:
            app.close()


def test_the_render_budget_lowers_a_costly_views_frame_rate(tmp_path):
    from bvs.web import gui
    from bvs.web.gui_budget import MIN_FPS

    with pictures(tmp_path) as s:
        app = gui.GuiApp(s, render_share=1e-9)      # any real render costs more than this
        clock = [100.0]
        app.budget.clock = lambda: clock[0]
        try:
            v = app.view("p", "outDisp")
            s.step()
            key = ("p", "outDisp", "jpg", None, 64, 48)
            app.budget.asked(key, v.tap.seq)
            first = app.frame(v, "jpg", None, 64, 48)
            assert app.budget.fps(key) == MIN_FPS and app.budget.cost(key) > 0
            assert app.next_frame_at(v, "jpg", None, 64, 48) == pytest.approx(100 + 1 / MIN_FPS)
            s.step()
            clock[0] += 1.0                          # a newer value, but within the period
            assert app.frame(v, "jpg", None, 64, 48) == first
            clock[0] += 1.5                          # past it: the newest value is rendered
            newer = app.frame(v, "jpg", None, 64, 48)
            assert int(newer[1]["X-BVS-Seq"]) > int(first[1]["X-BVS-Seq"])
            report = app.budget.report(lambda k: f"{k[0]}.{k[1]}")
            assert report["limited"] and report["fps"] == {"p.outDisp": MIN_FPS}
        finally:
            app.close()


def test_views_report_their_frame_rate_and_the_budget(gui):
    from bvs.web.gui import RENDER_SHARE

    s, srv, c = gui
    s.step(2)
    r = c.get("/api/view/t/out.png")
    assert r.status_code == 200 and float(r.headers["x-bvs-fps"]) == 10
    budget = c.get("/api/system").json()["gui"]["budget"]
    assert budget["share"] == RENDER_SHARE and budget["fps"] == {"t.out": 10.0}
    assert budget["used"] >= 0 and budget["limited"] is False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread nice: Linux")
def test_server_threads_lower_only_their_own_priority():
    from bvs.web.gui import SERVER_NICE, lower_thread_priority

    mine = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    seen = []

    def worker():
        lower_thread_priority()
        lower_thread_priority()                   # once per thread: no further step
        seen.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id()))

    t = threading.Thread(target=worker)
    t.start()
    t.join(10)
    assert seen == [max(mine, SERVER_NICE)]
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == mine


def test_a_view_changes_between_rounds_and_waits_for_the_next_value(tmp_path):
    with pictures(tmp_path) as s:
        srv = start_gui(s)
        try:
            c = httpx.Client(base_url=srv.base_url, headers=srv.headers(), timeout=20)
            s.step()
            first = c.get("/api/view/p/outImage.png")
            seq = int(first.headers["x-bvs-seq"])
            t = threading.Timer(0.3, s.step)
            t.start()
            r = c.get(f"/api/view/p/outImage.png?after={seq}&wait=5")
            t.join()
            assert int(r.headers["x-bvs-seq"]) == seq + 1
            assert not np.array_equal(_png(first), _png(r))
        finally:
            srv.shutdown()


def test_commands_reply_with_the_shell_messages(gui):
    s, srv, client = gui
    assert cmd(client, "step 3") | {"quit": False} == {
        "command": "step 3", "message": "round 3 (3 run)", "round": 3, "state": "idle",
        "quit": False}
    assert cmd(client, "step")["message"] == "round 4 (1 run)"
    assert cmd(client, "run")["message"] == "running (pause with 'p')"
    reply = cmd(client, "pause")
    assert reply["message"].startswith("paused at round") and reply["state"] == "idle"
    assert cmd(client, "set s.limit=2")["message"] == "set for s"
    assert s.module("s").limit == 2
    assert cmd(client, "frobnicate")["message"].startswith("unknown command 'frobnicate'")
    assert cmd(client, "unload r")["message"] == "unloaded r"
    assert "r" not in s.modules
    assert cmd(client, "load r(Rec).in(t.out)")["message"] == "loaded r"
    assert cmd(client, "hotswap t")["message"] == "hot swapped t"
    assert cmd(client, "gui")["message"] == gui_line(srv) or \
        cmd(client, "gui")["message"].startswith("BVS GUI: http://127.0.0.1:")
    assert client.post("/api/command", json={"cmd": "x"}).status_code == 400
    assert client.post("/api/command", json=["pause"]).status_code == 400


def test_security_refusals(gui):
    s, srv, client = gui
    url = srv.base_url + "/api/system"
    assert httpx.get(url).status_code == 401                                  # no token
    assert httpx.get(url, headers={"Authorization": "Bearer nope"}).status_code == 403
    assert httpx.get(url, headers={**srv.headers(), "Host": "evil.example"}).status_code == 400
    foreign = {**srv.headers(), "Origin": "http://evil.example"}
    assert httpx.get(url, headers=foreign).status_code == 403
    r = httpx.post(srv.base_url + "/api/command", headers=foreign, json={"command": "run"})
    assert r.status_code == 403 and not s.running
    r = httpx.post(srv.base_url + "/api/command", headers=srv.headers(),
                   content=b'{"command": "run"}', )                           # not JSON typed
    assert r.status_code == 415 and not s.running
    assert httpx.get(srv.base_url + "/api/view/t/out.png").status_code == 401
    assert httpx.get(srv.base_url + "/api/events").status_code == 401
    same = {**srv.headers(), "Origin": srv.base_url}
    assert httpx.get(url, headers=same).status_code == 200


def _events(srv, n_stats=3, params=""):
    got = []
    with httpx.stream("GET", srv.base_url + "/api/events" + params, headers=srv.headers(),
                      timeout=20) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        name = None
        for line in r.iter_lines():
            if line.startswith("event:"):
                name = line[6:].strip()
            elif line.startswith("data:"):
                got.append((name, json.loads(line[5:])))
                if sum(1 for k, _ in got if k == "stats") >= n_stats or name == "quit":
                    break
    return got


def test_event_stream_has_system_stats_and_log_lines(tmp_path):
    with pictures(tmp_path) as s:
        srv = start_gui(s)
        try:
            s.step(3)
            got = _events(srv, params="?interval=0.05")
            kinds = [k for k, _ in got]
            assert kinds[0] == "system" and kinds.count("stats") >= 3
            assert got[0][1]["modules"][0]["id"] == "p"
            stats = [d for k, d in got if k == "stats"]
            assert stats[0]["round"] == 3 and "p" in stats[0]["modules"]
            logs = [e for k, d in got if k == "log" for e in d]
            assert any(e["message"] == "round one passed" and e["logger"] == "bvs.p"
                       and e["level"] == "WARNING" for e in logs)
        finally:
            srv.shutdown()


def test_round_number_grows_in_the_stream_while_running(gui):
    s, srv, client = gui
    s.run(block=False)
    try:
        stats = [d for k, d in _events(srv, n_stats=4, params="?interval=0.1") if k == "stats"]
    finally:
        s.pause()
    assert stats[-1]["round"] > stats[0]["round"] and stats[-1]["running"]


def test_quit_from_the_gui_quits_the_system_and_stops_the_server(tmp_path):
    s = system(tmp_path, CHAIN)
    srv = start_gui(s)
    c = httpx.Client(base_url=srv.base_url, headers=srv.headers(), timeout=20)
    assert cmd(c, "quit")["message"] == "bye"
    deadline = time.monotonic() + 10
    while not srv._closed and time.monotonic() < deadline:
        time.sleep(0.05)
    assert s.closed and srv._closed
    assert _refused_soon(srv.port)


def _refused_soon(port, within=10.0):
    """True once connecting to ``port`` fails (the server has closed its socket)."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
        except OSError:
            return True
        time.sleep(0.05)
    return False


def test_views_share_one_tap_many_clients_never_block_rounds_and_idle_taps_go(gui):
    s, srv, client = gui
    s.step()
    results = []

    def viewer():
        with httpx.Client(base_url=srv.base_url, headers=srv.headers(), timeout=30) as c:
            results.append(c.get("/api/view/t/out.png?after=1&wait=5").status_code)

    threads = [threading.Thread(target=viewer) for _ in range(40)]
    for t in threads:
        t.start()
    assert s.step(5) == 5                             # rounds run while 40 requests wait
    for t in threads:
        t.join(30)
    assert results == [200] * 40
    assert len(s.control.observers) == 1              # one tap for every viewport of t.out
    srv.gui.reap(idle_s=0)
    assert s.control.observers == [] and srv.gui.views == {}


def test_shell_gui_command_prints_the_line_once_and_stops_with_the_system(tmp_path):
    s = system(tmp_path, CHAIN)
    shell = Shell(s)
    line = shell.execute("gui")
    assert line.startswith("BVS GUI: http://127.0.0.1:") and "#token=" in line
    assert shell.execute("gui") == line               # the same server
    url = line.split()[-1]
    token = url.split("#token=")[1]
    base = url.split("/#")[0]
    h = {"Authorization": f"Bearer {token}"}
    assert httpx.post(base + "/api/command", headers=h,
                      json={"command": "step 2"}).json()["message"] == "round 2 (2 run)"
    s.quit()
    stop_guis(s)
    assert shell.gui._closed


def test_bvs_run_no_shell_gui_prints_the_line_and_stops_cleanly(tmp_path, capsys):
    conf = write_conf(tmp_path, CHAIN)
    assert main(["run", str(conf), "--no-shell", "--gui", "--rounds", "4"]) == 0
    out, err = capsys.readouterr()
    assert re.search(r"^BVS GUI: http://127\.0\.0\.1:\d+/#token=\S+$", out, re.M)
    assert "4 rounds run" in err
    port = int(re.search(r":(\d+)/#", out).group(1))
    with pytest.raises(OSError):                      # stopped before main() returned
        socket.create_connection(("127.0.0.1", port), timeout=1).close()


def test_bvs_run_gui_port_and_remote_host_warning(tmp_path, capsys):
    conf = write_conf(tmp_path, CHAIN)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    assert main(["run", str(conf), "--no-shell", "--gui-port", str(port), "--rounds", "1"]) == 0
    out, _ = capsys.readouterr()
    assert f"BVS GUI: http://127.0.0.1:{port}/#token=" in out
    assert main(["run", str(conf), "--no-shell", "--gui-host", "0.0.0.0", "--rounds", "1"]) == 0
    out, err = capsys.readouterr()
    assert "warning: --gui-host 0.0.0.0" in err and "BVS GUI: http://127.0.0.1:" in out


def _bvs(*args):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(sys.executable).parent / "bvs"
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "bvs.cli.main"]
    return subprocess.Popen([*cmd, *map(str, args)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("how", ["SIGTERM", "SIGINT", "quit"])
def test_headless_gui_process_stops_cleanly(tmp_path, how):
    """`bvs run --no-shell --gui`: a GUI pause keeps it alive; SIGTERM, Ctrl-C or the GUI's
    quit end it with exit 0, the server gone."""
    import signal

    conf = write_conf(tmp_path, CHAIN + "minRoundTime = 5\n")
    proc = _bvs("run", conf, "--no-shell", "--gui")
    try:
        line = proc.stdout.readline().strip()
        assert line.startswith("BVS GUI: http://127.0.0.1:")
        url = line.split()[-1]
        base, token = url.split("/#token=")
        c = httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"},
                         timeout=20)
        assert cmd(c, "pause")["message"].startswith("paused at round")
        time.sleep(0.3)
        assert proc.poll() is None                          # paused, still serving
        assert cmd(c, "step 2")["message"].endswith("(2 run)")
        assert cmd(c, "run")["message"].startswith("running")
        if how == "quit":
            assert cmd(c, "quit")["message"] == "bye"
        else:
            proc.send_signal(getattr(signal, how))
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    summary = err.strip().splitlines()[-1]                 # the GUI's quit sums up as quit
    assert summary.endswith("quit" if how == "quit" else f"stopped by {how}"), err
    assert _refused_soon(int(base.rsplit(":", 1)[1]), within=1)


def test_interactive_gui_with_piped_commands(tmp_path):
    conf = write_conf(tmp_path, CHAIN)
    proc = _bvs("run", conf, "--gui")
    try:
        out, err = proc.communicate("step 2\ngui\nquit\n", timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("BVS GUI: http://127.0.0.1:") and lines[1] == "round 2 (2 run)"
    assert lines[2] == lines[0]                            # `gui`: the same server's line
    assert lines[3] == "bye"


def test_bvs_run_gui_cpu_sets_the_render_budget(tmp_path, capsys, monkeypatch):
    import bvs.web.gui as gui_mod

    shares = []
    real = gui_mod.start_gui_for_shell

    def spy(shell, **kwargs):
        srv = real(shell, **kwargs)
        shares.append(srv.gui.budget.share)
        return srv

    monkeypatch.setattr(gui_mod, "start_gui_for_shell", spy)
    conf = write_conf(tmp_path, CHAIN)
    assert main(["run", str(conf), "--no-shell", "--gui-cpu", "20", "--rounds", "1"]) == 0
    assert "BVS GUI: http://127.0.0.1:" in capsys.readouterr().out     # implies --gui
    assert main(["run", str(conf), "--no-shell", "--gui", "--rounds", "1"]) == 0
    assert shares == [pytest.approx(0.20), pytest.approx(gui_mod.RENDER_SHARE)]
    for bad in ("0", "150", "lots"):
        with pytest.raises(SystemExit) as exc:
            main(["run", str(conf), "--gui-cpu", bad])
        assert exc.value.code == 2
        assert "--gui-cpu" in capsys.readouterr().err
