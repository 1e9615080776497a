// safeflight's page: chat with the drone, watch it fly, replay a flight log.
// Plain JavaScript, no dependencies, nothing fetched from elsewhere. Every text
// that comes from a user, an LLM or the server goes into the page as text
// (textContent), never as HTML.

const $ = (id) => document.getElementById(id);
const state = {
  token: localStorage.getItem("safeflight.token") || "",
  world: null,          // GET /api/v1/world, or a replay log's header
  cells: new Map(),     // static map cells, "x,y" -> [x, y]
  live: null,           // the latest telemetry
  speeds: [],           // [t, speed] for the plot
  trail: [],            // the UAV's recent positions
  mission: null,        // {id, step, steps_total, skill, status}
  tab: "live",
  replay: null,         // {header, frames, index, playing}
  draws: 0,
};

// ------------------------------------------------------------------ API

async function api(path, options = {}) {
  const headers = { "Content-Type": "application/json", ...(options.headers || {}) };
  if (state.token) headers.Authorization = `Bearer ${state.token}`;
  const res = await fetch(path, { ...options, headers });
  if (res.status === 401) askToken();
  let body = null;
  try { body = await res.json(); } catch { body = null; }
  return { status: res.status, body };
}

function askToken() {
  $("token-form").hidden = false;
  $("token").focus();
}

$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  state.token = $("token").value.trim();
  localStorage.setItem("safeflight.token", state.token);
  $("token-form").hidden = true;
  start();
});

// ------------------------------------------------------------------ chat log

function fmtTime(t) {
  return typeof t === "number" ? `${t.toFixed(1)} s` : "";
}

function say(kind, text, t) {
  if (!text) return;
  const li = document.createElement("li");
  li.className = kind.split(" ").map((k) => `ev-${k}`).join(" ");
  const stamp = document.createElement("span");
  stamp.className = "t";
  stamp.textContent = fmtTime(t);
  li.append(stamp);
  if (kind.includes("voice")) {
    const heard = document.createElement("span");
    heard.className = "t";
    heard.textContent = "heard:";
    li.append(heard);
  }
  li.append(document.createTextNode(text));
  const log = $("log");
  const atBottom = log.scrollHeight - log.scrollTop - log.clientHeight < 40;
  log.append(li);
  while (log.children.length > 400) log.firstChild.remove();
  if (atBottom) log.scrollTop = log.scrollHeight;
}

// A voice request heard unsurely waits for a yes or no: two buttons that say it.
function askButtons(e) {
  const li = $("log").lastElementChild;
  if (!li) return;
  const box = document.createElement("span");
  box.className = "confirm";
  box.dataset.id = e.id;
  for (const answer of ["yes", "no"]) {
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = answer === "yes" ? "Yes" : "No";
    b.addEventListener("click", async () => {
      box.querySelectorAll("button").forEach((x) => { x.disabled = true; });
      try {
        await api("/api/v1/chat", { method: "POST", body: JSON.stringify({ text: answer }) });
      } catch {
        say("error", "The server cannot be reached.");
      }
    });
    box.append(b);
  }
  li.append(box);
}

function closeButtons(id) {
  document.querySelectorAll(`.confirm[data-id="${CSS.escape(id ?? "")}"] button`)
    .forEach((b) => { b.disabled = true; });
}

function onEvent(e) {
  switch (e.type) {
    case "user_message": say(e.source === "voice" ? "user voice" : "user", e.text, e.t_s); break;
    case "reply":
      if (!e.confirmation) say(e.error ? "reply error" : "reply", e.message, e.t_s);
      break;
    case "confirmation_requested": say("confirm", e.message, e.t_s); askButtons(e); break;
    case "confirmation_answered":
    case "confirmation_expired": closeButtons(e.id); say(e.type, e.message, e.t_s); break;
    case "mission_created": break;
    default: say(e.type, e.message, e.t_s);
  }
  if (e.type === "mission_started") setMission({ id: e.mission_id, status: "running", step: 0,
                                                  steps_total: e.data?.steps });
  if (e.type === "step_started" && state.mission && e.mission_id === state.mission.id)
    setMission({ ...state.mission, step: e.step, skill: e.skill });
  if (e.type === "mission_finished") setMission({ id: e.mission_id, status: e.data?.status });
}

