// swarm gcs in the browser. Everything the page shows comes pushed from the ground station
// over one WebSocket ("snapshot" documents); the page only draws them and sends requests.
// Text from the swarm (STATUSTEXT reasons, events) is always set as textContent, never HTML.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const TRACK_PIECES = 6; // a track is drawn in pieces of rising opacity: it fades with age

const S = {
  ws: null, hello: null, snap: null, page: null, snapshots: 0, seen: [],
  view: { auto: true, cx: 0, cy: 0, span: 400 },
  preview: null, // the last formation plan previewed
  placeDrag: null, // a predicted place being dragged: {angles, radius, i}
  paramUav: "all", paramInputs: new Map(),
  rec: { playing: false, t: 0, inFlight: false, want: null, lastTick: 0 },
};

const $ = (id) => document.getElementById(id);

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function sv(tag, attrs) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  return e;
}

function fmt(v, digits) {
  return (v === null || v === undefined || !Number.isFinite(v)) ? "-" : v.toFixed(digits);
}

function colour(sysid, n) {
  const hue = Math.round((sysid - 1) * 360 / Math.max(n || 1, 1) + 210) % 360;
  return `hsl(${hue} 70% 42%)`;
}

function showError(text) {
  $("error").textContent = text || "";
}

// -- connection ---------------------------------------------------------------------------
function connect() {
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  S.ws = ws;
  ws.onopen = () => { $("conn").textContent = "connected"; $("conn").classList.remove("off"); };
  ws.onclose = () => {
    $("conn").textContent = "not connected"; $("conn").classList.add("off");
    S.rec.inFlight = false;
    setTimeout(connect, 1000);
  };
  ws.onmessage = (e) => onMessage(JSON.parse(e.data));
}

function send(doc) {
  if (!S.ws || S.ws.readyState !== WebSocket.OPEN) {
    showError("not connected to the ground station");
    return false;
  }
  S.ws.send(JSON.stringify(doc));
  return true;
}

function onMessage(m) {
  if (m.type === "hello") onHello(m);
  else if (m.type === "snapshot") onSnapshot(m);
  else if (m.type === "error") showError(m.error);
  else if (m.type === "formation") onPlan(m);
}

function onHello(m) {
  S.hello = m; S.page = m.page;
  $("title").textContent = m.title;
  document.title = m.title;
  const live = m.mode === "live";
  $("mode").textContent = live ? "live" : "recording";
  $("mode").classList.toggle("rec", !live);
  $("signed").classList.toggle("hidden", !m.signed);
  $("player").classList.toggle("hidden", live);
  for (const id of ["reshape", "fetch"]) $(id).classList.toggle("hidden", !live);
  if (!live) setupRecording(m);
  fillParamUavs(m.n);
}

function onSnapshot(s) {
  S.snap = s; S.snapshots += 1;
  const pic = $("picture");
  pic.dataset.t = s.t; pic.dataset.count = S.snapshots;
  $("clock").textContent = s.mode === "live" ? `t = ${fmt(s.t, 1)} s` : `sim t = ${fmt(s.t, 1)} s`;
  if (s.mode === "recording") {
    S.rec.inFlight = false;
    $("slider-t").textContent = `${fmt(s.t, 1)} s`;
    requestFrame();
  }
  if (S.hello && s.n !== S.paramUavCount) fillParamUavs(s.n); // swarm size learnt from heartbeats
  drawPicture(s);
  if (!document.body.dataset.firstFrameMs) { // since the page began loading (its own clock)
    document.body.dataset.firstFrameMs = performance.now().toFixed(0);
  }
  S.seen.push(s.t); if (S.seen.length > 100) S.seen.shift(); // the documents shown, by time
  drawFormation(s);
  drawTable(s);
  drawPlots(s);
  drawParams(s);
  drawWrites(s);
  drawEvents(s);
}

// -- the picture --------------------------------------------------------------------------
function fitView(s) {
  const t = s.target || [0, 0];
  let ext = s.predicted ? s.predicted.radius_m : 0;
  for (const u of s.uavs) {
    if (u.east_m !== null) ext = Math.max(ext, Math.hypot(u.east_m - t[0], u.north_m - t[1]));
  }
  S.view.cx = t[0]; S.view.cy = t[1]; S.view.span = Math.max(2.5 * ext, 50);
}

