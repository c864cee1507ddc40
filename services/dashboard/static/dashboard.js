// The dashboard page: logs in, follows the server's event stream, draws the map and the obstacle grid, sends the
// operator's commands. Plain JavaScript, no build step, nothing fetched from elsewhere.
"use strict";

const $ = (id) => document.getElementById(id);
const R = 6371008.8;
const live = { sections: {}, cues: [], role: null, map: null, source: null };
const view = { x: 0, y: 0, mPerPx: 0.3, follow: true };
let frame = null; // the map's local projection, from its centre

// -- requests ---------------------------------------------------------------------------------------------------
async function api(path, body) {
  const init = body === undefined ? {} : {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  };
  const response = await fetch(path, { credentials: "same-origin", ...init });
  const text = await response.text();
  let doc = {};
  try { doc = text ? JSON.parse(text) : {}; } catch (e) { doc = { error: text }; }
  return { ok: response.ok, status: response.status, doc };
}

async function start() {
  const me = await api("/api/me");
  if (me.ok) { enter(me.doc.role); } else { showLogin(""); }
}

function showLogin(message) {
  if (live.source) { live.source.close(); live.source = null; }
  $("live").hidden = true; $("logout").hidden = true; $("login").hidden = false;
  $("who").textContent = ""; $("link").textContent = "not logged in";
  $("login-error").textContent = message;
  $("password").focus();
}

$("login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const r = await api("/api/login", { password: $("password").value });
  $("password").value = "";
  if (r.ok) { enter(r.doc.role); } else { $("login-error").textContent = r.doc.error || `login failed (${r.status})`; }
});

$("logout").addEventListener("click", async () => { await api("/api/logout", {}); showLogin("logged out"); });

async function enter(role) {
  live.role = role;
  $("login").hidden = true; $("live").hidden = false; $("logout").hidden = false;
  $("who").textContent = `logged in as ${role}`;
  const operator = role === "operator";
  $("viewer-note").hidden = operator;
  for (const el of document.querySelectorAll(".command, #destination, #verbosity, #route-profile")) { el.disabled = !operator; }
  const profiles = await api("/api/profiles");
  if (profiles.ok) {
    $("route-profile").replaceChildren(...profiles.doc.profiles.map((p) => Object.assign(document.createElement("option"), { value: p, textContent: p, selected: p === "default" })));
  }
  sizeCanvases();
  if (!live.map) {
    const m = await api("/api/map");
    if (m.ok) { setMap(m.doc); } else { $("guidance-text").textContent = m.doc.error || "no map"; }
  }
  connect();
}

function connect() {
  if (live.source) { live.source.close(); }
  const source = new EventSource("/api/events");
  live.source = source;
  source.onopen = () => { $("link").textContent = "live"; };
  source.onmessage = (ev) => update(JSON.parse(ev.data));
  source.addEventListener("expired", () => showLogin("the session expired: log in again"));
  source.onerror = async () => {
    $("link").textContent = "reconnecting…";
    const me = await api("/api/me");
    if (me.status === 401) { showLogin("the session expired: log in again"); }
  };
}

// -- commands -----------------------------------------------------------------------------------------------------
async function command(body) {
  $("command-error").textContent = "";
  const r = await api("/api/command", body);
  if (!r.ok) { $("command-error").textContent = r.doc.error || `refused (${r.status})`; }
  return r;
}

for (const button of document.querySelectorAll("button[data-kind]")) {
  button.addEventListener("click", () => command({ kind: button.dataset.kind }));
}
$("verbosity-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  command({ kind: "set_verbosity", verbosity: $("verbosity").value });
});
$("profile-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  if ($("route-profile").value) { command({ kind: "set_route_profile", profile: $("route-profile").value }); }
});
$("destination-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  const name = $("destination").value.trim();
  if (name) { command({ kind: "set_destination", name }); }
});
let searchTimer = null;
$("destination").addEventListener("input", () => {
  clearTimeout(searchTimer);
  searchTimer = setTimeout(async () => {
    const q = $("destination").value.trim();
    if (q.length < 2) { return; }
    const r = await api(`/api/places?q=${encodeURIComponent(q)}`);
    if (!r.ok) { return; }
    $("places").replaceChildren(...r.doc.names.map((n) => Object.assign(document.createElement("option"), { value: n })));
  }, 200);
});

