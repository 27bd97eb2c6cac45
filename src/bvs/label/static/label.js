// bvs label: browser UI of the labelling tool (served by bvs.label.server).
// Vertices are integer image pixels (column, row); the server rasterises and keeps only
// the region 4-connected to the bottom border.
// Every API request carries the session token from the URL fragment (#token=...) in an
// Authorization header; images are fetched the same way and shown from blob: URLs.
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const app = $("app"), canvas = $("canvas"), ctx = canvas.getContext("2d");
  const S = {
    frames: [], videos: {}, index: -1, info: null, img: null, mask: null, showMask: true,
    polygons: [], current: [], mode: "include", dirty: false, armed: null, mouse: null,
    version: null,
  };
  const TOKEN = new URLSearchParams(location.hash.slice(1)).get("token") || "";
  const AUTH = { Authorization: "Bearer " + TOKEN };

  function status(msg, kind) {
    const el = $("status");
    el.textContent = msg;
    el.className = kind || "";
  }
  function setState(st) { app.dataset.state = st; }
  const q = (f) => "video=" + encodeURIComponent(f.video) + "&frame=" + f.frame;

  async function request(path, opts) {
    opts = opts || {};
    const r = await fetch(path, Object.assign({}, opts, {
      headers: Object.assign({}, opts.headers || {}, AUTH), credentials: "omit",
      cache: "no-store" }));
    if (!r.ok) {
      let body = null;
      try { body = await r.json(); } catch (e) { body = { error: "bad reply (" + r.status + ")" }; }
      const err = new Error(body.error || r.statusText);
      err.status = r.status; err.body = body;
      throw err;
    }
    return r;
  }
  async function api(path, opts) {
    const r = await request(path, opts);
    const body = await r.json();
    body._etag = r.headers.get("ETag");
    return body;
  }
  async function loadImage(src) {
    const blob = await (await request(src)).blob();
    const url = URL.createObjectURL(blob);
    try {
      return await new Promise((res, rej) => {
        const im = new Image();
        im.onload = () => res(im);
        im.onerror = () => rej(new Error("cannot load " + src));
        im.src = url;
      });
    } finally { URL.revokeObjectURL(url); }
  }
  function hashFor(f) {
    return "#token=" + encodeURIComponent(TOKEN) + "&" + q(f);
  }
  function tintMask(im) {
    const c = document.createElement("canvas");
    c.width = im.naturalWidth; c.height = im.naturalHeight;
    const g = c.getContext("2d");
    g.drawImage(im, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height), p = d.data;
    for (let i = 0; i < p.length; i += 4) {
      const on = p[i] > 127;
      p[i] = 0; p[i + 1] = 230; p[i + 2] = 118; p[i + 3] = on ? 255 : 0;
    }
    g.putImageData(d, 0, 0);
    return c;
  }

  // ---- geometry ---------------------------------------------------------------------
  function scale() { return S.info ? canvas.width / S.info.width : 1; }
  function layout() {
    if (!S.info) return;
    const st = $("stage"), dpr = window.devicePixelRatio || 1;
    const aw = Math.max(50, st.clientWidth - 88), ah = Math.max(50, st.clientHeight - 88);
    const k = Math.min(aw / S.info.width, ah / S.info.height);
    const cssW = Math.floor(S.info.width * k), cssH = Math.floor(S.info.height * k);
    canvas.style.width = cssW + "px"; canvas.style.height = cssH + "px";
    canvas.width = Math.round(cssW * dpr); canvas.height = Math.round(cssH * dpr);
    draw();
  }
  function toPixel(ev) {
    const r = canvas.getBoundingClientRect();
    const x = Math.floor((ev.clientX - r.left) / r.width * S.info.width);
    const y = Math.floor((ev.clientY - r.top) / r.height * S.info.height);
    return [Math.min(S.info.width - 1, Math.max(0, x)), Math.min(S.info.height - 1, Math.max(0, y))];
  }
  const cx = (p) => (p + 0.5) * scale();

  // ---- drawing ----------------------------------------------------------------------
  function path(pts, close) {
    ctx.beginPath();
    pts.forEach((p, i) => (i ? ctx.lineTo(cx(p[0]), cx(p[1])) : ctx.moveTo(cx(p[0]), cx(p[1]))));
    if (close) ctx.closePath();
  }
  function draw() {
    ctx.imageSmoothingEnabled = false;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (!S.img) return;
    ctx.drawImage(S.img, 0, 0, canvas.width, canvas.height);
    if (S.mask && S.showMask) {
      ctx.globalAlpha = 0.35;
      ctx.drawImage(S.mask, 0, 0, canvas.width, canvas.height);
      ctx.globalAlpha = 1;
    }
    const lw = Math.max(1.5, (window.devicePixelRatio || 1) * 1.5);
    for (const poly of S.polygons) {
      const inc = poly.mode === "include";
      path(poly.points, true);
      ctx.fillStyle = inc ? "rgba(67,160,71,0.25)" : "rgba(229,57,53,0.30)";
      ctx.fill("evenodd");
      ctx.lineWidth = lw;
      ctx.strokeStyle = inc ? "#66bb6a" : "#ef5350";
      ctx.stroke();
    }
    if (S.current.length) {
      const col = S.mode === "include" ? "#b9f6ca" : "#ff8a80";
      const pts = S.mouse ? S.current.concat([S.mouse]) : S.current;
      path(pts, false);
      ctx.lineWidth = lw; ctx.strokeStyle = col; ctx.setLineDash([6, 4]); ctx.stroke();
      ctx.setLineDash([]);
      S.current.forEach((p, i) => {
        const r = i === 0 ? 5 : 3;
        ctx.fillStyle = i === 0 ? "#fff" : col;
        ctx.fillRect(cx(p[0]) - r, cx(p[1]) - r, 2 * r, 2 * r);
      });
    }
    app.dataset.polygons = String(S.polygons.length);
    app.dataset.vertices = String(S.current.length);
  }

  // ---- progress & header ------------------------------------------------------------
  function renderProgress() {
    const total = S.frames.length, done = S.frames.filter((f) => f.labelled).length;
    $("total").textContent = done + " / " + total + " frames labelled";
    $("total-bar").style.width = (total ? (100 * done / total) : 0) + "%";
    app.dataset.labelled = String(done);
    const tbl = $("videos");
    tbl.innerHTML = "";
    const cur = S.frames[S.index];
    for (const [name, v] of Object.entries(S.videos)) {
      const tr = document.createElement("tr");
      if (cur && cur.video === name) tr.className = "current";
      const pct = v.total ? (100 * v.labelled / v.total) : 0;
      tr.innerHTML = "<td></td><td class='n'></td><td class='b'><div class='bar'><div></div></div></td>";
      tr.children[0].textContent = name;
      tr.children[1].textContent = v.labelled + "/" + v.total;
      tr.querySelector(".bar > div").style.width = pct + "%";
      tr.addEventListener("click", () => jumpVideo(name));
      tbl.appendChild(tr);
    }
  }
  function recount() {
    const v = {};
    for (const f of S.frames) {
      const e = v[f.video] || (v[f.video] = { labelled: 0, total: 0 });
      e.total++; if (f.labelled) e.labelled++;
    }
    S.videos = v;
  }
  function renderHeader() {
    const f = S.frames[S.index];
    if (!f) return;
    const inVideo = S.frames.filter((g) => g.video === f.video);
    const k = inVideo.findIndex((g) => g.frame === f.frame) + 1;
    $("where").textContent = f.video + "  frame " + String(f.frame).padStart(5, "0") +
      "  (" + k + "/" + inVideo.length + ")" + (f.labelled ? "  ✓" : "") + (S.dirty ? "  *" : "");
    const m = $("mode");
    m.textContent = S.mode; m.className = "mode " + S.mode;
    app.dataset.mode = S.mode;
    app.dataset.video = f.video;
    app.dataset.frame = String(f.frame);
    app.dataset.dirty = S.dirty ? "1" : "0";
  }

  // ---- frames -----------------------------------------------------------------------
  async function load(i) {
    if (i < 0 || i >= S.frames.length) return;
    const f = S.frames[i];
    setState("loading");
    status("loading " + f.video + " " + f.frame + "…");
    try {
      const info = await api("/api/frame?" + q(f));
      const version = (info._etag || "").replace(/"/g, "");
      delete info._etag;
      const img = await loadImage("/api/image?" + q(f));
      let mask = null;
      if (info.has_mask) mask = tintMask(await loadImage("/api/mask?" + q(f) + "&t=" + Date.now()));
      Object.assign(S, { index: i, info, img, mask, polygons: info.polygons || [], current: [],
        dirty: false, armed: null, mouse: null, version });
      f.labelled = info.has_mask;
      delete app.dataset.conflict;
      history.replaceState(null, "", hashFor(f));
      recount(); renderHeader(); renderProgress(); layout();
      let msg = "ready";
      if (info.has_mask && !info.polygons) msg = "existing mask has no polygons JSON (shown green); saving will replace it";
      else if (info.polygons) msg = "loaded " + info.polygons.length + " saved polygons";
      status(msg);
      setState("ready");
    } catch (e) {
      status("error: " + e.message, "error");
      setState("error");
    }
  }
  function go(i, key) {
    if (i < 0 || i >= S.frames.length) { status(i < 0 ? "first frame" : "last frame"); return; }
    if (S.dirty && S.armed !== key) {
      S.armed = key;
      status("unsaved changes: press again to discard them, or s to save", "error");
      return;
    }
    load(i);
  }
  function nextUnlabelled() {
    for (let k = 1; k <= S.frames.length; k++) {
      const j = (S.index + k) % S.frames.length;
      if (!S.frames[j].labelled) return go(j, "u");
    }
    status("every frame is labelled", "ok");
  }
  function jumpVideo(name) {
    let j = S.frames.findIndex((f) => f.video === name && !f.labelled);
    if (j < 0) j = S.frames.findIndex((f) => f.video === name);
    if (j >= 0) go(j, "v:" + name);
  }

  // ---- editing ----------------------------------------------------------------------
  function touch() { S.dirty = true; S.armed = null; renderHeader(); draw(); }
  function closePolygon() {
    if (S.current.length < 3) { status("a polygon needs at least 3 vertices", "error"); return false; }
    S.polygons.push({ mode: S.mode, points: S.current });
    S.current = [];
    touch();
    status("polygon closed (" + S.polygons.length + " total)");
    return true;
  }
  function undo() {
    if (S.current.length) S.current.pop();
    else if (S.polygons.length) S.polygons.pop();
    else { status("nothing to undo"); return; }
    touch();
    status("undone");
  }
  function setMode(m) {
    S.mode = m || (S.mode === "include" ? "exclude" : "include");
    renderHeader(); draw();
    status("mode: " + S.mode);
  }
  async function save() {
    if (!S.info || app.dataset.state === "saving") return;
    if (S.current.length >= 3) closePolygon();
    else if (S.current.length) {
      status("open polygon has fewer than 3 vertices: add vertices or undo", "error"); return;
    }
    const f = S.frames[S.index];
    const overwrite = S.armed === "overwrite";
    setState("saving");
    try {
      const r = await api("/api/save?" + q(f), {
        method: "POST", headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ polygons: S.polygons, overwrite, version: S.version }),
      });
      f.labelled = true;
      S.dirty = false; S.armed = null; S.version = r.version;
      S.mask = tintMask(await loadImage("/api/mask?" + q(f) + "&t=" + Date.now()));
      S.info.has_mask = true; S.info.polygons = S.polygons;
      recount(); renderHeader(); renderProgress(); draw();
      status("saved " + f.video + " " + f.frame + ": " + r.pixels + " px" +
        (r.dropped ? ", " + r.dropped + " px dropped (not connected to the bottom)" : ""), "ok");
      setState("saved");
    } catch (e) {
      if (e.status === 409 && e.body && e.body.conflict === "stale") {
        // Someone saved this frame since we loaded it: never overwrite their label blindly.
        S.armed = "r";
        app.dataset.conflict = "stale";
        status("not saved: " + e.message + " (press r to reload; your unsaved polygons " +
          "will be discarded)", "error");
      } else if (e.status === 409) {
        S.armed = "overwrite";
        status("a mask without polygons exists: press s again to replace it", "error");
      } else status("save failed: " + e.message, "error");
      setState("error");
    }
  }

  // ---- events -----------------------------------------------------------------------
  // Clicks up to MARGIN css px outside the image snap to its border, so vertices on the
  // bottom row (where an accessible section must start) are easy to place.
  const MARGIN = 40, stage = $("stage");
  function inReach(ev) {
    const r = canvas.getBoundingClientRect();
    return ev.clientX >= r.left - MARGIN && ev.clientX <= r.right + MARGIN &&
      ev.clientY >= r.top - MARGIN && ev.clientY <= r.bottom + MARGIN;
  }
  stage.addEventListener("click", (ev) => {
    if (!S.info || !inReach(ev)) return;
    const p = toPixel(ev);
    if (S.current.length >= 3) {
      const a = S.current[0], s = scale();
      if (Math.hypot((a[0] - p[0]) * s, (a[1] - p[1]) * s) < 8 * (window.devicePixelRatio || 1)) {
        closePolygon(); return;
      }
    }
    S.current.push(p);
    touch();
  });
  stage.addEventListener("contextmenu", (ev) => {
    if (!inReach(ev)) return;
    ev.preventDefault();
    if (S.current.length) closePolygon();
  });
  stage.addEventListener("mousemove", (ev) => {
    if (!S.info) return;
    S.mouse = inReach(ev) ? toPixel(ev) : null;
    if (S.current.length) draw();
  });
  stage.addEventListener("mouseleave", () => { S.mouse = null; draw(); });
  window.addEventListener("resize", layout);
  window.addEventListener("beforeunload", (ev) => { if (S.dirty) { ev.preventDefault(); ev.returnValue = ""; } });

  const click = (id, fn) => $(id).addEventListener("click", (ev) => { ev.currentTarget.blur(); fn(); });
  click("b-prev", () => go(S.index - 1, "p"));
  click("b-next", () => go(S.index + 1, "n"));
  click("b-mode", () => setMode());
  click("b-close", closePolygon);
  click("b-undo", undo);
  click("b-save", save);
  click("b-overlay", () => { S.showMask = !S.showMask; draw(); });

  document.addEventListener("keydown", (ev) => {
    if (ev.altKey || ev.metaKey) return;
    const k = ev.key, ctrl = ev.ctrlKey;
    let handled = true;
    if (ctrl && (k === "s" || k === "S")) save();
    else if (ctrl && (k === "z" || k === "Z")) undo();
    else if (ctrl) handled = false;
    else if (k === "s" || k === "S") save();
    else if (k === "n" || k === "ArrowRight" || k === "PageDown") go(S.index + 1, "n");
    else if (k === "p" || k === "ArrowLeft" || k === "PageUp") go(S.index - 1, "p");
    else if (k === "u") nextUnlabelled();
    else if (k === "r") go(S.index, "r");
    else if (k === "Enter" || k === "c") closePolygon();
    else if (k === "z" || k === "Backspace") undo();
    else if (k === "m") setMode();
    else if (k === "i") setMode("include");
    else if (k === "e") setMode("exclude");
    else if (k === "o") { S.showMask = !S.showMask; draw(); }
    else if (k === "Escape") { if (S.current.length) { S.current = []; touch(); status("open polygon dropped"); } }
    else handled = false;
    if (handled) ev.preventDefault();
  });

  // ---- start ------------------------------------------------------------------------
  (async function init() {
    if (!TOKEN) {
      status("no session token in the URL: open the URL that bvs label printed " +
        "(http://127.0.0.1:PORT/#token=...)", "error");
      setState("error");
      return;
    }
    try {
      const r = await api("/api/frames");
      S.frames = r.frames;
      if (!S.frames.length) { status("no frames to label", "error"); setState("error"); return; }
      recount();
      const h = new URLSearchParams(location.hash.slice(1));
      let i = S.frames.findIndex((f) => f.video === h.get("video") && String(f.frame) === h.get("frame"));
      if (i < 0) i = S.frames.findIndex((f) => !f.labelled);
      await load(i < 0 ? 0 : i);
    } catch (e) {
      status("error: " + e.message, "error"); setState("error");
    }
  })();
})();