function applyView() {
  const pic = $("picture");
  const w = pic.clientWidth || 1, h = pic.clientHeight || 1;
  const v = S.view, aspect = w / h;
  const sw = aspect >= 1 ? v.span * aspect : v.span, sh = aspect >= 1 ? v.span : v.span / aspect;
  pic.setAttribute("viewBox", `${v.cx - sw / 2} ${-v.cy - sh / 2} ${sw} ${sh}`);
  S.view.mPerPx = sh / h;
}

function drawPicture(s) {
  if (S.view.auto) fitView(s);
  applyView();
  const px = S.view.mPerPx;
  const n = s.n || s.uavs.length;
  const t = s.target || [0, 0];
  const target = $("layer-target"); target.replaceChildren();
  if (s.target) {
    const g = sv("g", { class: "target", transform: `translate(${t[0]} ${-t[1]})` });
    const a = 7 * px;
    g.append(sv("path", { d: `M${-a} ${-a}L${a} ${a}M${-a} ${a}L${a} ${-a}` }));
    target.append(g);
  }
  const circle = $("layer-circle"); circle.replaceChildren();
  const places = $("layer-places"); places.replaceChildren();
  if (s.predicted) {
    circle.append(sv("circle", { class: "pred-circle", cx: t[0], cy: -t[1], r: s.predicted.radius_m }));
    (s.predicted.places || []).forEach((p, i) => {
      places.append(sv("circle", { class: "pred-place", cx: p[0], cy: -p[1], r: 6 * px,
        "data-uav": i + 1 }));
      const lab = sv("text", { class: "pred-label", x: p[0] + 7 * px, y: -p[1] - 7 * px,
        fill: "#2a6" });
      lab.textContent = `${i + 1}'`;
      places.append(lab);
    });
  }
  drawPreview();
  const tracks = $("layer-tracks"); tracks.replaceChildren();
  for (const [id, pts] of Object.entries(s.tracks || {})) {
    const good = pts.filter((p) => p[0] !== null);
    const u = s.uavs.find((x) => String(x.sysid) === id);
    if (u && u.east_m !== null) good.push([u.east_m, u.north_m]);
    const piece = Math.max(2, Math.ceil(good.length / TRACK_PIECES));
    for (let k = 0, j = 0; k < good.length - 1; k += piece - 1, j++) {
      const seg = good.slice(k, k + piece);
      const age = 1 - (k + seg.length / 2) / good.length; // 1 oldest .. 0 newest
      tracks.append(sv("polyline", { class: "track", stroke: colour(+id, n),
        "stroke-opacity": (0.85 * (1 - age) + 0.08).toFixed(2),
        points: seg.map((p) => `${p[0]},${-p[1]}`).join(" ") }));
    }
  }
  const layer = $("layer-uavs"); layer.replaceChildren();
  for (const u of s.uavs) {
    if (u.east_m === null) continue;
    const cls = ["uav"]; if (u.fallback) cls.push("fallback"); if (u.silent) cls.push("silent");
    const g = sv("g", { class: cls.join(" "), "data-uav": u.sysid, "data-east": u.east_m,
      "data-north": u.north_m, "data-mode": u.mode,
      transform: `translate(${u.east_m} ${-u.north_m})` });
    const a = 11 * px;
    const body = sv("path", { class: "body", fill: colour(u.sysid, n),
      d: `M0 ${-a}L${0.6 * a} ${0.7 * a}L0 ${0.35 * a}L${-0.6 * a} ${0.7 * a}Z`,
      transform: `rotate(${u.heading_deg || 0})` });
    g.append(body, sv("circle", { class: "ring", r: 1.25 * a }));
    const lab = sv("text", { x: 1.3 * a, y: -1.1 * a, fill: colour(u.sysid, n) });
    lab.textContent = u.fallback ? `${u.sysid} ${u.fallback}` : (u.silent ? `${u.sysid} silent` : `${u.sysid}`);
    g.append(lab);
    const tip = sv("title"); tip.textContent = `UAV ${u.sysid}: ${u.mode}`;
    g.append(tip);
    layer.append(g);
  }
}