// -- state --------------------------------------------------------------------------------------------------------
function update(changes) {
  for (const [name, value] of Object.entries(changes)) {
    if (name === "cues") { addCues(value); } else { live.sections[name] = value; }
  }
  const s = live.sections;
  if (view.follow && (s.pose || s.truth)) {
    const p = s.pose && s.pose.lat ? s.pose : s.truth;
    [view.x, view.y] = toXY(p.lat, p.lon);
  }
  drawMap();
  if ("pose" in changes || "truth" in changes) { poseText(); }
  if ("guidance" in changes || "route" in changes) { guidanceText(); }
  if ("grid" in changes || "depth_obstacles" in changes || "tracks" in changes) { drawPolar(); }
  if ("services" in changes) { servicesTable(); }
  if ("commands" in changes) { commandsList(); }
  if ("events" in changes) { eventsList(); }
  if ("preview" in changes) { preview(); }
}

const time = (ns) => (ns ? new Date(ns / 1e6).toLocaleTimeString([], { hour12: false }) : "");
const li = (text, cls) => Object.assign(document.createElement("li"), { textContent: text, className: cls || "" });

function addCues(cues) {
  const list = $("cues");
  for (const c of cues) {
    const what = c.text ? `"${c.text}"` : `${c.kind}${c.kind === "beep" || c.kind === "tone" ? ` ${c.azimuth_deg >= 0 ? "+" : ""}${c.azimuth_deg}°, ${c.distance_m} m` : ""}`;
    const item = li(`${time(c.wall_ns)} ${c.kind === "silence" ? "cut" : c.kind} ${c.priority}: ${what} — ${c.reason}`, c.kind === "silence" ? "silence" : c.priority);
    item.dataset.n = c.n;
    list.prepend(item);
  }
  while (list.children.length > 200) { list.lastChild.remove(); }
}

function poseText() {
  const p = live.sections.pose, t = live.sections.truth;
  const parts = [];
  if (p) { parts.push(`pose ${p.lat.toFixed(6)}, ${p.lon.toFixed(6)} ±${p.accuracy_m} m, heading ${p.heading_deg}° ±${p.heading_accuracy_deg}°${p.valid ? "" : " (not valid)"}`); }
  if (t) { parts.push(`true ${t.lat.toFixed(6)}, ${t.lon.toFixed(6)} heading ${t.heading_deg}° on ${t.surface}, ${t.walked_m} m walked`); }
  $("pose-text").textContent = parts.join("; ") || "no pose yet";
}

function guidanceText() {
  const g = live.sections.guidance, r = live.sections.route;
  let text = r ? (r.found ? `route ${r.id} (${r.profile || "default"}): ${r.length_m} m` : `no route: ${r.error}`) : "no route yet";
  if (g && r && g.route_id === r.id) {
    text += g.arrived ? ", arrived" : `, ${g.remaining_m} m left, next: ${g.next || "continue"} in ${g.to_waypoint_m} m${g.on_route ? "" : " (off route)"}`;
  }
  $("guidance-text").textContent = text;
}