function setMission(m) {
  state.mission = m;
  const running = m && m.status === "running";
  let text = "No mission";
  if (m && running) {
    text = `Mission ${m.id}: step ${(m.step ?? 0) + 1}` +
           (m.steps_total ? ` of ${m.steps_total}` : "") + (m.skill ? ` (${m.skill})` : "");
  } else if (m) {
    text = `Mission ${m.id} ${m.status}`;
  }
  $("mission-text").textContent = text;
  $("mission-text").dataset.status = m ? m.status : "none";
  $("cancel").disabled = !running;
}

$("say").addEventListener("submit", async (e) => {
  e.preventDefault();
  const text = $("text").value.trim();
  if (!text) return;
  $("text").value = "";
  try {
    const { status, body } = await api("/api/v1/chat", { method: "POST", body: JSON.stringify({ text }) });
    // The reply itself arrives on the event stream; only failures the stream
    // does not carry are said here.
    if (status >= 400 && status !== 409 && status !== 422 && status !== 503 && body?.error)
      say("error", body.error.message);
    if (status === 0 || body === null) say("error", `The server answered ${status}.`);
  } catch (err) {
    say("error", "The server cannot be reached.");
  } finally {
    $("text").focus();
  }
});

$("cancel").addEventListener("click", async () => {
  if (!state.mission) return;
  await api(`/api/v1/missions/${encodeURIComponent(state.mission.id)}/cancel`, { method: "POST" });
});

$("estop").addEventListener("click", async () => {
  // Said at once, whatever the network does next.
  $("estop").disabled = true;
  try {
    const { status } = await api("/api/v1/estop", { method: "POST" });
    if (status !== 200) say("error", `Emergency stop: the server answered ${status}.`);
  } catch {
    say("error", "Emergency stop: the server cannot be reached!");
  } finally {
    $("estop").disabled = false;
  }
});

// ------------------------------------------------------------------ live data

let source = null;

function connect() {
  if (source) source.close();
  const q = new URLSearchParams({ last_event_id: "0" });
  if (state.token) q.set("access_token", state.token);
  source = new EventSource(`/api/v1/events?${q}`);
  source.onopen = () => { $("conn").className = "dot on"; };
  source.onerror = () => { $("conn").className = "dot off"; };
  source.onmessage = (m) => {
    try { onEvent(JSON.parse(m.data)); } catch { /* a malformed event is skipped */ }
  };
  source.addEventListener("telemetry", (m) => {
    try { onTelemetry(JSON.parse(m.data)); } catch { /* skipped */ }
  });
}

function onTelemetry(t) {
  state.live = t;
  const p = t.position_m;
  const last = state.trail[state.trail.length - 1];
  if (!last || Math.hypot(p.x - last[0], p.y - last[1]) > 0.05) state.trail.push([p.x, p.y]);
  if (state.trail.length > 600) state.trail.shift();
  const v = t.velocity_mps;
  state.speeds.push([t.t_s, Math.hypot(v.x, v.y, v.z)]);
  while (state.speeds.length && state.speeds[0][0] < t.t_s - 60) state.speeds.shift();
  if (t.mission && (!state.mission || state.mission.id !== t.mission.id || state.mission.step !== t.mission.step))
    setMission(t.mission);
  if (!t.mission && state.mission?.status === "running") setMission({ ...state.mission, status: "ended" });
  if (state.tab === "live") render(liveScene());
}

/// The battery and the failsafes raised (docs/safety.md), from /state every 2 s.
async function pollState() {
  const { status, body } = await api("/api/v1/state").catch(() => ({}));
  if (status === 200 && body) {
    const b = body.battery;
    $("battery").textContent = b ? `${b.percent.toFixed(0)} %` : "–";
    const raised = (body.failsafes || []).map((f) => `${f.failsafe.replace(/_/g, " ")} (${f.action.replace(/_/g, " ")})`);
    if (body.maneuver) raised.push(body.maneuver === "return_home" ? "returning home" : "landing");
    $("failsafes").textContent = raised.length ? raised.join(", ") : "none";
    $("failsafes").classList.toggle("alert", raised.length > 0);
  }
  setTimeout(pollState, 2000);
}