function drawPreview() {
  const layer = $("layer-preview"); layer.replaceChildren();
  const s = S.snap;
  if (!s) return;
  const t = s.target || [0, 0], px = S.view.mPerPx;
  let radius = null, places = [];
  if (S.placeDrag) { // the places being dragged, before any preview comes back
    radius = S.placeDrag.radius;
    places = S.placeDrag.angles.map((a) => [t[0] + radius * Math.cos(a), t[1] + radius * Math.sin(a)]);
  } else if (S.preview) {
    radius = S.preview.predicted.radius_m; places = S.preview.predicted.places || [];
  }
  if (radius === null) return;
  layer.append(sv("circle", { class: "preview-circle", cx: t[0], cy: -t[1], r: radius }));
  places.forEach((q, i) => {
    layer.append(sv("circle", { class: "preview-place", cx: q[0], cy: -q[1], r: 8 * px, "data-uav": i + 1 }));
  });
}

// Dragging a predicted (or previewed) place around the target sets new separations: the
// other places stay, the separations are read off the angles (counter-clockwise, UAV i to
// i+1, as the paper's f_i), and releasing it asks for a preview of that formation.
function placesNow() {
  const s = S.snap;
  const src = S.preview ? S.preview.predicted : (s && s.predicted);
  if (!s || !src || !src.places) return null;
  const t = s.target || [0, 0];
  return { radius: src.radius_m, angles: src.places.map((q) => Math.atan2(q[1] - t[1], q[0] - t[0])) };
}

function separationsOf(angles) {
  const two = 2 * Math.PI;
  return angles.map((a, i) => {
    const f = ((angles[(i + 1) % angles.length] - a) % two + two) % two;
    return Math.round(f * 1800 / Math.PI) / 10;
  });
}

function pointerMetres(e) {
  const r = $("picture").getBoundingClientRect(), px = S.view.mPerPx || 1;
  return [S.view.cx + (e.clientX - r.left - r.width / 2) * px,
    S.view.cy - (e.clientY - r.top - r.height / 2) * px];
}

// The places turn with the swarm (at V / R: 50 px a second at x1 on a 500 px picture), too
// fast to press on: a press within GRAB_PX of the predicted circle takes the place nearest
// to it by angle.
const GRAB_PX = 20;

function placeNear(e) {
  const now = placesNow();
  if (!now) return null;
  const t = (S.snap && S.snap.target) || [0, 0];
  const [x, y] = pointerMetres(e), px = S.view.mPerPx || 1;
  if (Math.abs(Math.hypot(x - t[0], y - t[1]) - now.radius) / px > GRAB_PX) return null;
  const at = Math.atan2(y - t[1], x - t[0]);
  let best = null, bestD = Infinity;
  now.angles.forEach((a, i) => {
    const d = Math.abs(Math.atan2(Math.sin(a - at), Math.cos(a - at)));
    if (d < bestD) { best = i; bestD = d; }
  });
  return best;
}

function dragPlaceTo(e) {
  const t = (S.snap && S.snap.target) || [0, 0];
  const [x, y] = pointerMetres(e);
  S.placeDrag.angles[S.placeDrag.i] = Math.atan2(y - t[1], x - t[0]);
  const seps = separationsOf(S.placeDrag.angles);
  $("seps").value = seps.join(",");
  drawPreview();
}

function setupPanZoom() {
  const pic = $("picture");
  pic.addEventListener("wheel", (e) => {
    e.preventDefault();
    const f = e.deltaY > 0 ? 1.15 : 1 / 1.15;
    const r = pic.getBoundingClientRect(), px = S.view.mPerPx || 1;
    // zoom about the pointer: the point under it stays put
    const mx = S.view.cx + (e.clientX - r.left - r.width / 2) * px;
    const my = S.view.cy - (e.clientY - r.top - r.height / 2) * px;
    S.view.cx = mx + (S.view.cx - mx) * f; S.view.cy = my + (S.view.cy - my) * f;
    S.view.span *= f; S.view.auto = false;
    if (S.snap) drawPicture(S.snap);
  }, { passive: false });
  let drag = null;
  pic.addEventListener("pointerdown", (e) => {
    const i = S.hello && S.hello.mode === "live" ? placeNear(e) : null;
    if (i !== null) {
      S.placeDrag = { ...placesNow(), i };
      pic.setPointerCapture(e.pointerId);
      return;
    }
    drag = { x: e.clientX, y: e.clientY, cx: S.view.cx, cy: S.view.cy };
    pic.setPointerCapture(e.pointerId); pic.classList.add("dragging");
  });
  pic.addEventListener("pointermove", (e) => {
    if (S.placeDrag) { dragPlaceTo(e); return; }
    if (!drag) return;
    const px = S.view.mPerPx || 1;
    S.view.cx = drag.cx - (e.clientX - drag.x) * px;
    S.view.cy = drag.cy + (e.clientY - drag.y) * px;
    S.view.auto = false; applyView();
  });
  const end = () => {
    if (S.placeDrag) { S.placeDrag = null; formationRequest(false); }
    drag = null; pic.classList.remove("dragging"); if (S.snap) drawPicture(S.snap);
  };
  pic.addEventListener("pointerup", end); pic.addEventListener("pointercancel", end);
  $("fit").addEventListener("click", () => { S.view.auto = true; if (S.snap) drawPicture(S.snap); });
  window.addEventListener("resize", () => { if (S.snap) drawPicture(S.snap); });
}