function servicesTable() {
  const rows = (live.sections.services || []).map((s) => {
    const tr = document.createElement("tr");
    tr.className = s.alive ? "" : "dead";
    const inputs = (s.inputs || []).filter((i) => i.rate_hz > 0 || i.age_s >= 0)
      .map((i) => `${i.topic} ${i.rate_hz}/${i.nominal_hz} ${i.age_s >= 0 ? i.age_s + " s" : "none"}${i.fresh ? "" : " stale"}`).join("; ");
    const errors = Object.entries(s.errors || {}).map(([k, v]) => `${k} ${v}`).join(", ");
    const cells = [s.name, s.alive ? "yes" : "no", `${s.state || "?"}${s.detail ? ": " + s.detail : ""}`, inputs, errors, s.cpu_percent === undefined ? "" : `${s.cpu_percent}%`];
    cells.forEach((text, k) => {
      const td = document.createElement(k === 0 ? "th" : "td");
      if (k === 0) { td.scope = "row"; }
      if (k === 2) { td.className = s.state || ""; }
      td.textContent = text;
      tr.append(td);
    });
    return tr;
  });
  $("services").replaceChildren(...rows);
  const audio = (live.sections.services || []).find((s) => s.name === "audio");
  const e = (audio && audio.errors) || {};
  $("audio-drops").textContent = audio ? `audio dropped ${e.cue_dropped_stale || 0} stale cues, ${e.cue_overflowed || 0} overflowed` : "";
}

function commandsList() {
  $("commands").replaceChildren(...(live.sections.commands || []).map((c) =>
    li(`${time(c.wall_ns)} ${c.kind}${c.argument ? " " + c.argument : ""}: ${c.status}${c.answer ? " — " + c.answer : ""}`, c.status.replace(" ", "-"))));
}

function eventsList() {
  $("events").replaceChildren(...(live.sections.events || []).slice().reverse().map((e) => li(`${time(e.wall_ns)} ${e.kind} ${e.detail}`)));
}

function preview() {
  const img = $("preview");
  img.src = `/api/preview?seq=${live.sections.preview.seq}`;
  img.hidden = false; $("preview-none").hidden = true;
}

// -- the map ------------------------------------------------------------------------------------------------------
function setMap(doc) {
  live.map = doc;
  const [lat0, lon0] = doc.centre;
  const k = (Math.PI / 180) * R;
  frame = { lat0, lon0, kx: k * Math.cos((lat0 * Math.PI) / 180), ky: k };
  live.lines = doc.lines.map((line) => {
    const pts = [];
    for (let i = 1; i < line.length; i += 2) { pts.push(toXY(line[i], line[i + 1])); }
    return { mark: line[0], pts };
  });
  drawMap();
}

function toXY(lat, lon) {
  if (!frame) { return [0, 0]; }
  return [(lon - frame.lon0) * frame.kx, (lat - frame.lat0) * frame.ky];
}

function toLatLon(x, y) { return [frame.lat0 + y / frame.ky, frame.lon0 + x / frame.kx]; }

function sizeCanvases() {
  for (const c of [$("map"), $("polar")]) {
    const r = c.getBoundingClientRect(), d = window.devicePixelRatio || 1;
    c.width = Math.max(1, Math.round(r.width * d)); c.height = Math.max(1, Math.round(r.height * d));
  }
}

function screenOf(x, y) {
  const c = $("map"), d = window.devicePixelRatio || 1;
  return [c.width / 2 + ((x - view.x) / view.mPerPx) * d, c.height / 2 - ((y - view.y) / view.mPerPx) * d];
}

