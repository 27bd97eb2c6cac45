// The BVS live view: module graph, statistics, viewports, controls and log.
// Plain ES module; every API request carries the token from the URL fragment.

const TOKEN = new URLSearchParams(location.hash.slice(1)).get("token") || "";
const AUTH = { Authorization: "Bearer " + TOKEN };
const SVG = "http://www.w3.org/2000/svg";
const $ = (sel) => document.querySelector(sel);
const app = $("#app");

const state = { desc: null, stats: null, fps: 10, views: new Map(), selected: null,
                series: [], lastRound: -1, quit: false };

// -- helpers -------------------------------------------------------------------------------

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null) e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function svg(tag, attrs = {}, parent = null) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.append(e);
  return e;
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const fmt = (x, d = 3) => (typeof x === "number" ? x.toFixed(d) : "–");

async function api(path, opts = {}) {
  const r = await fetch(path, { ...opts, headers: { ...AUTH, ...(opts.headers || {}) } });
  return r;
}

function say(text, error = false) {
  const m = $("#message");
  m.textContent = text;
  m.className = "message" + (error ? " error" : "");
}

function logLine(text, cls) {
  const box = $("#log");
  const atEnd = box.scrollTop + box.clientHeight >= box.scrollHeight - 4;
  box.append(el("div", { class: cls }, text));
  while (box.childElementCount > 500) box.firstElementChild.remove();
  if (atEnd) box.scrollTop = box.scrollHeight;
}

// -- commands: exactly the shell's -------------------------------------------------------------

async function command(line) {
  logLine("> " + line, "command");
  app.dataset.busy = "1";
  try {
    const r = await api("/api/command", { method: "POST", headers: { "Content-Type": "application/json" },
                                          body: JSON.stringify({ command: line }) });
    const reply = await r.json();
    if (!r.ok) { say(reply.error || r.statusText, true); logLine(reply.error || "", "ERROR"); return null; }
    const msg = reply.message || "";
    say(msg, msg.startsWith("error") || msg.startsWith("unknown") || msg.startsWith("usage"));
    if (msg) logLine(msg, "command");
    app.dataset.lastCommand = line;
    app.dataset.lastMessage = msg;
    app.dataset.commands = String(Number(app.dataset.commands || 0) + 1);
    await refresh();
    return reply;
  } catch (e) {
    say("command failed: " + e, true);
    return null;
  } finally {
    delete app.dataset.busy;
  }
}

$("#b-run").addEventListener("click", () => command("run"));
$("#b-pause").addEventListener("click", () => command("pause"));
$("#b-step").addEventListener("click", () => command("step " + ($("#step-n").value || "1")));
$("#b-load").addEventListener("click", () => { const s = $("#load-spec").value.trim(); if (s) command("load " + s); });
$("#b-cmd").addEventListener("click", () => { const s = $("#cmd").value.trim(); if (s) command(s); });
$("#cmd").addEventListener("keydown", (e) => { if (e.key === "Enter") $("#b-cmd").click(); });
$("#load-spec").addEventListener("keydown", (e) => { if (e.key === "Enter") $("#b-load").click(); });
$("#b-quit").addEventListener("click", () => command("quit"));
$("#b-clear").addEventListener("click", () => { $("#log").textContent = ""; });

// -- the graph -------------------------------------------------------------------------------

const VIEW_W = 440, VIEW_H = 330;   // the largest size a viewport shows (see gui.css)
const NODE_W = 150, PORT_H = 15, HEAD_H = 44, COL_GAP = 64, ROW_GAP = 18, LANE_PAD = 14;

function depths(desc) {
  // data-flow depth: a module with no connected input is 0, others 1 + their sources' max
  const d = new Map(desc.modules.map((m) => [m.id, 0]));
  for (let i = 0; i < desc.modules.length; i++) {
    let changed = false;
    for (const c of desc.connections) {
      if (c.from === c.to || !d.has(c.from)) continue;
      const want = d.get(c.from) + 1;
      if (want > d.get(c.to) && want <= desc.modules.length) { d.set(c.to, want); changed = true; }
    }
    if (!changed) break;
  }
  return d;
}

