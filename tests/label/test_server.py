"""HTTP-level tests of the labelling server (urllib, no browser).

API requests carry the session token (``srv.headers()``); the security layer itself is
tested in tests/web/test_security.py.
"""

from __future__ import annotations

import json
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import cv2
import numpy as np
import pytest

from bvs.errors import BVSError
from bvs.label import label_mask, list_frames, serve

H, W = 24, 32


def make_dataset(root: Path, videos=None) -> Path:
    videos = videos or {"alpha": [29, 30, 31, 35, 40], "beta": [30, 35]}
    rng = np.random.default_rng(0)
    for video, numbers in videos.items():
        d = root / "img" / video
        d.mkdir(parents=True)
        for n in numbers:
            img = rng.integers(0, 255, (H, W), dtype=np.uint8)
            cv2.imwrite(str(d / f"frame_{n:05d}.png"), img)
            cv2.imwrite(str(d / f"frame_{n:05d}R.png"), img)
    return root


@pytest.fixture
def server(tmp_path):
    srv = serve(make_dataset(tmp_path), port=0)
    yield srv
    srv.shutdown()


def get(srv, path):
    req = urllib.request.Request(srv.base_url + path, headers=srv.headers())
    with urllib.request.urlopen(req, timeout=10) as r:
        return r.status, r.headers.get("Content-Type"), r.read()


def post(srv, path, body, raw=False):
    data = body if raw else json.dumps(body).encode()
    req = urllib.request.Request(srv.base_url + path, data=data, method="POST",
                                 headers={"Content-Type": "application/json",
                                          **srv.headers()})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def rect(x0, y0, x1, y1, mode="include"):
    return {"mode": mode, "points": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]}


def test_list_frames_start_step_and_videos_txt(tmp_path):
    make_dataset(tmp_path)
    assert [(f.video, f.number) for f in list_frames(tmp_path)] == [
        ("alpha", 30), ("alpha", 35), ("alpha", 40), ("beta", 30), ("beta", 35)]
    assert [(f.video, f.number) for f in list_frames(tmp_path, start=29, step=2)] == [
        ("alpha", 29), ("alpha", 31), ("alpha", 35), ("beta", 35)]
    (tmp_path / "videos.txt").write_text("# only beta\nbeta  # the second\n\n")
    assert {f.video for f in list_frames(tmp_path)} == {"beta"}
    (tmp_path / "videos.txt").write_text("gamma\n")
    with pytest.raises(BVSError, match="videos.txt: video 'gamma' has no folder"):
        list_frames(tmp_path)


def test_url_is_loopback_with_picked_port(server):
    assert server.url.startswith("http://127.0.0.1:")
    assert server.port > 0


def test_non_loopback_host_refused(tmp_path):
    make_dataset(tmp_path)
    with pytest.raises(BVSError, match="loopback"):
        serve(tmp_path, host="0.0.0.0")


def test_static_pages(server):
    st, ct, body = get(server, "/")
    assert st == 200 and ct.startswith("text/html") and b"label.js" in body
    for name, kind in [("label.js", "javascript"), ("label.css", "css")]:
        st, ct, body = get(server, "/static/" + name)
        assert st == 200 and kind in ct and body


def test_frames_progress_and_image(server):
    _, ct, body = get(server, "/api/frames")
    prog = json.loads(body)
    assert prog["total"] == 5 and prog["labelled"] == 0
    assert prog["videos"] == {"alpha": {"labelled": 0, "total": 3},
                              "beta": {"labelled": 0, "total": 2}}
    info = json.loads(get(server, "/api/frame?video=alpha&frame=35")[2])
    assert info == {"video": "alpha", "frame": 35, "width": W, "height": H,
                    "polygons": None, "has_mask": False}
    st, ct, png = get(server, "/api/image?video=alpha&frame=35")
    assert ct == "image/png"
    assert png == (server.root / "img/alpha/frame_00035.png").read_bytes()


@pytest.mark.parametrize("path, code, msg", [
    ("/api/frame?video=alpha&frame=31", 404, "not a frame to label"),
    ("/api/frame?video=../img&frame=30", 404, "not a frame to label"),
    ("/api/frame?video=alpha", 400, "required"),
    ("/api/frame?video=alpha&frame=x", 400, "integer"),
    ("/api/mask?video=alpha&frame=30", 404, "no mask"),
    ("/static/../server.py", 404, ""),
    ("/nope", 404, "no such page"),
])
def test_get_errors(server, path, code, msg):
    with pytest.raises(urllib.error.HTTPError) as ei:
        get(server, path)
    assert ei.value.code == code
    assert msg in json.loads(ei.value.read())["error"]