async function pollMap() {
  if (state.tab === "live") {
    const { status, body } = await api("/api/v1/map").catch(() => ({}));
    if (status === 200 && body) mergeCells(body);
  }
  setTimeout(pollMap, 1000);
}

/// Cells inside the map's window replace what was there; the rest is kept (the
/// local map only covers a window around the vehicle).
function mergeCells(m) {
  const [x0, y0] = m.window.min, [x1, y1] = m.window.max;
  for (const [k, c] of state.cells)
    if (c[0] >= x0 && c[0] <= x1 && c[1] >= y0 && c[1] <= y1) state.cells.delete(k);
  for (const c of m.cells) state.cells.set(`${c[0]},${c[1]}`, c);
  state.cellSize = m.resolution_m;
}

function liveScene() {
  const t = state.live;
  return {
    t: t?.t_s,
    uav: t ? { p: [t.position_m.x, t.position_m.y, t.position_m.z], yaw: (t.yaw_deg * Math.PI) / 180,
               v: [t.velocity_mps.x, t.velocity_mps.y, t.velocity_mps.z] } : null,
    tracks: (t?.tracks || []).map((k) => ({ p: [k.position_m.x, k.position_m.y], v: [k.velocity_mps.x, k.velocity_mps.y],
                                            width: k.width_m, id: k.id })),
    people: (state.worldPeople || []),
    trajectory: t?.plan?.trajectory, search: t?.plan?.search,
    predictions: t?.predictions || [],
    goal: t?.goal_m ? [t.goal_m.x, t.goal_m.y] : null,
    route: t?.route, unseen: t?.unseen, wayOut: t?.way_out,
    clearance: t?.sim?.clearance_to_people_m, minClearance: t?.sim?.min_clearance_to_people_m,
    pilot: t?.autopilot,
  };
}

async function pollPeople() {
  // The simulator's people (ground truth), drawn faintly for comparison.
  if (state.tab === "live") {
    const { status, body } = await api("/api/v1/world").catch(() => ({}));
    if (status === 200 && body) state.worldPeople = body.simulated_people.people.map((q) => ({ p: [q.position_m.x, q.position_m.y] }));
  }
  setTimeout(pollPeople, 500);
}

// ------------------------------------------------------------------ drawing

/// A uniform cubic B-spline sampled: segment i from control points i..i+3.
function sampleCurve(c, perSegment = 8) {
  if (!c || !c.control_points || c.control_points.length < 4) return [];
  const q = c.control_points, out = [];
  for (let i = 0; i + 3 < q.length; i++) {
    for (let k = 0; k <= perSegment; k++) {
      if (k === perSegment && i + 4 < q.length) continue;
      const u = k / perSegment, u2 = u * u, u3 = u2 * u;
      const b = [(1 - u) ** 3 / 6, (3 * u3 - 6 * u2 + 4) / 6, (-3 * u3 + 3 * u2 + 3 * u + 1) / 6, u3 / 6];
      out.push([0, 1].map((d) => b[0] * q[i][d] + b[1] * q[i + 1][d] + b[2] * q[i + 2][d] + b[3] * q[i + 3][d]));
    }
  }
  return out;
}