function layout(desc) {
  const depth = depths(desc);
  const pools = Object.keys(desc.pools).sort((a, b) => (a === "main" ? -1 : b === "main" ? 1 : 0));
  const nodes = new Map();
  let y = 8;
  const lanes = [];
  for (const pool of pools) {
    const mods = desc.modules.filter((m) => m.pool === pool);
    const cols = new Map();
    for (const m of mods) {
      const c = depth.get(m.id);
      if (!cols.has(c)) cols.set(c, []);
      cols.get(c).push(m);
    }
    let laneH = 0;
    for (const [c, ms] of cols) {
      let yy = 0;
      for (const m of ms) {
        const h = HEAD_H + PORT_H * Math.max(Object.keys(m.inputs).length, Object.keys(m.outputs).length, 1);
        nodes.set(m.id, { m, x: 70 + c * (NODE_W + COL_GAP), y: y + LANE_PAD + yy, h });
        yy += h + ROW_GAP;
      }
      laneH = Math.max(laneH, yy - ROW_GAP);
    }
    lanes.push({ pool, y, h: laneH + 2 * LANE_PAD });
    y += laneH + 2 * LANE_PAD + 10;
  }
  const maxDepth = Math.max(0, ...depth.values());
  return { nodes, lanes, width: 70 + (maxDepth + 1) * (NODE_W + COL_GAP), height: y };
}

function portY(node, kind, name) {
  const names = Object.keys(kind === "in" ? node.m.inputs : node.m.outputs);
  return node.y + HEAD_H + PORT_H * names.indexOf(name) + PORT_H / 2 - 2;
}

function drawGraph(desc) {
  const g = $("#graph");
  g.replaceChildren();
  const L = layout(desc);
  g.setAttribute("viewBox", `0 0 ${L.width} ${L.height}`);
  g.style.width = "100%";               // scaled to the panel, never wider than natural
  g.style.maxWidth = L.width + "px";
  g.style.height = "auto";
  for (const lane of L.lanes) {
    const lg = svg("g", { class: "lane", "data-pool": lane.pool }, g);
    svg("rect", { x: 2, y: lane.y, width: L.width - 4, height: lane.h, rx: 6 }, lg);
    svg("text", { x: 10, y: lane.y + 16, class: "pool" }, lg).textContent = "pool " + lane.pool;
  }
  const edges = svg("g", { class: "edges" }, g);
  for (const c of desc.connections) {
    const a = L.nodes.get(c.from), b = L.nodes.get(c.to);
    if (!a || !b) continue;
    const x1 = a.x + NODE_W, y1 = portY(a, "out", c.output), x2 = b.x, y2 = portY(b, "in", c.input);
    const dx = Math.max(40, Math.abs(x2 - x1) / 2);
    svg("path", { class: "edge" + (c.cross_pool ? " cross" : ""), "data-from": `${c.from}.${c.output}`,
                  "data-to": `${c.to}.${c.input}`,
                  d: `M${x1},${y1} C${x1 + dx},${y1} ${x2 - dx},${y2} ${x2},${y2}` }, edges);
    const t = svg("text", { class: "edge-label", x: (x1 + x2) / 2, y: (y1 + y2) / 2 - 4, "text-anchor": "middle",
                            "data-from": `${c.from}.${c.output}`, "data-to": `${c.to}.${c.input}` }, edges);
    t.textContent = `${c.output} → ${c.input}`;
  }
  for (const n of L.nodes.values()) {
    const m = n.m;
    const ng = svg("g", { class: "node" + (state.selected === m.id ? " selected" : ""), "data-module": m.id,
                          "data-pool": m.pool, transform: `translate(${n.x},${n.y})` }, g);
    svg("rect", { class: "box", width: NODE_W, height: n.h }, ng);
    svg("text", { class: "id", x: 8, y: 15 }, ng).textContent = m.id;
    svg("text", { class: "lib", x: 8, y: 28 }, ng).textContent = `${m.library} · ${m.pool}`;
    svg("text", { class: "ms", x: 8, y: 40, "data-ms": m.id }, ng).textContent = "";
    ng.addEventListener("click", (e) => { if (!e.target.closest(".port.out")) selectModule(m.id); });
    Object.keys(m.inputs).forEach((name, i) => {
      const pg = svg("g", { class: "port in", "data-input": name }, ng);
      svg("circle", { cx: 0, cy: HEAD_H + PORT_H * i + PORT_H / 2 - 2, r: 4 }, pg);
      svg("text", { x: 8, y: HEAD_H + PORT_H * i + PORT_H / 2 + 2 }, pg).textContent = name;
    });
    Object.keys(m.outputs).forEach((name, i) => {
      const key = `${m.id}.${name}`;
      const pg = svg("g", { class: "port out" + (state.views.has(key) ? " open" : ""), "data-output": name,
                            "data-key": key }, ng);
      const cy = HEAD_H + PORT_H * i + PORT_H / 2 - 2;
      svg("circle", { cx: NODE_W, cy, r: 5 }, pg);
      const t = svg("text", { x: NODE_W - 8, y: cy + 4, "text-anchor": "end" }, pg);
      t.textContent = name;
      const title = svg("title", {}, pg);
      title.textContent = `${key}: ${m.outputs[name].type} — click for a viewport`;
      pg.addEventListener("click", (e) => { e.stopPropagation(); openView(m.id, name); });
    });
  }
  app.dataset.modules = desc.modules.map((m) => m.id).join(",");
  markSlowest();
}