// -- formation ------------------------------------------------------------------------------
function sepHeads(n) {
  const h = [];
  for (let i = 1; i <= n; i++) h.push(`f${i}${i % n + 1}`);
  return h;
}

// The formation and plan tables have a row per UAV (its separation to the next, f12 ...
// fn1, as the paper's f_i) and a column per quantity: they keep their width whatever the
// swarm size, and fit the side column.
function drawFormation(s) {
  const n = s.n || s.uavs.length;
  const tab = $("formation"); tab.replaceChildren();
  if (n < 2) return;
  const p = s.predicted, m = s.measured;
  tab.append(el("tr", {}, el("th", { class: "l", text: "" }), el("th", { text: "predicted" }),
    el("th", { text: "measured" }), el("th", { text: "difference" })));
  const row = (name, pv, mv, dv, text) => el("tr", {}, el("td", { class: "l", text: name }),
    el("td", { class: "pred", text: text(pv) }), el("td", { class: "meas", text: text(mv) }),
    el("td", { class: "diff", text: text(dv) }));
  const num = (v) => fmt(v, 2);
  sepHeads(n).forEach((h, i) => {
    const pv = p ? p.separations_deg[i] : null, mv = m ? m.separations_deg[i] : null;
    tab.append(row(`${h} deg`, pv, mv, p && m ? wrap180(mv - pv) : null, num));
  });
  tab.append(row("R m", p ? p.radius_m : null, m ? m.radius_m : null,
    p && m ? m.radius_m - p.radius_m : null, num));
  tab.append(row("d", p ? p.d : null, m ? m.d : null, null,
    (d) => (d === null || d === undefined ? "-" : `${d}`)));
  $("formation-note").textContent = p ? `predicted: the equilibrium of the gains in force ` +
    `(rho_eq ${fmt(p.rho_eq, 4)}, k ${fmt(p.k, 4)} 1/s)` :
    "predicted: needs PUR_RHO and PUR_K of every UAV and a winding number";
}

function wrap180(x) { return ((x + 540) % 360) - 180; }

function formationRequest(sendIt) {
  const seps = $("seps").value.trim();
  const rtext = $("radius").value.trim();
  let radius = null;
  if (rtext !== "") {
    radius = Number(rtext);
    if (!Number.isFinite(radius)) { showError(`radius ${rtext}: not a number`); return; }
  }
  showError("");
  send({ type: sendIt ? "reshape" : "preview", separations: seps, radius_m: radius });
}

function onPlan(m) {
  const box = $("plan"); box.replaceChildren();
  if (m.error) {
    S.preview = null; drawPreview();
    box.append(el("p", { class: "error", text: `cannot: ${m.error}` }));
    return;
  }
  const p = m.plan; S.preview = p; drawPreview();
  const tab = el("table", { class: "grid" });
  tab.append(el("tr", {}, el("th", { class: "l", text: "UAV" }), el("th", { class: "l", text: "" }),
    el("th", { text: "requested" }), el("th", { text: "predicted" }), el("th", { text: "rho now" }),
    el("th", { text: "rho new" })));
  sepHeads(p.rho_new.length).forEach((h, i) => tab.append(el("tr", {},
    el("td", { class: "l", text: `${i + 1}` }), el("td", { class: "l", text: `${h} deg` }),
    el("td", { text: fmt(p.requested_deg[i], 2) }),
    el("td", { text: fmt(p.predicted.separations_deg[i], 2) }),
    el("td", { text: fmt(p.rho_now[i], 4) }), el("td", { text: fmt(p.rho_new[i], 4) }))));
  tab.append(el("tr", {}, el("td", {}), el("td", { class: "l", text: "R m" }),
    el("td", { text: fmt(p.radius_kept_m, 2) }), el("td", { text: fmt(p.predicted.radius_m, 2) }),
    el("td", {}), el("td", {})));
  box.append(el("p", { class: "note", text: `${m.send ? "sent" : "preview"}: keeps R = ` +
    `${fmt(p.radius_kept_m, 2)} m (${p.radius_source}), k = ${fmt(p.k, 4)}, d = ${p.d}` }), tab);
}