function render(scene) {
  const canvas = $("map"), box = $("map-box");
  const dpr = window.devicePixelRatio || 1;
  const w = box.clientWidth, h = box.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  const world = state.world;
  if (!world || w < 10 || h < 10) return;

  // World x to the right, y up; the geofence fills the canvas.
  const fence = world.geofence;
  const minX = fence.min[0] - 0.5, maxX = fence.max[0] + 0.5;
  const minY = fence.min[1] - 0.5, maxY = fence.max[1] + 0.5;
  const s = Math.min(w / (maxX - minX), h / (maxY - minY));
  const ox = (w - s * (maxX - minX)) / 2, oy = (h - s * (maxY - minY)) / 2;
  const X = (x) => ox + (x - minX) * s;
  const Y = (y) => h - oy - (y - minY) * s;

  g.fillStyle = "#fafbfc";
  g.fillRect(X(fence.min[0]), Y(fence.max[1]), (fence.max[0] - fence.min[0]) * s, (fence.max[1] - fence.min[1]) * s);
  g.setLineDash([5, 4]);
  g.strokeStyle = "#c3c8d2";
  g.strokeRect(X(fence.min[0]), Y(fence.max[1]), (fence.max[0] - fence.min[0]) * s, (fence.max[1] - fence.min[1]) * s);
  g.setLineDash([]);

  // Scale bar: 1 m.
  g.fillStyle = "#6b7385";
  g.font = "11px system-ui, sans-serif";
  g.fillRect(10, h - 14, s, 2);
  g.fillText("1 m", 12 + s, h - 10);

  // Static geometry.
  g.fillStyle = "#c9ced8";
  for (const o of world.obstacles || []) {
    const b = o.box;
    g.fillRect(X(b.min[0]), Y(b.max[1]), (b.max[0] - b.min[0]) * s, (b.max[1] - b.min[1]) * s);
  }
  // The drone's static map.
  const cs = (state.cellSize || 0.1) * s;
  g.fillStyle = "#454b57";
  for (const c of scene.cells || state.cells.values()) g.fillRect(X(c[0]) - cs / 2, Y(c[1]) - cs / 2, cs, cs);

  // Where a person the camera has not ruled out could be (faint orange), when
  // the telemetry or the log has them; the route around what the local planner cannot see past
  // (purple, dashed).
  g.fillStyle = "rgba(240,140,0,0.18)";
  const us = 0.2 * s;
  for (const c of scene.unseen || []) g.fillRect(X(c[0]) - us / 2, Y(c[1]) - us / 2, us, us);
  if (scene.route && scene.route.length > 1) {
    g.setLineDash([3, 5]);
    polyline(g, scene.route, X, Y, "#7b4bc4", 2);
    g.setLineDash([]);
  }

  // Landmarks, their labels moved down where they would overlap.
  const placed = [];
  for (const l of world.landmarks || []) {
    const x = X(l.position_m.x), y = Y(l.position_m.y);
    g.fillStyle = "#7b4bc4";
    g.beginPath(); g.moveTo(x, y - 5); g.lineTo(x + 5, y); g.lineTo(x, y + 5); g.lineTo(x - 5, y); g.fill();
    const label = l.name.replaceAll("_", " ");
    const tw = g.measureText(label).width;
    let lx = x + 7 + tw <= w - 2 ? x + 7 : x - 7 - tw, ly = y - 6;
    while (placed.some((r) => lx < r.x + r.w && lx + tw > r.x && ly - 10 < r.y && ly > r.y - 10)) ly += 12;
    placed.push({ x: lx, y: ly, w: tw });
    g.fillText(label, lx, ly);
  }

  // People as the simulator has them.
  g.strokeStyle = "#b9bec9"; g.lineWidth = 1.5;
  for (const q of scene.people || []) {
    g.beginPath(); g.arc(X(q.p[0]), Y(q.p[1]), 0.25 * s, 0, 2 * Math.PI); g.stroke();
  }

  // Predicted paths (green): each segment's footprint, and the line through them.
  for (const pr of scene.predictions || []) {
    const centres = [];
    g.fillStyle = "rgba(37,162,68,0.10)"; g.strokeStyle = "rgba(37,162,68,0.45)"; g.lineWidth = 1;
    for (const hull of pr.hulls) {
      const fp = hull.footprint;
      if (!fp.length) continue;
      g.beginPath();
      fp.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))));
      g.closePath(); g.fill(); g.stroke();
      centres.push([fp.reduce((a, p) => a + p[0], 0) / fp.length, fp.reduce((a, p) => a + p[1], 0) / fp.length]);
    }
    polyline(g, centres, X, Y, "#25a244", 2.5);
  }

  // Tracked people (blue boxes, as in the paper's Fig. 4) with their velocity.
  for (const k of scene.tracks || []) {
    const half = ((k.width || 0.5) / 2) * s, x = X(k.p[0]), y = Y(k.p[1]);
    g.strokeStyle = "#2f7bff"; g.lineWidth = 2;
    g.strokeRect(x - half, y - half, 2 * half, 2 * half);
    arrow(g, x, y, x + k.v[0] * s, y - k.v[1] * s, "#2f7bff");
  }

  // The plan: the search's curve (blue, dashed) and the optimized one (red).
  g.setLineDash([6, 4]);
  polyline(g, sampleCurve(scene.search), X, Y, "#2f7bff", 2);
  g.setLineDash([]);
  polyline(g, sampleCurve(scene.trajectory), X, Y, "#e0262e", 2.5);

  // The committed way out (dark orange): a short stretch along the plan, then
  // braking in a straight line to the bar where the vehicle would stop.
  const wo = scene.wayOut || [];
  if (wo.length > 1) {
    polyline(g, wo, X, Y, "#c85a00", 4);
    const [a, b] = [wo[wo.length - 2], wo[wo.length - 1]];
    let dx = b[0] - a[0], dy = b[1] - a[1];
    for (let k = wo.length - 2; k > 0 && Math.hypot(dx, dy) < 1e-3; k--) { dx = b[0] - wo[k - 1][0]; dy = b[1] - wo[k - 1][1]; }
    const n = Math.hypot(dx, dy);
    if (n > 1e-6) {
      const px = (-dy / n) * 7, py = (dx / n) * 7, x = X(b[0]), y = Y(b[1]);
      g.strokeStyle = "#c85a00"; g.lineWidth = 3;
      g.beginPath(); g.moveTo(x + px, y - py); g.lineTo(x - px, y + py); g.stroke();
    }
  }

  // The goal.
  if (scene.goal) {
    const x = X(scene.goal[0]), y = Y(scene.goal[1]);
    g.strokeStyle = "#e0262e"; g.lineWidth = 2;
    g.beginPath(); g.moveTo(x - 6, y - 6); g.lineTo(x + 6, y + 6); g.moveTo(x + 6, y - 6); g.lineTo(x - 6, y + 6); g.stroke();
  }

  // What the camera sees: its horizontal field of view out to its range.
  if (scene.uav && world.camera) {
    const half = (world.camera.hfov_deg * Math.PI) / 360, r = world.camera.max_range_m * s;
    const x = X(scene.uav.p[0]), y = Y(scene.uav.p[1]), a = -scene.uav.yaw;
    g.save();
    g.beginPath();
    g.rect(X(fence.min[0]), Y(fence.max[1]), (fence.max[0] - fence.min[0]) * s, (fence.max[1] - fence.min[1]) * s);
    g.clip();
    g.fillStyle = "rgba(255,196,0,0.07)"; g.strokeStyle = "rgba(200,150,0,0.35)"; g.lineWidth = 1;
    g.beginPath(); g.moveTo(x, y); g.arc(x, y, r, a - half, a + half); g.closePath(); g.fill(); g.stroke();
    g.restore();
  }

  // The UAV: where it has been, where it is, which way it looks.
  polyline(g, scene.trail || state.trail, X, Y, "rgba(11,42,102,0.25)", 2);
  if (scene.uav) {
    const x = X(scene.uav.p[0]), y = Y(scene.uav.p[1]), a = scene.uav.yaw, r = Math.max(8, 0.3 * s);
    g.fillStyle = "#0b2a66";
    g.beginPath();
    g.moveTo(x + r * Math.cos(a), y - r * Math.sin(a));
    g.lineTo(x + 0.6 * r * Math.cos(a + 2.5), y - 0.6 * r * Math.sin(a + 2.5));
    g.lineTo(x + 0.6 * r * Math.cos(a - 2.5), y - 0.6 * r * Math.sin(a - 2.5));
    g.closePath(); g.fill();
    canvas.dataset.uavX = scene.uav.p[0].toFixed(3);
    canvas.dataset.uavY = scene.uav.p[1].toFixed(3);
  }
  canvas.dataset.draws = String(++state.draws);
  canvas.dataset.tracks = String((scene.tracks || []).length);
  canvas.dataset.cells = String(state.cells.size);
  canvas.dataset.route = String((scene.route || []).length);
  canvas.dataset.wayOut = String((scene.wayOut || []).length);
  readouts(scene);
}

