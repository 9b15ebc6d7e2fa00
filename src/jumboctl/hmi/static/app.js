// jumboctl operator page (HMI API version 1, docs/hmi_api.md of the project).
// Plain JavaScript, no build step, no download: everything comes from the serving process.
// The server speaks SI (m, rad, Pa, K, Hz, V, s); this page converts for display only.
"use strict";

const API = "/api/v1";
const TOKEN_KEY = "jumboctl.token";
const JOG_PERIOD_MS = 100;      // jog + heartbeat while a jog button is held (dead-man 0.5 s)
const STALE_MS = 1000;          // no status for this long: the values shown are stale
const RECONNECT_MS = 1000;
const REACH_TOL_M = 0.05;       // the boom's collar this close to a hole's collar: "boom at hole"
const HOLE_R_M = 0.09;          // drawn radius of a hole in the face view
const MIN_TARGET_PX = 24;       // half of a 48 px touch target

const S = {
  token: null, role: null, name: null, info: null, plan: null, status: null,
  ws: null, wsReady: false, cmdId: 0, pending: new Map(), lastStatusMs: 0,
  jog: null, jogScale: 1.0, units: {}, holeIndex: new Map(), myMove: null,
  views: { side: null, top: null }, faceMap: null, alarmSig: "", lastQuietAck: "",
};

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";

// ---------------------------------------------------------------- units (edge of the system)
const fmt = {
  mm: (m) => (m * 1000).toFixed(1) + " mm",
  deg: (rad) => (rad * 180 / Math.PI).toFixed(1) + "°",
  pos: (x, unit) => (unit === "rad" ? fmt.deg(x) : fmt.mm(x)),
  MPa: (pa) => (pa / 1e6).toFixed(1),
  degC: (k) => (k - 273.15).toFixed(1) + " °C",
  Hz: (f) => f.toFixed(1) + " Hz",
  V: (v) => (v >= 0 ? "+" : "−") + Math.abs(v).toFixed(2) + " V",
};
const num = (v) => typeof v === "number" && Number.isFinite(v);