// -- table ------------------------------------------------------------------------------------
const COLUMNS = [
  ["UAV", (u) => `${u.sysid}`], ["mode", (u) => u.mode, "mode"],
  ["east m", (u) => fmt(u.east_m, 1)], ["north m", (u) => fmt(u.north_m, 1)],
  ["alt m", (u) => fmt(u.alt_m, 1)], ["airspeed m/s", (u) => fmt(u.airspeed_mps, 1)],
  ["hdg deg", (u) => fmt(u.heading_deg, 0)], ["target m", (u) => fmt(u.target_m, 1)],
  ["sep deg", (u) => fmt(u.separation_deg, 1)], ["nbr m", (u) => fmt(u.neighbour_m, 1)],
  ["rho", (u) => fmt(u.rho, 3)], ["k", (u) => fmt(u.k, 3)],
  ["loss %", (u) => fmt(u.loss_pct, 1)], ["rssi dBm", (u) => fmt(u.rssi_dbm, 0)],
  ["age s", (u) => fmt(u.age_s, 1)], ["link", (u) => u.links.join("+") || "-"],
];

function drawTable(s) {
  const tab = $("table"); tab.replaceChildren();
  tab.append(el("tr", {}, el("th", {}), ...COLUMNS.map((c) => el("th", { text: c[0] }))));
  const n = s.n || s.uavs.length;
  for (const u of s.uavs) {
    const sw = el("td", { class: "sw" }); sw.style.background = colour(u.sysid, n);
    const cls = u.silent ? "silent" : (u.fallback ? "fallback" : "");
    tab.append(el("tr", { class: cls, "data-uav": u.sysid }, sw,
      ...COLUMNS.map((c) => el("td", { class: c[2] || "", text: c[1](u) }))));
  }
  if (!s.uavs.length) tab.append(el("tr", {}, el("td", { class: "l", colspan: COLUMNS.length + 1,
    text: "no UAV heard yet: waiting for heartbeats" })));
}

// -- time plots -------------------------------------------------------------------------------
function plot(svg, times, lines, n) {
  svg.replaceChildren();
  const W = 600, H = 170, L = 40, B = 16, T = 6, R = 6;
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  svg.setAttribute("preserveAspectRatio", "none");
  let lo = Infinity, hi = -Infinity;
  for (const vals of Object.values(lines)) for (const v of vals) {
    if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  }
  if (!times.length || !Number.isFinite(lo)) return;
  if (hi - lo < 1e-6) { lo -= 1; hi += 1; }
  const pad = 0.05 * (hi - lo); lo -= pad; hi += pad;
  const t0 = times[0], t1 = Math.max(times[times.length - 1], t0 + 1e-6);
  const x = (t) => L + (W - L - R) * (t - t0) / (t1 - t0);
  const y = (v) => T + (H - T - B) * (hi - v) / (hi - lo);
  svg.append(sv("path", { class: "axis", d: `M${L} ${T}V${H - B}H${W - R}` }));
  const label = (xx, yy, text, anchor) => {
    const e = sv("text", { x: xx, y: yy, "text-anchor": anchor }); e.textContent = text; svg.append(e);
  };
  label(L - 3, T + 9, short(hi), "end"); label(L - 3, H - B, short(lo), "end");
  label(L, H - 3, `${t0.toFixed(0)} s`, "start"); label(W - R, H - 3, `${t1.toFixed(0)} s`, "end");
  for (const [id, vals] of Object.entries(lines)) {
    let pts = [];
    const flush = () => {
      if (pts.length > 1) svg.append(sv("polyline", { stroke: id === "load" ? "#555" : colour(+id, n), points: pts.join(" ") }));
      pts = [];
    };
    vals.forEach((v, i) => { if (v === null) flush(); else pts.push(`${x(times[i]).toFixed(1)},${y(v).toFixed(1)}`); });
    flush();
  }
}