function polyline(g, pts, X, Y, color, width) {
  if (!pts || pts.length < 2) return;
  g.strokeStyle = color; g.lineWidth = width;
  g.beginPath();
  pts.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))));
  g.stroke();
}

function arrow(g, x0, y0, x1, y1, color) {
  if (Math.hypot(x1 - x0, y1 - y0) < 3) return;
  const a = Math.atan2(y1 - y0, x1 - x0);
  g.strokeStyle = color; g.lineWidth = 1.5;
  g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1);
  g.lineTo(x1 - 6 * Math.cos(a - 0.4), y1 - 6 * Math.sin(a - 0.4));
  g.moveTo(x1, y1); g.lineTo(x1 - 6 * Math.cos(a + 0.4), y1 - 6 * Math.sin(a + 0.4));
  g.stroke();
}

function readouts(scene) {
  const m = (v) => (typeof v === "number" ? `${v.toFixed(2)} m` : "–");
  // The estimate wobbles by a centimetre around the floor; on the ground it is 0.
  $("alt").textContent = scene.uav ? m(Math.max(0, scene.uav.p[2])) : "–";
  $("speed").textContent = scene.uav ? `${Math.hypot(...scene.uav.v).toFixed(2)} m/s` : "–";
  $("clear").textContent = m(scene.clearance);
  $("minclear").textContent = m(scene.minClearance);
  $("pilot").textContent = scene.pilot || "–";
  speedPlot(scene.speeds || state.speeds);
}