// -- statistics ------------------------------------------------------------------------------

function showStats(st) {
  state.stats = st;
  $("#round").textContent = st.round;
  $("#fps").textContent = fmt(st.fps, 1);
  $("#roundms").textContent = fmt(st.last_round_ms, 3);
  const rs = $("#runstate");
  const run = state.quit ? "quit" : st.state;
  rs.textContent = run;
  rs.className = "state " + run;
  app.dataset.round = String(st.round);
  app.dataset.run = run;
  const body = $("#stats tbody");
  const rows = [];
  for (const [id, s] of Object.entries(st.modules)) {
    const tr = el("tr", { "data-module": id, class: id === st.slowest ? "slowest" : "" },
      el("td", {}, id), el("td", {}, String(s.pool)), el("td", {}, fmt(s.last_ms)),
      el("td", {}, fmt(s.mean_ms)), el("td", {}, String(s.rounds)),
      el("td", { class: s.noinput ? "bad" : "" }, String(s.noinput)),
      el("td", { class: s.fail ? "bad" : "" }, String(s.fail)),
      el("td", { class: s.exceptions ? "bad" : "" }, String(s.exceptions)));
    rows.push(tr);
    const ms = document.querySelector(`text.ms[data-ms="${CSS.escape(id)}"]`);
    if (ms) ms.textContent = `${fmt(s.last_ms)} ms  (mean ${fmt(s.mean_ms)})`;
  }
  body.replaceChildren(...rows);
  $("#pools").textContent = "pools: " + Object.entries(st.pools).map(([k, v]) => `${k} ${fmt(v)} ms`).join(", ")
    + (st.in_execute.length ? "   in execute: " + st.in_execute.map(([m, s]) => `${m} ${s.toFixed(1)} s`).join(", ") : "");
  if (st.round !== state.lastRound) {
    state.lastRound = st.round;
    state.series.push(st.last_round_ms);
    if (state.series.length > 150) state.series.shift();
    plot();
  }
  markSlowest();
}

function markSlowest() {
  const slow = state.stats && state.stats.slowest;
  for (const n of document.querySelectorAll("g.node")) n.classList.toggle("slowest", n.dataset.module === slow);
}