function short(v) {
  const a = Math.abs(v);
  return a >= 1e4 ? `${(v / 1e3).toFixed(0)}k` : (a >= 1e3 ? `${(v / 1e3).toFixed(1)}k` : v.toPrecision(3));
}

function drawPlots(s) {
  const se = s.series; if (!se) return;
  const n = s.n || s.uavs.length;
  plot($("plot-radius"), se.t, se.radius_m, n);
  plot($("plot-sep"), se.t, se.separation_deg, n);
  plot($("plot-load"), se.t, { load: se.load }, n);
  $("load-caption").textContent = se.load_label || "radio load";
}

// -- parameters -------------------------------------------------------------------------------
function fillParamUavs(n) {
  S.paramUavCount = n;
  const sel = $("param-uav");
  const keep = sel.value || "all";
  sel.replaceChildren(el("option", { value: "all", text: "all" }));
  for (let i = 1; i <= (n || 0); i++) sel.append(el("option", { value: `${i}`, text: `${i}` }));
  sel.value = [...sel.options].some((o) => o.value === keep) ? keep : "all";
  S.paramUav = sel.value;
  S.paramRows = null;
}

function paramValues(s, name) {
  const uavs = S.paramUav === "all" ? s.uavs : s.uavs.filter((u) => `${u.sysid}` === S.paramUav);
  return uavs.map((u) => (u.params || {})[name]).filter((v) => v !== undefined);
}

function drawParams(s) {
  if (!S.hello) return;
  const tab = $("params");
  const live = S.hello.mode === "live";
  const have = new Set(); for (const u of s.uavs) for (const k of Object.keys(u.params || {})) have.add(k);
  const specs = S.hello.params.filter((p) => have.has(p.name));
  const key = specs.map((p) => p.name).join(",") + S.paramUav + live;
  if (S.paramRows !== key) { // rebuild only when the set of rows changes (inputs keep focus)
    S.paramRows = key; S.paramInputs.clear(); tab.replaceChildren();
    tab.append(el("tr", {}, el("th", { class: "l", text: "name" }), el("th", { text: "value" }),
      el("th", { class: "l", text: "unit" }), el("th", { text: "range" }),
      ...(live ? [el("th", { text: "new value" }), el("th", {})] : []), el("th", { class: "l", text: "meaning" })));
    for (const p of specs) {
      const cells = [el("td", { class: "l", text: p.name }), el("td", { class: "val" }),
        el("td", { class: "l", text: p.unit || "-" }), el("td", { text: `${p.lo} .. ${p.hi}` })];
      if (live) {
        const input = el("input", { type: "text", inputmode: "decimal", "data-param": p.name,
          "aria-label": `new value of ${p.name}` });
        const btn = el("button", { type: "button", "data-set": p.name, text: "set" });
        const go = () => setParam(p.name, input);
        btn.addEventListener("click", go);
        input.addEventListener("keydown", (e) => { if (e.key === "Enter") go(); });
        cells.push(el("td", {}, input), el("td", {}, btn));
      }
      cells.push(el("td", { class: "doc", text: p.doc }));
      const tr = el("tr", { "data-param": p.name }, ...cells);
      S.paramInputs.set(p.name, tr);
      tab.append(tr);
    }
  }
  for (const p of specs) {
    const vals = paramValues(s, p.name);
    const uniq = [...new Set(vals.map((v) => +v.toPrecision(6)))];
    const text = !uniq.length ? "-" : (uniq.length === 1 ? `${uniq[0]}` : `${Math.min(...uniq)} .. ${Math.max(...uniq)} (differ)`);
    S.paramInputs.get(p.name).querySelector("td.val").textContent = text;
  }
}

function setParam(name, input) {
  const v = Number(input.value.trim());
  if (input.value.trim() === "" || !Number.isFinite(v)) {
    input.classList.add("bad"); showError(`${name}: ${JSON.stringify(input.value)} is not a number`);
    return;
  }
  input.classList.remove("bad"); showError("");
  send({ type: "set", uav: S.paramUav === "all" ? "all" : Number(S.paramUav), name, value: v });
}