/// Speed over the last minute (the paper's Fig. 9).
function speedPlot(points) {
  const canvas = $("speedplot"), dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (!w || !h) return;
  if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr); }
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  const vmax = Math.max(1.5, ...points.map((p) => p[1]));
  const t1 = points.length ? points[points.length - 1][0] : 0, t0 = Math.max(0, t1 - 60);
  const L = 26, B = 16;
  const X = (t) => L + ((t - t0) / Math.max(1e-6, t1 - t0 || 60)) * (w - L - 4);
  const Y = (v) => h - B - (v / vmax) * (h - B - 6);
  g.strokeStyle = "#dde1e8"; g.fillStyle = "#6b7385"; g.font = "10px system-ui, sans-serif"; g.lineWidth = 1;
  for (let v = 0; v <= vmax + 1e-9; v += 0.5) {
    g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(w - 4, Y(v)); g.stroke();
    if (Math.abs(v - Math.round(v)) < 1e-9) g.fillText(v.toFixed(0), 4, Y(v) + 3);
  }
  g.fillText("m/s", 4, 10);
  g.fillText(`${(t1 - t0).toFixed(0)} s`, w - 30, h - 3);
  if (points.length < 2) return;
  g.strokeStyle = "#1f5fbf"; g.lineWidth = 1.8;
  g.beginPath();
  points.forEach(([t, v], i) => (i ? g.lineTo(X(t), Y(v)) : g.moveTo(X(t), Y(v))));
  g.stroke();
}

// ------------------------------------------------------------------ replay

$("replay-file").addEventListener("change", async (e) => {
  const file = e.target.files[0];
  if (!file) return;
  try {
    loadReplay(await file.text());
  } catch (err) {
    $("replay-time").textContent = `Cannot read this log: ${err.message}`;
  }
});

function loadReplay(text) {
  const lines = text.split("\n").filter((l) => l.trim());
  if (!lines.length) throw new Error("it is empty");
  const header = JSON.parse(lines[0]);
  if (header.format !== "safeflight-flight-log/1") throw new Error("not a safeflight flight log (safeflight fly --record)");
  const frames = lines.slice(1).map((l) => JSON.parse(l));
  if (!frames.length) throw new Error("it has no frames");
  // The static map as of each frame: the last map snapshot at or before it.
  let cells = [], unseen = [];
  for (const f of frames) {
    if (f.map) { cells = f.map.cells; unseen = f.unseen || []; }
    f.cellsNow = cells; f.unseenNow = unseen;
  }
  state.replay = { header, frames, index: 0, playing: false };
  state.world = replayWorld();
  const scrub = $("scrub");
  scrub.max = String(frames.length - 1);
  scrub.value = "0";
  scrub.disabled = false;
  $("play").disabled = false;
  showReplayFrame(0);
}