function drawMap() {
  const c = $("map"), g = c.getContext("2d"), d = window.devicePixelRatio || 1;
  g.clearRect(0, 0, c.width, c.height);
  if (!live.lines) { return; }
  g.lineCap = "round"; g.lineJoin = "round";
  for (const style of [["", "#9a9a9a", 2], ["s", "#7b4fa0", 3], ["c", "#e0a000", 3]]) {
    g.strokeStyle = style[1]; g.lineWidth = style[2] * d;
    g.beginPath();
    for (const line of live.lines) {
      if (line.mark !== style[0]) { continue; }
      line.pts.forEach(([x, y], i) => { const [sx, sy] = screenOf(x, y); i ? g.lineTo(sx, sy) : g.moveTo(sx, sy); });
    }
    g.stroke();
  }
  const s = live.sections;
  if (s.route && s.route.found && s.route.points.length) {
    g.strokeStyle = "#1565c0"; g.lineWidth = 5 * d; g.globalAlpha = 0.75;
    g.beginPath();
    s.route.points.forEach(([lat, lon], i) => { const [sx, sy] = screenOf(...toXY(lat, lon)); i ? g.lineTo(sx, sy) : g.moveTo(sx, sy); });
    g.stroke(); g.globalAlpha = 1;
    const [dx, dy] = screenOf(...toXY(...s.route.points[s.route.points.length - 1]));
    g.fillStyle = "#1565c0"; g.fillRect(dx - 6 * d, dy - 6 * d, 12 * d, 12 * d);
  }
  if (s.truth) { marker(g, s.truth, "#2e7d32", 0, false); }
  if (s.pose && s.pose.lat) { marker(g, s.pose, "#d32f2f", s.pose.accuracy_m, true); }
}

function marker(g, p, colour, accuracy_m, filled) {
  const d = window.devicePixelRatio || 1;
  const [sx, sy] = screenOf(...toXY(p.lat, p.lon));
  if (accuracy_m > 0) {
    g.fillStyle = "rgba(211, 47, 47, 0.15)"; g.strokeStyle = "rgba(211, 47, 47, 0.6)"; g.lineWidth = d;
    g.beginPath(); g.arc(sx, sy, (accuracy_m / view.mPerPx) * d, 0, 2 * Math.PI); g.fill(); g.stroke();
  }
  g.strokeStyle = colour; g.fillStyle = colour; g.lineWidth = 2.5 * d;
  g.beginPath(); g.arc(sx, sy, 6 * d, 0, 2 * Math.PI); filled ? g.fill() : g.stroke();
  const a = (p.heading_deg * Math.PI) / 180;
  g.beginPath(); g.moveTo(sx, sy); g.lineTo(sx + Math.sin(a) * 22 * d, sy - Math.cos(a) * 22 * d); g.stroke();
}

const map = $("map");
let drag = null;
map.addEventListener("pointerdown", (ev) => { drag = { x: ev.clientX, y: ev.clientY, vx: view.x, vy: view.y, moved: false }; map.setPointerCapture(ev.pointerId); });
map.addEventListener("pointermove", (ev) => {
  if (!drag) { return; }
  const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
  if (Math.hypot(dx, dy) > 5) { drag.moved = true; view.follow = false; $("follow").checked = false; }
  if (drag.moved) { view.x = drag.vx - dx * view.mPerPx; view.y = drag.vy + dy * view.mPerPx; drawMap(); }
});
map.addEventListener("pointerup", (ev) => {
  const clicked = drag && !drag.moved;
  drag = null;
  if (!clicked || !frame || live.role !== "operator") { return; }
  const r = map.getBoundingClientRect();
  const x = view.x + (ev.clientX - r.left - r.width / 2) * view.mPerPx;
  const y = view.y - (ev.clientY - r.top - r.height / 2) * view.mPerPx;
  const [lat, lon] = toLatLon(x, y);
  command({ kind: "set_destination", lat: +lat.toFixed(7), lon: +lon.toFixed(7) });
});
map.addEventListener("wheel", (ev) => { ev.preventDefault(); zoom(ev.deltaY > 0 ? 1.25 : 0.8); }, { passive: false });
map.addEventListener("keydown", (ev) => {
  const step = 40 * view.mPerPx;
  const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, step], ArrowDown: [0, -step] };
  if (ev.key in moves) {
    ev.preventDefault();
    view.follow = false; $("follow").checked = false;
    view.x += moves[ev.key][0]; view.y += moves[ev.key][1]; drawMap();
  } else if (ev.key === "+" || ev.key === "-") {
    zoom(ev.key === "+" ? 0.8 : 1.25);
  }
});
$("zoom-in").addEventListener("click", () => zoom(0.8));
$("zoom-out").addEventListener("click", () => zoom(1.25));
$("follow").addEventListener("change", () => { view.follow = $("follow").checked; });
window.addEventListener("resize", () => { sizeCanvases(); drawMap(); drawPolar(); });