// -- writes and events ------------------------------------------------------------------------
function drawWrites(s) {
  const ul = $("writes"); ul.replaceChildren();
  for (const w of [...s.writes].reverse().slice(0, 30)) {
    const what = w.state === "confirmed" ? `confirmed (echo ${+w.echo.toPrecision(7)})` :
      (w.state === "pending" ? "pending" : `${w.state}: ${w.reason}`);
    ul.append(el("li", { class: `w-${w.state}`, "data-write": w.id, "data-state": w.state,
      "data-uav": w.uav, "data-name": w.name }, el("span", { class: "t", text: `${fmt(w.t, 1)} s` }),
    `UAV ${w.uav} ${w.name} = ${+w.value.toPrecision(7)} ${w.group === "formation" ? "(formation) " : ""}${what}`));
  }
  if (!s.writes.length) ul.append(el("li", { class: "note", text: S.hello && S.hello.mode === "live" ? "no write yet" : "a recording: gain changes are in the events" }));
}

function drawEvents(s) {
  const ul = $("events"); ul.replaceChildren();
  for (const e of [...s.events].reverse().slice(0, 60)) {
    ul.append(el("li", { class: `ev-${e.kind || "live"}` }, el("span", { class: "t", text: `${fmt(e.t, 1)} s` }),
      `${e.uav ? `UAV ${e.uav}: ` : ""}${e.text}`));
  }
}

// -- recording playback -------------------------------------------------------------------------
function setupRecording(m) {
  const sl = $("slider");
  sl.min = m.t0; sl.max = m.t1; sl.step = "any";
  if (S.rec.want === null && !S.snap) { S.rec.t = m.t0; sl.value = m.t0; S.rec.want = m.t0; }
  const tl = $("timeline"); tl.replaceChildren();
  const span = Math.max(m.t1 - m.t0, 1e-6);
  const colours = { gain: "#1a73e8", mode: "#e37400", refused: "#c5221f", restart: "#a2a",
    supervision: "#a2a", missed: "#c5221f" };
  for (const e of m.timeline) {
    const x = 1000 * (e.t - m.t0) / span;
    const line = sv("line", { class: "tick", x1: x, x2: x, y1: 0, y2: 10, stroke: colours[e.kind] || "#888" });
    const tip = sv("title"); tip.textContent = `${e.t.toFixed(1)} s ${e.uav ? `UAV ${e.uav}: ` : ""}${e.text}`;
    line.append(tip); tl.append(line);
  }
  requestFrame();
}

function requestFrame() {
  if (S.rec.want === null || S.rec.inFlight) return;
  if (send({ type: "frame", t: S.rec.want })) { S.rec.inFlight = true; S.rec.want = null; }
}

function seek(t) {
  const m = S.hello;
  S.rec.t = Math.min(Math.max(t, m.t0), m.t1);
  $("slider").value = S.rec.t;
  S.rec.want = S.rec.t;
  requestFrame();
}

function tick(now) {
  if (S.rec.playing && S.hello) {
    const dt = (now - S.rec.lastTick) / 1000;
    const speed = Number($("speed").value);
    if (S.rec.t >= S.hello.t1) { togglePlay(false); } else { seek(S.rec.t + speed * dt); }
  }
  S.rec.lastTick = now;
  requestAnimationFrame(tick);
}

function togglePlay(on) {
  S.rec.playing = on === undefined ? !S.rec.playing : on;
  if (S.rec.playing && S.hello && S.rec.t >= S.hello.t1) seek(S.hello.t0);
  $("play").textContent = S.rec.playing ? "pause" : "play";
}

// -- start --------------------------------------------------------------------------------------
function start() {
  setupPanZoom();
  $("preview-btn").addEventListener("click", () => formationRequest(false));
  $("send-btn").addEventListener("click", () => formationRequest(true));
  $("reshape").addEventListener("submit", (e) => { e.preventDefault(); formationRequest(false); });
  $("param-uav").addEventListener("change", (e) => { S.paramUav = e.target.value; if (S.snap) drawParams(S.snap); });
  $("fetch").addEventListener("click", () => send({ type: "fetch", uav: S.paramUav === "all" ? "all" : Number(S.paramUav) }));
  $("slider").addEventListener("input", (e) => seek(Number(e.target.value)));
  $("play").addEventListener("click", () => togglePlay());
  requestAnimationFrame((t) => { S.rec.lastTick = t; tick(t); });
  connect();
}

document.addEventListener("DOMContentLoaded", start);
window.addEventListener("load", () => { document.body.dataset.loadedMs = performance.now().toFixed(0); });