function replayScene(i) {
  const { frames, header } = state.replay;
  const f = frames[i];
  const speeds = [], trail = [];
  for (let k = Math.max(0, i - 1800); k <= i; k++) {
    const u = frames[k].uav;
    speeds.push([frames[k].t, Math.hypot(...u.v)]);
    trail.push([u.p[0], u.p[1]]);
  }
  let minClear = Infinity;
  for (let k = 0; k <= i; k++) minClear = Math.min(minClear, frames[k].clearance_m ?? Infinity);
  return {
    t: f.t,
    uav: f.uav,
    tracks: (f.tracks || []).filter((k) => k.status === "confirmed").map((k) => ({ p: k.p, v: k.v, width: k.width, id: k.id })),
    people: (f.people || []).map((q) => ({ p: q.p })),
    trajectory: f.trajectory, search: f.search,
    predictions: f.predictions || [],
    goal: header.goal ? [header.goal[0], header.goal[1]] : null,
    cells: f.cellsNow, speeds, trail,
    route: f.route, unseen: f.unseenNow, wayOut: f.way_out,
    clearance: f.clearance_m < 1e8 ? f.clearance_m : null, minClearance: minClear < 1e8 ? minClear : null,
    pilot: f.mode,
  };
}

function showReplayFrame(i) {
  const r = state.replay;
  r.index = i;
  $("scrub").value = String(i);
  const f = r.frames[i];
  $("replay-time").textContent = `${f.t.toFixed(2)} s / ${r.frames[r.frames.length - 1].t.toFixed(2)} s`;
  const list = $("replay-events");
  list.replaceChildren();
  const said = [];
  for (let k = 0; k <= i && said.length < 400; k++)
    for (const e of r.frames[k].events || []) said.push(`${r.frames[k].t.toFixed(1)} s ${e.text}`);
  for (const text of said.slice(-8)) {
    const li = document.createElement("li");
    li.textContent = text;
    list.append(li);
  }
  render(replayScene(i));
}

$("scrub").addEventListener("input", (e) => showReplayFrame(Number(e.target.value)));

$("play").addEventListener("click", () => {
  const r = state.replay;
  if (!r) return;
  r.playing = !r.playing;
  $("play").textContent = r.playing ? "Pause" : "Play";
  if (!r.playing) return;
  if (r.index >= r.frames.length - 1) r.index = 0;
  const wall0 = performance.now(), t0 = r.frames[r.index].t;
  const step = () => {
    if (!r.playing || state.replay !== r) return;
    const t = t0 + (performance.now() - wall0) / 1000;
    let i = r.index;
    while (i < r.frames.length - 1 && r.frames[i + 1].t <= t) i++;
    if (i !== r.index) showReplayFrame(i);
    if (i >= r.frames.length - 1) { r.playing = false; $("play").textContent = "Play"; return; }
    requestAnimationFrame(step);
  };
  requestAnimationFrame(step);
});

// ------------------------------------------------------------------ voice

// Press to talk, press again to send (at most 15 s). The browser records PCM
// (Web Audio), the page writes a WAV, the server transcribes and answers as
// for typed text; the transcript comes back first on the event stream.
let recording = null;

async function startRecording() {
  const stream = await navigator.mediaDevices.getUserMedia({
    audio: { channelCount: 1, echoCancellation: true, noiseSuppression: false } });
  const ctx = new AudioContext();
  const source = ctx.createMediaStreamSource(stream);
  const node = ctx.createScriptProcessor(4096, 1, 1);
  const chunks = [];
  node.onaudioprocess = (e) => chunks.push(new Float32Array(e.inputBuffer.getChannelData(0)));
  source.connect(node);
  node.connect(ctx.destination);  // silent: the node writes nothing to its output
  recording = { stream, ctx, node, chunks, timer: setTimeout(stopRecording, 15000) };
  $("mic").classList.add("on");
  $("mic").textContent = "Send";
  $("mic").setAttribute("aria-label", "Stop recording and send");
}