// ---------------------------------------------------------------- token (fragment, field)
function readToken() {
  const m = location.hash.match(/(?:^#|&)token=([^&]*)/);
  if (m) {
    const tok = decodeURIComponent(m[1]);
    if (tok) sessionStorage.setItem(TOKEN_KEY, tok); else sessionStorage.removeItem(TOKEN_KEY);
    // the fragment never reaches the server; drop it from the address bar and the history too
    history.replaceState(null, "", location.pathname + location.search);
  }
  return sessionStorage.getItem(TOKEN_KEY);
}

function openLogin(msg) {
  $("login-msg").textContent = msg || "Enter your token (kept in this tab only).";
  $("login-token").value = "";
  const d = $("login");
  if (!d.open) d.show();   // not modal: nothing may cover the e-stop (a modal's top layer would)
  $("login-token").focus();
}

function useToken(tok) {
  S.token = tok || null;
  if (S.token) sessionStorage.setItem(TOKEN_KEY, S.token); else sessionStorage.removeItem(TOKEN_KEY);
  stopJog();
  if (S.ws) { const old = S.ws; S.ws = null; S.wsReady = false; old.close(1000, "new token"); }
  loadStatic().then(connect);
}

// ---------------------------------------------------------------- HTTP
async function api(path, method = "GET", body) {
  const headers = { Accept: "application/json" };
  if (S.token) headers.Authorization = "Bearer " + S.token;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  try {
    const r = await fetch(API + path, {
      method, headers, cache: "no-store", credentials: "omit",
      body: body === undefined ? undefined : JSON.stringify(body),
    });
    let data = null;
    try { data = await r.json(); } catch (_e) { data = null; }
    return { ok: r.ok, status: r.status, data };
  } catch (e) {
    return { ok: false, status: 0, data: { detail: "network: " + e.message } };
  }
}

async function loadStatic() {
  const info = await api("/info");
  if (info.status === 401) {
    setRole(null, null);
    openLogin((info.data && info.data.detail) || "A token is needed.");
    return;
  }
  if (info.ok) {
    S.info = info.data;
    $("rig-name").textContent = "· " + (S.info.rig || "") + (num(S.info.speed) && S.info.speed !== 1 ? " · ×" + S.info.speed : "");
    S.units = {};
    for (const a of S.info.actuators || []) S.units[a.name] = a.unit;
    buildJoints((S.info.actuators || []).map((a) => a.name));
    setRole(S.info.role, S.info.name);
  }
  const plan = await api("/plan");
  if (plan.ok && plan.data) setPlan(plan.data);
}

// ---------------------------------------------------------------- WebSocket
function connect() {
  if (S.ws) return;
  const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + API + "/ws";
  let ws;
  try { ws = new WebSocket(url); } catch (_e) { setTimeout(connect, RECONNECT_MS); return; }
  S.ws = ws;
  S.wsReady = false;
  setConn("connecting", "warn");
  ws.onopen = () => ws.send(JSON.stringify({ type: "hello", token: S.token || null }));
  ws.onmessage = (ev) => {
    if (S.ws !== ws) return;
    let m;
    try { m = JSON.parse(ev.data); } catch (_e) { return; }
    onMessage(m);
  };
  ws.onclose = (ev) => {
    if (S.ws !== ws) return;
    S.ws = null;
    S.wsReady = false;
    stopJog(false);   // the server stops every jog of a closed socket itself
    for (const [id, p] of S.pending) { if (!p.quiet) showAck(p.name, false, "connection lost before the ack"); S.pending.delete(id); }
    if (ev.code === 4401) {
      setConn("token refused", "alarm");
      openLogin("The server refused the token (" + (ev.reason || "4401") + ").");
      return;
    }
    if (ev.code === 4403) { setConn("origin refused", "alarm"); return; }
    setConn("offline", "alarm");
    refreshControls();
    setTimeout(connect, RECONNECT_MS);
  };
}

function wsSend(obj) {
  if (S.ws && S.wsReady && S.ws.readyState === WebSocket.OPEN) {
    S.ws.send(JSON.stringify(obj));
    return true;
  }
  return false;
}

function onMessage(m) {
  switch (m.type) {
    case "welcome":
      S.wsReady = true;
      setRole(m.role, m.name);
      setConn("online", "normal");
      refreshControls();
      break;
    case "status":
      S.lastStatusMs = performance.now();
      if (num(m.t_wall)) showLatency(Date.now() / 1000 - m.t_wall);
      S.status = m.data;
      render(m.data);
      break;
    case "ack": {
      const p = S.pending.get(m.id) || { name: m.command, quiet: false };
      S.pending.delete(m.id);
      onAck(p, m);
      break;
    }
    case "error": {
      const p = S.pending.get(m.id) || { name: "message", quiet: false };
      S.pending.delete(m.id);
      onAck(p, { accepted: false, reason: m.detail || "error" });
      break;
    }
    default:
      break;
  }
}

// ---------------------------------------------------------------- commands and acks
function detailText(d) {
  if (!d) return "";
  if (typeof d.reason === "string" && d.reason) return d.reason;
  if (typeof d.detail === "string") return d.detail;
  if (Array.isArray(d.detail)) return d.detail.map((e) => (e.loc ? e.loc.join(".") + ": " : "") + e.msg).join("; ");
  return "";
}

// Send a command: over the socket when it is up (ack by id), else over HTTP.
function command(name, args = {}, opts = {}) {
  const id = ++S.cmdId;
  const p = { name, args, quiet: !!opts.quiet, hole: opts.hole };
  if (!opts.httpOnly && wsSend({ type: "command", id, name, args })) {
    S.pending.set(id, p);
    return;
  }
  if (opts.wsOnly) { if (!p.quiet) showAck(name, false, "not connected"); return; }
  api("/commands/" + name, "POST", args).then((r) => {
    const d = r.data || {};
    const accepted = r.ok && d.accepted !== false;
    onAck(p, { accepted, reason: r.ok ? d.reason || "" : `HTTP ${r.status}: ${detailText(d)}`, move_id: d.move_id });
  });
}

function onAck(p, a) {
  const accepted = !!a.accepted;
  const reason = a.reason || detailText(a) || "";
  if (p.name === "move_to_hole" && accepted && a.move_id != null) {
    S.myMove = { move_id: a.move_id, hole: p.hole, seen: false };
  }
  if (p.quiet) {   // jog refreshes: show the first ack of a press and every change
    const key = p.name + (accepted ? "1" : "0") + reason;
    if (key === S.lastQuietAck) return;
    S.lastQuietAck = key;
  }
  showAck(p.name, accepted, reason);
}

// The last acknowledgement, by the name of the command the page sent.
function showAck(name, accepted, reason) {
  const el = $("ack-last");
  const t = new Date().toLocaleTimeString([], { hour12: false });
  el.textContent = `${t}  ${name}: ${accepted ? "accepted" : "REFUSED"}${reason ? " — " + reason : ""}`;
  el.dataset.level = accepted ? "accepted" : "refused";
  el.dataset.command = name;
  el.dataset.accepted = accepted ? "true" : "false";
}

function estop() {
  // both paths at once: the stop must get through whichever is up (idempotent on the server)
  stopJog();
  command("estop", {}, {});
  if (S.ws && S.wsReady) command("estop", {}, { httpOnly: true, quiet: true });
}

// ---------------------------------------------------------------- jog (press and hold)
function startJog(actuator, dir, btn) {
  if (S.jog) stopJog();
  const lever = dir * S.jogScale;
  S.lastQuietAck = "";
  S.jog = { actuator, lever, btn, timer: 0 };
  btn.classList.add("pressed");
  const tick = () => {
    if (!S.jog) return;
    wsSend({ type: "heartbeat" });
    command("jog", { actuator, lever }, { quiet: true, wsOnly: true });
  };
  tick();
  S.jog.timer = setInterval(tick, JOG_PERIOD_MS);
}

function stopJog(send = true) {
  const j = S.jog;
  if (!j) return;
  clearInterval(j.timer);
  j.btn.classList.remove("pressed");
  S.jog = null;
  if (send) command("jog_stop", { actuator: j.actuator }, { quiet: true });
}

// ---------------------------------------------------------------- role and controls
function who() { return S.name && S.name !== "anonymous" ? S.name + " · " : ""; }

function setRole(role, name) {
  S.role = role;
  if (name !== undefined) S.name = name;
  const el = $("role");
  if (!role) { el.textContent = "no access"; el.dataset.level = "alarm"; }
  else if (role === "viewer") { el.textContent = who() + "viewer · READ-ONLY"; el.dataset.level = "warn"; }
  else { el.textContent = who() + role; el.dataset.level = "normal"; }
  el.dataset.role = role || "none";
  document.body.classList.toggle("readonly", role !== "operator");
  refreshControls();
}

function refreshControls() {
  const op = S.role === "operator";
  const st = S.status;
  for (const b of document.querySelectorAll(".btn.cmd")) {
    let dis = !op;
    const rs = st && st.round ? st.round.state : null;
    if (b.id === "btn-move-hole") dis = dis || !(st && st.selected_hole) || rs === "running";
    if (b.id === "btn-round-start") dis = dis || rs === "running" || rs === "paused";
    if (b.id === "btn-round-pause") dis = dis || rs !== "running";
    if (b.id === "btn-round-resume") dis = dis || rs !== "paused";
    if (b.id === "btn-round-abort") dis = dis || !(rs === "running" || rs === "paused");
    if (b.disabled !== dis) b.disabled = dis;
    const title = op ? "" : "read-only: the operator role is needed";
    if (b.title !== title) b.title = title;
  }
  const jogOk = op && S.wsReady;
  for (const b of document.querySelectorAll(".jog")) if (b.disabled === jogOk) b.disabled = !jogOk;
  for (const b of document.querySelectorAll(".seg-btn")) if (b.disabled === op) b.disabled = !op;
  $("face-view").classList.toggle("readonly", !op);
  $("estop").disabled = false;   // the stop function is available at every station
}

function bindControls() {
  $("estop").addEventListener("click", estop);
  for (const b of document.querySelectorAll(".btn.cmd[data-cmd]")) {
    b.addEventListener("click", () => {
      let args = {};
      if (b.dataset.args) args = JSON.parse(b.dataset.args);
      command(b.dataset.cmd, args);
    });
  }
  $("btn-enable").addEventListener("click", () => {
    const on = !(S.status && S.status.panel && S.status.panel.enable);
    command("enable", { on });
  });
  $("btn-ack-all").addEventListener("click", () => command("acknowledge", { code: null, source: null }));
  $("btn-move-hole").addEventListener("click", () => {
    const h = S.status && S.status.selected_hole;
    if (h) command("move_to_hole", { hole_id: h, mode: "sequenced" }, { hole: h });
  });
  for (const b of document.querySelectorAll(".seg-btn")) {
    b.addEventListener("click", () => {
      S.jogScale = parseFloat(b.dataset.scale);
      for (const o of document.querySelectorAll(".seg-btn")) o.classList.toggle("on", o === b);
    });
  }
  $("alarms").addEventListener("click", (ev) => {
    const b = ev.target.closest("button[data-code]");
    if (b && !b.disabled) command("acknowledge", { code: b.dataset.code, source: b.dataset.source || null });
  });
  $("face-holes").addEventListener("click", (ev) => {
    const g = ev.target.closest(".hole");
    if (!g || S.role !== "operator") return;
    command("select_hole", { hole_id: g.dataset.hole });
  });
  $("login-btn").addEventListener("click", () => openLogin());
  $("login-form").addEventListener("submit", () => useToken($("login-token").value.trim()));
  $("login-cancel").addEventListener("click", () => $("login").close());
  // a jog never outlives the page's attention
  window.addEventListener("blur", () => stopJog());
  document.addEventListener("visibilitychange", () => { if (document.hidden) stopJog(); });
  window.addEventListener("pagehide", () => stopJog());
}

function buildJoints(names) {
  const box = $("joints");
  box.textContent = "";
  for (const name of names) {
    const row = document.createElement("div");
    row.className = "joint";
    row.dataset.name = name;
    row.innerHTML =
      `<div><div class="name"><span class="jn"></span><span class="mode">–</span><span class="fault"></span></div>` +
      `<div class="vals"><b class="pos">–</b> → <span class="tgt">–</span>  <span class="valve">–</span></div>` +
      `<div class="vals">A <span class="pa">–</span> / B <span class="pb">–</span> MPa</div></div>` +
      `<button type="button" class="btn jog" data-dir="-1" aria-label="jog ${name} minus">−</button>` +
      `<button type="button" class="btn jog" data-dir="1" aria-label="jog ${name} plus">+</button>`;
    row.querySelector(".jn").textContent = name.replace(/_/g, " ");
    for (const b of row.querySelectorAll(".jog")) {
      const dir = parseFloat(b.dataset.dir);
      b.addEventListener("pointerdown", (ev) => {
        if (b.disabled) return;
        ev.preventDefault();
        startJog(name, dir, b);
      });
      for (const evn of ["pointerup", "pointercancel", "pointerleave"]) {
        b.addEventListener(evn, () => { if (S.jog && S.jog.btn === b) stopJog(); });
      }
      b.addEventListener("contextmenu", (ev) => ev.preventDefault());
    }
    box.appendChild(row);
  }
  refreshControls();
}

// ---------------------------------------------------------------- header
function setConn(text, level) {
  const el = $("conn");
  el.textContent = text;
  el.dataset.level = level;
  el.dataset.state = text;
}

function showLatency(dt) {
  const ms = Math.max(0, dt * 1000);
  const el = $("latency");
  el.textContent = "latency " + (ms < 10 ? ms.toFixed(1) : ms.toFixed(0)) + " ms";
  el.dataset.level = ms > 250 ? "warn" : "normal";
  el.dataset.ms = ms.toFixed(1);
}

function watchdog() {
  const stale = S.lastStatusMs > 0 && performance.now() - S.lastStatusMs > STALE_MS;
  document.body.classList.toggle("stale", stale || !S.wsReady);
  if (stale && S.wsReady) setConn("stale", "alarm");
  else if (!stale && S.wsReady && $("conn").dataset.state === "stale") setConn("online", "normal");
}

// ---------------------------------------------------------------- rendering
function setText(el, text) { if (el.textContent !== text) el.textContent = text; }
function setAttr(el, k, v) { if (el.getAttribute(k) !== v) el.setAttribute(k, v); }

function render(d) {
  const stateEl = $("rig-state");
  setText(stateEl, d.state === "active" ? "ACTIVE" : (d.state === "ready" ? "READY" : "SAFE STOP") + (d.state_reason ? " · " + d.state_reason : ""));
  stateEl.dataset.level = d.state === "safe_stop" ? "alarm" : d.state === "ready" ? "off" : "normal";
  stateEl.dataset.state = d.state;
  const opEl = $("operation");
  setText(opEl, d.operation === "manual" ? "MANUAL" : "AUTO");
  opEl.dataset.mode = d.operation;
  $("btn-auto").classList.toggle("on", d.operation === "auto");
  $("btn-manual").classList.toggle("on", d.operation === "manual");
  const panel = d.panel || {};
  const pe = $("panel-estop");   // shown only when abnormal
  setText(pe, panel.estop_ok === false ? "CAB E-STOP PRESSED" : "cab e-stop clear");
  pe.dataset.level = panel.estop_ok === false ? "alarm" : "normal";
  pe.hidden = panel.estop_ok !== false;
  const en = $("btn-enable");
  setText(en, "Enable: " + (panel.enable ? "ON" : "off"));
  en.classList.toggle("on", !!panel.enable);
  renderJoints(d);
  renderPump(d.pump || {});
  renderAlarms(d.alarms || []);
  renderBoom(d.boom);
  renderHoles(d);
  renderMoveRound(d);
  const sel = d.selected_hole || null;
  setText($("selected-hole"), sel || "none");
  $("btn-move-hole").textContent = sel ? "Move to hole " + sel : "Move to hole (tap a hole)";
  refreshControls();
}

function renderJoints(d) {
  const jog = d.jog || {};
  for (const j of d.joints || []) {
    let row = $("joints").querySelector(`.joint[data-name="${CSS.escape(j.name)}"]`);
    if (!row) { buildJoints((d.joints || []).map((x) => x.name)); row = $("joints").querySelector(`.joint[data-name="${CSS.escape(j.name)}"]`); }
    if (!row) continue;
    const unit = j.unit || S.units[j.name] || "m";
    setText(row.querySelector(".pos"), num(j.x_m) ? fmt.pos(j.x_m, unit) : "–");
    // the target means something while the joint is controlled (the reference when jogged)
    const tgt = j.mode === "manual" ? j.ref_m : j.target_m;
    const live = j.mode === "auto" || j.mode === "hold" || j.mode === "manual";
    setText(row.querySelector(".tgt"), live && num(tgt) ? fmt.pos(tgt, unit) : "–");
    setText(row.querySelector(".valve"), num(j.valve_V) ? fmt.V(j.valve_V) : "–");
    setText(row.querySelector(".pa"), num(j.p_a_Pa) ? fmt.MPa(j.p_a_Pa) : "–");
    setText(row.querySelector(".pb"), num(j.p_b_Pa) ? fmt.MPa(j.p_b_Pa) : "–");
    const mode = row.querySelector(".mode");
    setText(mode, j.mode + (jog[j.name] ? " · jog" : ""));
    mode.dataset.level = j.mode === "fault" ? "alarm" : "normal";
    row.dataset.mode = j.mode;
    const f = j.fault && j.fault !== "none" ? j.fault : "";
    setText(row.querySelector(".fault"), f);
    row.querySelector(".fault").dataset.level = f ? "alarm" : "none";
  }
}

function renderPump(p) {
  const st = $("pump-state");
  setText(st, p.state || "–");
  st.dataset.level = p.state === "fault" ? "alarm" : p.state === "running" ? "normal" : "off";
  setText($("pump-p"), num(p.p_supply_Pa) ? fmt.MPa(p.p_supply_Pa) + " MPa" : "–");
  setText($("pump-f"), num(p.frequency_Hz) ? fmt.Hz(p.frequency_Hz) : "–");
  setText($("pump-fset"), num(p.frequency_set_Hz) ? "inverter (set " + fmt.Hz(p.frequency_set_Hz) + ")" : "inverter");
  setText($("pump-t"), num(p.t_oil_K) ? fmt.degC(p.t_oil_K) : "–");
  setText($("pump-reason"), p.reason || "–");
}

const PRIO_RANK = { CRITICAL: 1, HIGH: 2, MEDIUM: 3, LOW: 4 };
const STATE_RANK = { UNACK: 0, RTN_UNACK: 1, ACKED: 2, SHELVED: 3, OUT_OF_SERVICE: 4, NORMAL: 5 };

function renderAlarms(list) {
  const rows = list.filter((a) => a.state !== "NORMAL");
  rows.sort((a, b) => (STATE_RANK[a.state] - STATE_RANK[b.state]) ||
    ((PRIO_RANK[a.priority] || 9) - (PRIO_RANK[b.priority] || 9)) || ((a.t_active_s || 0) - (b.t_active_s || 0)));
  const sig = JSON.stringify(rows.map((a) => [a.code, a.source, a.state, a.priority, a.first_out, a.text])) + (S.role === "operator");
  const cnt = $("alarm-count");
  const unack = rows.filter((a) => a.state === "UNACK" || a.state === "RTN_UNACK").length;
  setText(cnt, unack ? `${rows.length} · ${unack} unack` : String(rows.length));
  cnt.dataset.level = unack ? "alarm" : "none";
  if (sig === S.alarmSig) return;
  S.alarmSig = sig;
  const ol = $("alarms");
  ol.textContent = "";
  const op = S.role === "operator";
  for (const a of rows) {
    const li = document.createElement("li");
    li.className = "alarm";
    li.dataset.code = a.code;
    li.dataset.source = a.source || "";
    li.dataset.state = a.state;
    li.dataset.priority = a.priority;
    const left = document.createElement("div");
    const top = document.createElement("div");
    top.className = "top";
    const pr = document.createElement("span");
    pr.className = "prio"; pr.dataset.prio = a.priority; pr.textContent = a.priority;
    const stt = document.createElement("span");
    stt.className = "state"; stt.textContent = a.state.replace("_", " ");
    top.append(pr, stt);
    if (a.first_out) { const fo = document.createElement("span"); fo.className = "fo"; fo.textContent = "1ST OUT"; top.append(fo); }
    const src = document.createElement("span");
    src.className = "src";
    src.textContent = a.source + (num(a.t_active_s) ? " · t " + a.t_active_s.toFixed(1) + " s" : "");
    top.append(src);
    const text = document.createElement("div");
    text.className = "text";
    text.textContent = a.text + (a.action ? " → " + a.action : "");
    left.append(top, text);
    const b = document.createElement("button");
    b.type = "button";
    b.className = "btn ack";
    b.textContent = "Ack";
    b.dataset.code = a.code;
    b.dataset.source = a.source || "";
    b.disabled = !op || !(a.state === "UNACK" || a.state === "RTN_UNACK");
    b.setAttribute("aria-label", `acknowledge ${a.code} ${a.source}`);
    li.append(left, b);
    ol.append(li);
  }
}

function renderMoveRound(d) {
  const ml = $("move-line");
  const mv = d.move;
  let text = "no move";
  let level = "none";
  if (mv) {
    text = `move ${mv.move_id} (${mv.mode}): ${mv.state}` + (mv.reason ? " · " + mv.reason : "");
    if (S.myMove && mv.move_id === S.myMove.move_id) { S.myMove.seen = true; S.myMove.state = mv.state; text += " → " + S.myMove.hole; }
    if (mv.state === "aborted") level = "warn";
  } else if (S.myMove && S.myMove.seen) {
    text = `move ${S.myMove.move_id} → ${S.myMove.hole}: ended`;
  }
  setText(ml, text);
  ml.dataset.level = level;
  ml.dataset.moveState = mv ? mv.state : "none";
  const rl = $("round-line");
  const r = d.round;
  if (!r) { setText(rl, "round: not started"); rl.dataset.level = "none"; rl.dataset.state = "none"; return; }
  const c = r.counts || {};
  const counts = Object.keys(c).filter((k) => c[k]).map((k) => `${c[k]} ${k}`).join(", ");
  setText(rl, `round: ${r.state}` + (r.current ? " · hole " + r.current : "") + (counts ? " · " + counts : "") + (r.reason ? " · " + r.reason : ""));
  rl.dataset.level = r.state === "aborted" || r.state === "paused" ? "warn" : "none";
  rl.dataset.state = r.state;
}

// ---------------------------------------------------------------- plan and views
function setPlan(plan) {
  S.plan = plan;
  S.holeIndex = new Map();
  for (const h of plan.holes || []) S.holeIndex.set(h.hole_id, h);
  setText($("plan-id"), plan.plan_id ? "· " + plan.plan_id : "");
  S.faceMap = fitFaceMap(plan.holes || []);
  buildFace(plan);
  S.views.side = null;   // re-fit the boom views to the new plan
  S.views.top = null;
  buildProjectedHoles(plan);
  buildTunnel(plan);
  if (S.status) render(S.status);
}

function bounds(pts, margin) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const [x, y] of pts) {
    if (!num(x) || !num(y)) continue;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  if (!Number.isFinite(x0)) return null;
  return { x0: x0 - margin, x1: x1 + margin, y0: y0 - margin, y1: y1 + margin };
}

function setViewBox(svg, b) {
  // screen y = -(world up): the view box spans [-y1, -y0]
  setAttr(svg, "viewBox", `${b.x0.toFixed(3)} ${(-b.y1).toFixed(3)} ${(b.x1 - b.x0).toFixed(3)} ${(b.y1 - b.y0).toFixed(3)}`);
}

function buildFace(plan) {
  const svg = $("face-view");
  const prof = plan.profile_face_m || [];
  const holes = plan.holes || [];
  const pts = prof.concat(holes.map((h) => h.collar_face_m));
  const b = bounds(pts, 0.4);
  if (b) setViewBox(svg, b);
  $("face-profile").setAttribute("points", prof.map(([y, z]) => `${y.toFixed(3)},${(-z).toFixed(3)}`).join(" "));
  $("face-empty").hidden = holes.length > 0;
  // hit radius: >= 24 px on the screen, but not more than half the gap to the nearest hole
  const rect = svg.getBoundingClientRect();
  const scale = b && rect.width > 0 ? Math.min(rect.width / (b.x1 - b.x0), rect.height / (b.y1 - b.y0)) : 60;
  let minGap = Infinity;
  for (let i = 0; i < holes.length; i++) {
    for (let k = i + 1; k < holes.length; k++) {
      const [a, c] = [holes[i].collar_face_m, holes[k].collar_face_m];
      minGap = Math.min(minGap, Math.hypot(a[0] - c[0], a[1] - c[1]));
    }
  }
  const rHit = Math.max(HOLE_R_M * 1.5, Math.min(MIN_TARGET_PX / scale, 0.5 * minGap));
  const g = $("face-holes");
  g.textContent = "";
  for (const h of holes) {
    const [y, z] = h.collar_face_m;
    const el = document.createElementNS(SVGNS, "g");
    el.setAttribute("class", "hole");
    el.setAttribute("transform", `translate(${y.toFixed(3)},${(-z).toFixed(3)})`);
    el.dataset.hole = h.hole_id;
    el.dataset.state = "planned";
    el.dataset.selected = "false";
    el.dataset.reached = "false";
    el.dataset.reachable = h.reachable === false ? "false" : "true";
    el.setAttribute("role", "button");
    el.setAttribute("aria-label", "hole " + h.hole_id);
    const title = document.createElementNS(SVGNS, "title");
    title.textContent = `${h.hole_id} (${h.type || "hole"})` + (h.reachable === false ? ": unreachable, " + h.reason : "");
    const hit = document.createElementNS(SVGNS, "circle");
    hit.setAttribute("class", "hit"); hit.setAttribute("r", rHit.toFixed(3));
    const ring = document.createElementNS(SVGNS, "circle");
    ring.setAttribute("class", "ring"); ring.setAttribute("r", (HOLE_R_M * 1.9).toFixed(3));
    const dot = document.createElementNS(SVGNS, "circle");
    dot.setAttribute("class", "dot"); dot.setAttribute("r", HOLE_R_M.toFixed(3));
    const label = document.createElementNS(SVGNS, "text");
    label.setAttribute("class", "label"); label.setAttribute("x", (HOLE_R_M * 2.2).toFixed(3)); label.setAttribute("y", (-HOLE_R_M * 1.5).toFixed(3));
    el.append(title, hit, ring, dot, label);
    g.append(el);
  }
}

function buildProjectedHoles(plan) {
  for (const [gid, idx] of [["side-holes", 2], ["top-holes", 1]]) {
    const g = $(gid);
    g.textContent = "";
    for (const h of plan.holes || []) {
      const c = document.createElementNS(SVGNS, "circle");
      c.setAttribute("cx", h.collar_base_m[0].toFixed(3));
      c.setAttribute("cy", (-h.collar_base_m[idx]).toFixed(3));
      c.setAttribute("r", "0.06");
      c.dataset.hole = h.hole_id;
      g.append(c);
    }
  }
}

// The tunnel in the boom views: floor and roof (side), walls (top), from the contour mapped
// into the base frame, drawn from the rig back to the face.
function buildTunnel(plan) {
  const prof = plan.profile_face_m || [];
  const m = S.faceMap && S.faceMap.toBase;
  for (const id of ["side-tunnel", "top-tunnel"]) $(id).setAttribute("d", "");
  S.tunnel = null;
  if (!m || prof.length < 3 || !num(plan.face_x_base_m)) return;
  const pts = prof.map((p) => applyAffine(m, p));
  const ys = pts.map((p) => p[0]), zs = pts.map((p) => p[1]);
  S.tunnel = { y0: Math.min(...ys), y1: Math.max(...ys), z0: Math.min(...zs), z1: Math.max(...zs), fx: plan.face_x_base_m };
}

function drawTunnel(key, b) {
  const t = S.tunnel;
  if (!t) return;
  const [lo, hi] = key === "side" ? [t.z0, t.z1] : [t.y0, t.y1];
  const x0 = b.x0.toFixed(3), fx = t.fx.toFixed(3);
  setAttr($(key + "-tunnel"), "d", `M ${x0} ${(-lo).toFixed(3)} H ${fx} M ${x0} ${(-hi).toFixed(3)} H ${fx}`);
}

// Least-squares affine map between two planar point sets (2 x 3 coefficients; null when the
// points are degenerate). The plan gives every hole in both frames, so base (y, z) <-> face
// (y, z) follows; used only for drawing (the boom's aim on the face, the tunnel in the views).
function fitAffine(src, dst) {
  if (src.length < 3) return null;
  const A = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
  const bY = [0, 0, 0], bZ = [0, 0, 0];
  for (let n = 0; n < src.length; n++) {
    const r = [src[n][0], src[n][1], 1];
    for (let i = 0; i < 3; i++) {
      for (let k = 0; k < 3; k++) A[i][k] += r[i] * r[k];
      bY[i] += r[i] * dst[n][0];
      bZ[i] += r[i] * dst[n][1];
    }
  }
  const cy = solve3(A, bY), cz = solve3(A, bZ);
  return cy && cz ? { cy, cz } : null;
}

function applyAffine(m, p) {
  return [m.cy[0] * p[0] + m.cy[1] * p[1] + m.cy[2], m.cz[0] * p[0] + m.cz[1] * p[1] + m.cz[2]];
}

function fitFaceMap(holes) {
  const base = holes.map((h) => [h.collar_base_m[1], h.collar_base_m[2]]);
  const face = holes.map((h) => h.collar_face_m);
  return { toFace: fitAffine(base, face), toBase: fitAffine(face, base) };
}

function solve3(A, b) {
  const m = A.map((row, i) => row.concat([b[i]]));
  for (let c = 0; c < 3; c++) {
    let p = c;
    for (let r = c + 1; r < 3; r++) if (Math.abs(m[r][c]) > Math.abs(m[p][c])) p = r;
    if (Math.abs(m[p][c]) < 1e-12) return null;
    [m[c], m[p]] = [m[p], m[c]];
    for (let r = 0; r < 3; r++) {
      if (r === c) continue;
      const f = m[r][c] / m[c][c];
      for (let k = c; k < 4; k++) m[r][k] -= f * m[c][k];
    }
  }
  return [m[0][3] / m[0][0], m[1][3] / m[1][1], m[2][3] / m[2][2]];
}

function fitView(key, svg, pts, faceX, holeAxis) {
  // the view box grows to keep the boom in sight; it never shrinks (no jitter)
  const all = pts.slice();
  all.push([0, 0]);
  if (num(faceX)) all.push([faceX, 0]);
  if (S.plan) for (const h of S.plan.holes || []) all.push([h.collar_base_m[0], h.collar_base_m[holeAxis]]);
  if (S.tunnel) {
    const [lo, hi] = holeAxis === 2 ? [S.tunnel.z0, S.tunnel.z1] : [S.tunnel.y0, S.tunnel.y1];
    all.push([S.tunnel.fx, lo], [S.tunnel.fx, hi]);
  }
  const cur = S.views[key];
  const need = bounds(all, 0.6);
  if (!need) return cur;
  if (cur && need.x0 >= cur.x0 && need.x1 <= cur.x1 && need.y0 >= cur.y0 && need.y1 <= cur.y1) return cur;
  const b = cur ? { x0: Math.min(cur.x0, need.x0), x1: Math.max(cur.x1, need.x1), y0: Math.min(cur.y0, need.y0), y1: Math.max(cur.y1, need.y1) } : need;
  S.views[key] = b;
  setViewBox(svg, b);
  return b;
}

function renderBoom(boom) {
  if (!boom || !Array.isArray(boom.points_base_m)) return;
  const P = boom.points_base_m;
  const faceX = S.plan ? S.plan.face_x_base_m : undefined;
  for (const [key, ax] of [["side", 2], ["top", 1]]) {
    const svg = $(key + "-view");
    const pts = P.map((p) => [p[0], p[ax]]);
    const b = fitView(key, svg, pts, faceX, ax);
    setAttr($("boom-" + key), "points", pts.map(([x, y]) => `${x.toFixed(4)},${(-y).toFixed(4)}`).join(" "));
    const tip = pts[pts.length - 1];
    if (tip) { setAttr($(key + "-tip"), "cx", tip[0].toFixed(4)); setAttr($(key + "-tip"), "cy", (-tip[1]).toFixed(4)); }
    if (b) {
      drawTunnel(key, b);
      const face = $(key + "-face");
      if (num(faceX)) {
        face.setAttribute("x1", faceX); face.setAttribute("x2", faceX);
        face.setAttribute("y1", -b.y1); face.setAttribute("y2", -b.y0);
      }
      const s = Math.min(b.x1 - b.x0, b.y1 - b.y0) * 0.04;
      $(key + "-base").setAttribute("d", `M ${-s} ${s} L ${s} ${s} L 0 ${-s} Z`);
    }
    const c = boom.collar_base_m, dvec = boom.direction;
    if (c && dvec) {
      const fl = $(key + "-feed");
      const L = num(faceX) && dvec[0] > 0.1 ? Math.max(0, (faceX - c[0]) / dvec[0]) : 0.5;
      setAttr(fl, "x1", c[0].toFixed(4)); setAttr(fl, "y1", (-c[ax]).toFixed(4));
      setAttr(fl, "x2", (c[0] + L * dvec[0]).toFixed(4)); setAttr(fl, "y2", (-(c[ax] + L * dvec[ax])).toFixed(4));
    }
  }
}

function aimOnFace(boom) {
  if (!boom || !S.faceMap || !S.plan) return null;
  const c = boom.collar_base_m, dv = boom.direction, fx = S.plan.face_x_base_m;
  if (!c || !dv) return null;
  let p = c;
  if (num(fx) && dv[0] > 0.1) { const t = (fx - c[0]) / dv[0]; p = [c[0] + t * dv[0], c[1] + t * dv[1], c[2] + t * dv[2]]; }
  return S.faceMap.toFace ? applyAffine(S.faceMap.toFace, [p[1], p[2]]) : null;
}

function renderHoles(d) {
  const states = (d.round && d.round.holes) || {};
  const sel = d.selected_hole || null;
  const collar = d.boom && d.boom.collar_base_m;
  for (const el of $("face-holes").children) {
    const id = el.dataset.hole;
    const h = S.holeIndex.get(id);
    setAttr(el, "data-state", states[id] || "planned");
    setAttr(el, "data-selected", id === sel ? "true" : "false");
    let reached = false;
    if (h && collar) {
      const c = h.collar_base_m;
      reached = Math.hypot(c[0] - collar[0], c[1] - collar[1], c[2] - collar[2]) <= REACH_TOL_M;
    }
    setAttr(el, "data-reached", reached ? "true" : "false");
    const label = el.querySelector(".label");
    setText(label, id === sel || reached ? id : "");
  }
  for (const gid of ["side-holes", "top-holes"]) {
    for (const c of $(gid).children) c.classList.toggle("sel", c.dataset.hole === sel);
  }
  const aim = aimOnFace(d.boom);
  const a = $("face-aim");
  if (aim) { setAttr(a, "transform", `translate(${aim[0].toFixed(3)},${(-aim[1]).toFixed(3)})`); setAttr(a, "visibility", "visible"); }
  else setAttr(a, "visibility", "hidden");
}

// ---------------------------------------------------------------- start
function boot() {
  S.token = readToken();
  bindControls();
  refreshControls();
  setConn("connecting", "warn");
  loadStatic().then(connect);
  setInterval(watchdog, 250);
}

// a small, read-only window for diagnostics and the browser tests (no command path of its own)
window.jumboctlHMI = { state: S };

boot();