function zoom(factor) { view.mPerPx = Math.min(20, Math.max(0.05, view.mPerPx * factor)); drawMap(); }

// -- the polar grid: forward up, the walker at the bottom centre ---------------------------------------------------
function drawPolar() {
  const c = $("polar"), g = c.getContext("2d"), d = window.devicePixelRatio || 1;
  g.clearRect(0, 0, c.width, c.height);
  const s = live.sections, grid = s.grid;
  const bins = (grid && grid.bins) || [];
  const maxR = Math.max(5, ...bins.map((b) => b[3]));
  const cx = c.width / 2, cy = c.height - 10 * d, scale = (c.height - 20 * d) / maxR;
  const at = (bearing, range) => { const a = (bearing * Math.PI) / 180; return [cx + Math.sin(a) * range * scale, cy - Math.cos(a) * range * scale]; };
  for (const [az0, az1, r0, r1, occupied] of bins) {
    const a0 = ((az0 - 90) * Math.PI) / 180, a1 = ((az1 - 90) * Math.PI) / 180;
    g.beginPath(); g.arc(cx, cy, r1 * scale, a0, a1); g.arc(cx, cy, r0 * scale, a1, a0, true); g.closePath();
    g.fillStyle = occupied ? "rgba(211, 47, 47, 0.45)" : "rgba(120, 144, 156, 0.12)"; g.fill();
    g.strokeStyle = "#90a4ae"; g.lineWidth = d; g.stroke();
  }
  g.fillStyle = "#333"; g.font = `${11 * d}px system-ui`;
  g.fillText(grid ? `${grid.layout}${grid.valid ? "" : " (not valid)"}` : "no depth grid yet", 4 * d, 14 * d);
  const items = [];
  for (const o of s.depth_obstacles || []) {
    const [x, y] = at(o.bearing_deg, o.range_m);
    const head = o.band === "head", drop = o.band === "negative";
    g.fillStyle = head ? "#ef6c00" : drop ? "#0277bd" : "#555";
    if (drop) { g.fillRect(x - 5 * d, y - 5 * d, 10 * d, 10 * d); } else if (head) { g.beginPath(); g.moveTo(x, y - 7 * d); g.lineTo(x - 6 * d, y + 5 * d); g.lineTo(x + 6 * d, y + 5 * d); g.fill(); }
    if (head || drop) { items.push(`${head ? "head-level" : "drop-off"} ${o.class} ${o.range_m} m ${o.bearing_deg}°`); }
  }
  for (const o of s.tracks || []) {
    const [x, y] = at(o.bearing_deg, o.range_m);
    g.strokeStyle = o.urgent ? "#b00020" : "#6a1b9a"; g.lineWidth = 2 * d;
    g.beginPath(); g.arc(x, y, 6 * d, 0, 2 * Math.PI); g.stroke();
    g.fillStyle = "#333"; g.fillText(o.label || o.class, x + 8 * d, y + 4 * d);
    items.push(`track ${o.id} ${o.label || o.class} ${o.range_m} m ${o.bearing_deg}°${o.moving ? " moving" : ""}${o.urgent ? " URGENT" : ""}`);
  }
  g.fillStyle = "#1d3557"; g.beginPath(); g.arc(cx, cy, 5 * d, 0, 2 * Math.PI); g.fill();
  $("objects").replaceChildren(...items.slice(0, 12).map((t) => li(t)));
}

// For tests and scripts: where on the page a position is drawn (client pixels).
window.wayfinder = {
  live,
  clientPoint(lat, lon) {
    const r = map.getBoundingClientRect(), d = window.devicePixelRatio || 1;
    const [sx, sy] = screenOf(...toXY(lat, lon));
    return [r.left + sx / d, r.top + sy / d];
  },
};

start();