async function stopRecording() {
  const r = recording;
  if (!r) return;
  recording = null;
  clearTimeout(r.timer);
  r.node.disconnect();
  r.stream.getTracks().forEach((t) => t.stop());
  const rate = r.ctx.sampleRate;
  await r.ctx.close();
  $("mic").classList.remove("on");
  $("mic").textContent = "Mic";
  $("mic").setAttribute("aria-label", "Speak");
  const total = r.chunks.reduce((n, c) => n + c.length, 0);
  const pcm = new Float32Array(total);
  let at = 0;
  for (const c of r.chunks) { pcm.set(c, at); at += c.length; }
  const headers = { "Content-Type": "audio/wav" };
  if (state.token) headers.Authorization = `Bearer ${state.token}`;
  try {
    const res = await fetch("/api/v1/voice", { method: "POST", headers, body: wavBytes(pcm, rate) });
    const body = await res.json().catch(() => null);
    if (res.status === 200 && body && !body.transcript) say("reply", body.reply);
    else if (res.status >= 400 && body?.error && res.status !== 409 && res.status !== 422)
      say("error", body.error.message);
  } catch {
    say("error", "The server cannot be reached.");
  }
}

/// 16-bit PCM mono WAV of float samples.
function wavBytes(pcm, rate) {
  const buf = new ArrayBuffer(44 + pcm.length * 2), v = new DataView(buf);
  const text = (at, s) => [...s].forEach((ch, i) => v.setUint8(at + i, ch.charCodeAt(0)));
  text(0, "RIFF"); v.setUint32(4, 36 + pcm.length * 2, true); text(8, "WAVEfmt ");
  v.setUint32(16, 16, true); v.setUint16(20, 1, true); v.setUint16(22, 1, true);
  v.setUint32(24, rate, true); v.setUint32(28, rate * 2, true); v.setUint16(32, 2, true);
  v.setUint16(34, 16, true); text(36, "data"); v.setUint32(40, pcm.length * 2, true);
  for (let i = 0; i < pcm.length; i++) v.setInt16(44 + 2 * i, Math.max(-1, Math.min(1, pcm[i])) * 32767, true);
  return buf;
}

$("mic").addEventListener("click", async () => {
  try {
    if (recording) await stopRecording();
    else await startRecording();
  } catch (err) {
    recording = null;
    say("error", `The microphone cannot be used: ${err.message}`);
  }
});

// ------------------------------------------------------------------ tabs, start

for (const b of document.querySelectorAll(".tabs button")) {
  b.addEventListener("click", () => {
    state.tab = b.dataset.tab;
    $("main").dataset.tab = state.tab;
    for (const o of document.querySelectorAll(".tabs button")) o.setAttribute("aria-selected", String(o === b));
    if (state.tab === "live") {
      state.world = state.liveWorld;
      render(liveScene());
    } else if (state.replay) {
      state.world = replayWorld();
      showReplayFrame(state.replay.index);
    } else {
      render({});
    }
  });
}

function replayWorld() {
  const h = state.replay.header;
  return { geofence: h.geofence, camera: h.camera,
           obstacles: h.static.map((o) => ({ name: o.name, box: { min: o.min, max: o.max } })), landmarks: [] };
}

window.addEventListener("resize", () => {
  if (state.tab === "live") render(liveScene());
  else if (state.replay) showReplayFrame(state.replay.index);
});

async function start() {
  const { status, body } = await api("/api/v1/world").catch(() => ({ status: 0 }));
  if (status !== 200) {
    $("mission-text").textContent = status === 401 ? "Needs the access token" : "Server not reachable";
    if (status !== 401) setTimeout(start, 2000);
    return;
  }
  state.liveWorld = body;
  state.world = body;
  state.worldPeople = body.simulated_people.people.map((q) => ({ p: [q.position_m.x, q.position_m.y] }));
  setMission(null);
  // The microphone shows when the server can transcribe and the browser can record.
  const st = await api("/api/v1/state").catch(() => ({}));
  $("mic").hidden = !(st.body?.voice && navigator.mediaDevices?.getUserMedia);
  connect();
  pollMap();
  pollState();
  pollPeople();
  render(liveScene());
}

start();