def test_save_writes_mask_and_json(server):
    polys = [rect(2, 4, 20, 23), rect(0, 10, 31, 12, "exclude"), rect(25, 1, 30, 5)]
    st, r = post(server, "/api/save?video=alpha&frame=35", {"polygons": polys})
    assert st == 200 and r["ok"]
    want = np.zeros((H, W), np.uint8)
    want[13:24, 2:21] = 255                     # below the exclude band only
    np.testing.assert_array_equal(want, label_mask((H, W), polys))
    mask = cv2.imread(str(server.root / "meta/section/alpha/frame_00035.png"),
                      cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(mask, want)
    assert r["pixels"] == 11 * 19
    assert r["dropped"] == 6 * 19 + 6 * 5          # rows 4..9 of the include, and the island
    doc = json.loads((server.root / "meta/section/alpha/frame_00035.json").read_text())
    assert doc["video"] == "alpha" and doc["frame"] == 35
    assert (doc["height"], doc["width"]) == (H, W)
    assert doc["polygons"] == [{"mode": p["mode"], "points": [[float(x), float(y)]
                                                               for x, y in p["points"]]}
                               for p in polys]
    assert r["labelled"] == 1 and r["videos"]["alpha"]["labelled"] == 1
    info = json.loads(get(server, "/api/frame?video=alpha&frame=35")[2])
    assert info["has_mask"] and info["polygons"] == doc["polygons"]
    _, ct, png = get(server, "/api/mask?video=alpha&frame=35")
    assert ct == "image/png"
    # edit: saving again replaces the label
    st, r = post(server, "/api/save?video=alpha&frame=35", {"polygons": []})
    assert st == 200 and r["pixels"] == 0
    assert not cv2.imread(str(server.root / "meta/section/alpha/frame_00035.png"), 0).any()
    assert not list((server.root / "meta/section/alpha").glob(".*tmp"))


@pytest.mark.parametrize("body, code, msg", [
    (b"{not json", 400, "not JSON"),
    (b"[]", 400, "'polygons'"),
    (b'{"polygons": [{"mode": "include", "points": [[1, 2]]}]}', 400, "polygon 0"),
    (b'{"polygons": [{"mode": "sideways", "points": [[1,2],[3,4],[5,6]]}]}', 400, "mode"),
])
def test_bad_save_requests_keep_existing_label(server, body, code, msg):
    good = [rect(0, 0, W - 1, H - 1)]
    assert post(server, "/api/save?video=beta&frame=30", {"polygons": good})[0] == 200
    mpath = server.root / "meta/section/beta/frame_00030.png"
    jpath = mpath.with_suffix(".json")
    before = mpath.read_bytes(), jpath.read_bytes()
    st, r = post(server, "/api/save?video=beta&frame=30", body, raw=True)
    assert st == code and msg in r["error"]
    assert (mpath.read_bytes(), jpath.read_bytes()) == before


def test_save_unknown_frame(server):
    st, r = post(server, "/api/save?video=beta&frame=40", {"polygons": []})
    assert st == 404 and "not a frame" in r["error"]
    assert not (server.root / "meta").exists()


def test_foreign_mask_needs_overwrite(server):
    mpath = server.root / "meta/section/beta/frame_00035.png"
    mpath.parent.mkdir(parents=True)
    cv2.imwrite(str(mpath), np.full((H, W), 255, np.uint8))
    before = mpath.read_bytes()
    prog = json.loads(get(server, "/api/frames")[2])
    assert prog["labelled"] == 1 and prog["videos"]["beta"]["labelled"] == 1
    st, r = post(server, "/api/save?video=beta&frame=35", {"polygons": []})
    assert st == 409 and "overwrite" in r["error"]
    assert mpath.read_bytes() == before
    st, r = post(server, "/api/save?video=beta&frame=35", {"polygons": [], "overwrite": True})
    assert st == 200
    assert not cv2.imread(str(mpath), 0).any()


def test_cli_prints_url_and_serves(tmp_path):
    make_dataset(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "bvs.cli.main", "label", str(tmp_path),
                             "--no-browser", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = [proc.stdout.readline() for _ in range(2)]
        assert "0/5 frames labelled in 2 videos" in lines[0]
        url = lines[1].split("serving ", 1)[1].split()[0]
        assert url.startswith("http://127.0.0.1:")
        base, _, fragment = url.partition("/#token=")
        assert len(fragment) >= 32
        req = urllib.request.Request(base + "/api/frames",
                                     headers={"Authorization": "Bearer " + fragment})
        with urllib.request.urlopen(req, timeout=10) as r:
            assert json.loads(r.read())["total"] == 5
        with pytest.raises(urllib.error.HTTPError) as ei:      # no token: no data
            urllib.request.urlopen(base + "/api/frames", timeout=10)
        assert ei.value.code == 401
    finally:
        proc.terminate()
        proc.wait(10)


def test_cli_errors(tmp_path):
    from bvs.cli.main import main
    assert main(["label", str(tmp_path / "missing"), "--no-browser"]) == 2
    make_dataset(tmp_path)
    assert main(["label", str(tmp_path), "--no-browser", "--start", "1000"]) == 2
    assert main(["label", str(tmp_path), "--no-browser", "--host", "0.0.0.0"]) == 2


def frame_version(srv, video, frame):
    req = urllib.request.Request(f"{srv.base_url}/api/frame?video={video}&frame={frame}",
                                 headers=srv.headers())
    with urllib.request.urlopen(req, timeout=10) as r:
        return r.headers["ETag"].strip('"')


def test_stale_version_gets_409_with_reload_hint(server):
    path = "/api/save?video=alpha&frame=30"
    v0 = frame_version(server, "alpha", 30)            # two editors load the same frame
    first = [rect(0, 5, W - 1, H - 1)]
    st, r = post(server, path, {"polygons": first, "version": v0})
    assert st == 200 and r["version"] == frame_version(server, "alpha", 30) != v0
    st, r = post(server, path, {"polygons": [], "version": v0})     # the second, stale
    assert st == 409 and r["conflict"] == "stale" and r["reload"] is True
    assert "reload" in r["error"] and r["version"] == frame_version(server, "alpha", 30)
    doc = json.loads((server.root / "meta/section/alpha/frame_00030.json").read_text())
    assert doc["polygons"] == [{"mode": "include", "points": [[float(x), float(y)]
                                                              for x, y in first[0]["points"]]}]
    st, r = post(server, path, {"polygons": [], "version": f'"{r["version"]}"'})  # reloaded
    assert st == 200
    assert post(server, path, {"polygons": [], "version": 3})[0] == 400


def test_api_needs_the_token(server):
    for path in ("/api/frames", "/api/frame?video=alpha&frame=30",
                 "/api/image?video=alpha&frame=30"):
        with pytest.raises(urllib.error.HTTPError) as ei:
            urllib.request.urlopen(server.base_url + path, timeout=10)
        assert ei.value.code == 401
    req = urllib.request.Request(server.base_url + "/api/save?video=alpha&frame=30",
                                 data=b'{"polygons": []}', method="POST",
                                 headers={"Content-Type": "application/json",
                                          "Authorization": "Bearer wrong"})
    with pytest.raises(urllib.error.HTTPError) as ei:
        urllib.request.urlopen(req, timeout=10)
    assert ei.value.code == 403
    assert not (server.root / "meta").exists()


def test_text_plain_post_refused(server):
    """A cross-origin form or no-cors fetch can only send "simple" types: refused."""
    req = urllib.request.Request(server.base_url + "/api/save?video=alpha&frame=30",
                                 data=b'{"polygons": []}', method="POST",
                                 headers={"Content-Type": "text/plain", **server.headers()})
    with pytest.raises(urllib.error.HTTPError) as ei:
        urllib.request.urlopen(req, timeout=10)
    assert ei.value.code == 415
    assert not (server.root / "meta").exists()


def test_interrupted_save_healed_when_the_server_starts(tmp_path, monkeypatch):
    from bvs.label import dataset as ds
    from bvs.label import store
    make_dataset(tmp_path)
    f = ds.Frame("alpha", 35)
    polys = [rect(0, 5, W - 1, H - 1)]
    real = store.os.replace

    def replace(src, dst):                             # the process dies before the PNG
        if str(dst).endswith(".png"):
            raise KeyboardInterrupt
        real(src, dst)
    monkeypatch.setattr(store.os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        ds.write_label(tmp_path, f, label_mask((H, W), polys), polys)
    monkeypatch.undo()
    assert not ds.mask_path(tmp_path, f).exists()
    srv = serve(tmp_path, port=0)
    try:
        mask = cv2.imread(str(ds.mask_path(tmp_path, f)), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(mask, label_mask((H, W), polys))
        assert json.loads(get(srv, "/api/frames")[2])["labelled"] == 1
    finally:
        srv.shutdown()


def test_allow_remote_is_explicit(tmp_path):
    make_dataset(tmp_path)
    with pytest.raises(BVSError, match="--allow-remote"):
        serve(tmp_path, host="0.0.0.0")


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_cli_ctrl_c_stops_cleanly(tmp_path, signame):
    import signal
    make_dataset(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "bvs.cli.main", "label", str(tmp_path),
                             "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = [proc.stdout.readline() for _ in range(2)]
        assert "serving http://127.0.0.1:" in lines[1] and "#token=" in lines[1]
        proc.send_signal(getattr(signal, signame))
        out, err = proc.communicate(timeout=20)
        assert proc.returncode == 0, err
        assert "stopped" in out and "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