function plot() {
  const c = $("#plot"), ctx = c.getContext("2d");
  const w = c.width, h = c.height, s = state.series;
  ctx.clearRect(0, 0, w, h);
  if (!s.length) return;
  const top = Math.max(...s) * 1.1 || 1;
  ctx.strokeStyle = "#3a3d40";
  ctx.beginPath(); ctx.moveTo(0, h / 2); ctx.lineTo(w, h / 2); ctx.stroke();
  ctx.strokeStyle = "#4fc3f7";
  ctx.beginPath();
  s.forEach((v, i) => { const x = (i / 149) * w, y = h - (v / top) * (h - 4) - 2; if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
  ctx.stroke();
  $("#plot-range").textContent = `0 – ${top.toFixed(3)} ms, last ${s.length} samples`;
}

// -- module panel: options form, hot swap, unload ------------------------------------------

function selectModule(id) {
  state.selected = id;
  for (const n of document.querySelectorAll("g.node")) n.classList.toggle("selected", n.dataset.module === id);
  drawModulePanel();
}

function optionInput(o) {
  let input;
  if (o.choices) {
    input = el("select", { class: "value", name: o.name });
    for (const c of o.choices) input.append(el("option", { value: String(c) }, String(c)));
    input.value = String(o.value);
  } else if (o.type === "bool") {
    input = el("select", { class: "value", name: o.name });
    for (const c of ["on", "off"]) input.append(el("option", { value: c }, c));
    input.value = o.value ? "on" : "off";
  } else {
    const numeric = o.type === "int" || o.type === "float";
    input = el("input", { class: "value", name: o.name, type: numeric ? "number" : "text",
                          step: o.type === "float" ? "any" : (numeric ? "1" : null),
                          min: o.min ?? null, max: o.max ?? null });
    input.value = Array.isArray(o.value) ? o.value.join(", ") : (o.value ?? "");
  }
  if (!o.mutable) input.disabled = true;
  return input;
}

function drawModulePanel() {
  const p = $("#module-panel");
  const m = state.desc && state.desc.modules.find((x) => x.id === state.selected);
  if (!m) { p.hidden = true; p.replaceChildren(); return; }
  p.hidden = false;
  const rows = m.options.map((o) => {
    const input = optionInput(o);
    const set = el("button", { class: "small", "data-set": o.name, title: `set ${m.section}.${o.name}=…` }, "set");
    set.disabled = !o.mutable;
    set.addEventListener("click", () => command(`set ${m.section}.${o.name}=${input.value}`));
    input.addEventListener("keydown", (e) => { if (e.key === "Enter") set.click(); });
    const range = (o.min !== null || o.max !== null) ? ` [${o.min ?? ""}..${o.max ?? ""}]` : "";
    return el("tr", { "data-option": o.name },
      el("td", { class: "name", title: o.doc }, o.name),
      el("td", { class: "type" }, o.type + range),
      el("td", { class: "input" }, input, " ", set),
      el("td", { class: "doc" }, o.doc + (o.mutable ? "" : " (fixed at start)")));
  });
  const hs = el("button", { id: "b-hotswap" }, "hot swap");
  hs.addEventListener("click", () => command("hotswap " + m.id));
  const ul = el("button", { id: "b-unload", class: "danger" }, "unload");
  ul.addEventListener("click", () => command("unload " + m.id));
  const close = el("button", { class: "small" }, "×");
  close.addEventListener("click", () => { state.selected = null; drawModulePanel(); drawGraph(state.desc); });
  p.replaceChildren(
    el("h3", {}, m.id, " ", close),
    el("div", { class: "meta" }, `${m.library} · pool ${m.pool} · section [${m.section}]`),
    el("table", {}, ...rows),
    el("div", { class: "actions" }, hs, ul));
  p.dataset.module = m.id;
}

// -- viewports -------------------------------------------------------------------------------

function openView(mid, out) {
  const key = `${mid}.${out}`;
  if (state.views.has(key)) return;
  const img = el("img", { alt: key });
  img.hidden = true;                    // until the first frame
  const over = el("img", { class: "over", alt: "" });
  over.hidden = true;
  const text = el("div", { class: "text" });
  const info = el("span", { class: "info" }, "waiting for a value…");
  const base = el("select", { title: "show this mask over another viewport" }, el("option", { value: "" }, "over: –"));
  base.hidden = true;
  const close = el("button", { class: "small", title: "close" }, "×");
  const box = el("div", { class: "viewport", "data-key": key, "data-seq": "0" },
    el("div", { class: "bar" }, el("span", { class: "title" }, key), info, base, close),
    el("div", { class: "stage" }, img, over), text);
  const vp = { key, mid, out, box, img, over, text, info, base, seq: 0, url: null, open: true, kind: "" };
  close.addEventListener("click", () => closeView(key));
  base.addEventListener("change", () => drawOverlay(vp));
  state.views.set(key, vp);
  $("#viewports").append(box);
  for (const v of state.views.values()) fillBases(v);
  const port = document.querySelector(`.port.out[data-key="${CSS.escape(key)}"]`);
  if (port) port.classList.add("open");
  viewLoop(vp);
}

function closeView(key) {
  const vp = state.views.get(key);
  if (!vp) return;
  vp.open = false;
  vp.box.remove();
  if (vp.url) URL.revokeObjectURL(vp.url);
  state.views.delete(key);
  for (const v of state.views.values()) { fillBases(v); drawOverlay(v); }
  const port = document.querySelector(`.port.out[data-key="${CSS.escape(key)}"]`);
  if (port) port.classList.remove("open");
}

function fillBases(vp) {
  const keep = vp.base.value;
  vp.base.replaceChildren(el("option", { value: "" }, "over: –"));
  for (const k of state.views.keys()) if (k !== vp.key) vp.base.append(el("option", { value: k }, "over " + k));
  vp.base.value = state.views.has(keep) ? keep : "";
}

function drawOverlay(vp) {
  // a mask viewport shows its mask over the image of the viewport chosen in its select
  const b = vp.base.value && state.views.get(vp.base.value);
  if (vp.kind === "mask" && b && b.url) {
    vp.img.src = b.url;
    vp.over.src = vp.url;
    vp.over.hidden = false;
  } else {
    vp.over.hidden = true;
    if (vp.url) vp.img.src = vp.url;
  }
}

function viewSize() {
  // the size the page shows: VIEW_W x VIEW_H, less where the window is narrower, so the
  // server never renders pixels the browser would only scale away
  const room = ($("#viewports").clientWidth || VIEW_W) - 24;
  const w = Math.max(160, Math.min(VIEW_W, Math.floor(room)));
  return [w, Math.round(w * VIEW_H / VIEW_W)];
}

async function viewLoop(vp) {
  // the server's render budget may give this viewport less than state.fps (X-BVS-Fps)
  const period = () => 1000 / (vp.fps || state.fps || 10);
  while (vp.open && !state.quit) {
    const t0 = performance.now();
    let r;
    try {
      // JPEG (cheaper to encode) once the value is known to be an image or a colour map;
      // PNG for masks (alpha) and text
      const ext = vp.kind === "image" || vp.kind === "colormap" ? "jpg" : "png";
      const [w, h] = viewSize();
      r = await api(`/api/view/${encodeURIComponent(vp.mid)}/${encodeURIComponent(vp.out)}.${ext}?after=${vp.seq}&wait=2&w=${w}&h=${h}`);
    } catch (e) {
      vp.info.textContent = "connection lost; retrying";
      await sleep(1000);
      continue;
    }
    if (r.status === 200) {
      const blob = await r.blob();
      if (!vp.open) break;
      const old = vp.url;
      vp.url = URL.createObjectURL(blob);
      vp.seq = Number(r.headers.get("X-BVS-Seq"));
      vp.kind = r.headers.get("X-BVS-Kind");
      const what = decodeURIComponent(r.headers.get("X-BVS-Text") || "");
      const range = r.headers.get("X-BVS-Range");
      vp.box.dataset.seq = String(vp.seq);
      vp.box.dataset.round = r.headers.get("X-BVS-Round");
      vp.box.dataset.kind = vp.kind;
      vp.box.classList.toggle("mask", vp.kind === "mask");
      vp.base.hidden = vp.kind !== "mask";
      vp.fps = Number(r.headers.get("X-BVS-Fps")) || state.fps;
      vp.box.dataset.fps = String(vp.fps);
      const slow = vp.fps < state.fps ? ` · ${fmt(vp.fps, 1)} fps (render budget)` : "";
      vp.info.textContent = `round ${vp.box.dataset.round} · #${vp.seq} · ${what}` + (range ? ` · range ${range}` : "") + slow;
      vp.text.textContent = vp.kind === "text" ? what : "";
      vp.img.hidden = false;
      await new Promise((res) => { vp.img.onload = res; vp.img.onerror = res; drawOverlay(vp); if (vp.kind === "mask" && !vp.over.hidden) res(); });
      vp.box.dataset.shown = String(vp.seq);
      const stamp = r.headers.get("X-BVS-Stamp");   // send() time, ns: latency to the page
      if (stamp) vp.box.dataset.latency = (Date.now() - Number(stamp) / 1e6).toFixed(1);
      // other masks drawn over this one follow it
      for (const o of state.views.values()) if (o !== vp && o.base.value === vp.key) drawOverlay(o);
      if (old) setTimeout(() => URL.revokeObjectURL(old), 1000);
    } else if (r.status === 204) {
      vp.info.textContent = "no value yet";
    } else {
      let msg = r.statusText;
      try { msg = (await r.json()).error || msg; } catch (e) { /* not JSON */ }
      vp.info.textContent = msg;
      vp.box.dataset.error = msg;
      if (r.status === 404) { await sleep(2000); continue; }
    }
    const rest = period() - (performance.now() - t0);
    if (rest > 0) await sleep(rest);
  }
}

// -- the live stream (Server-Sent Events read with fetch, so it can send the token) ----------

async function refresh() {
  const r = await api("/api/system");
  if (!r.ok) { say((await r.json()).error || r.statusText, true); return; }
  const d = await r.json();
  state.fps = d.gui.fps;
  setDesc(d);
  showStats(d.statistics);
}

function setDesc(d) {
  const before = state.desc ? JSON.stringify([state.desc.modules.map((m) => [m.id, m.pool, Object.keys(m.inputs), Object.keys(m.outputs)]), state.desc.connections]) : "";
  state.desc = d;
  const after = JSON.stringify([d.modules.map((m) => [m.id, m.pool, Object.keys(m.inputs), Object.keys(m.outputs)]), d.connections]);
  if (before !== after) drawGraph(d);
  if (state.selected && !d.modules.some((m) => m.id === state.selected)) state.selected = null;
  const editing = document.activeElement && $("#module-panel").contains(document.activeElement);
  if (!editing) drawModulePanel();
}

function handle(name, data) {
  if (name === "stats") showStats(data);
  else if (name === "system") { setDesc(data); }
  else if (name === "log") for (const e of data) logLine(`${new Date(e.time * 1000).toLocaleTimeString()} ${e.level[0]} ${e.logger}: ${e.message}`, e.level);
  else if (name === "quit") {
    state.quit = true;
    app.dataset.state = "quit";
    app.dataset.run = "quit";
    $("#runstate").textContent = "quit";
    $("#runstate").className = "state quit";
    say("the system has quit");
  }
}

async function stream() {
  while (!state.quit) {
    try {
      const r = await api("/api/events");
      if (!r.ok) throw new Error(r.status + " " + r.statusText);
      app.dataset.state = "ready";
      const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
      let buf = "";
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buf += value;
        let i;
        while ((i = buf.indexOf("\n\n")) >= 0) {
          const chunk = buf.slice(0, i);
          buf = buf.slice(i + 2);
          let ev = "message", data = "";
          for (const line of chunk.split("\n")) {
            if (line.startsWith("event:")) ev = line.slice(6).trim();
            else if (line.startsWith("data:")) data += line.slice(5).trim();
          }
          if (data) handle(ev, JSON.parse(data));
        }
      }
    } catch (e) {
      if (!state.quit) say("live stream lost (" + e.message + "); reconnecting", true);
    }
    if (!state.quit) { app.dataset.state = "reconnecting"; await sleep(1000); }
  }
}

async function main() {
  if (!TOKEN) { say("no token in the URL: open the link `bvs run --gui` printed", true); app.dataset.state = "no-token"; return; }
  history.replaceState(null, "", location.pathname + location.search + "#token=" + encodeURIComponent(TOKEN));
  try { await refresh(); } catch (e) { say("cannot reach the system: " + e, true); }
  stream();
}

main();
