// jumboctl operator page (HMI API version 1, docs/hmi_api.md of the project).
// Plain JavaScript, no build step, no download: everything comes from the serving process.
// The server speaks SI (m, rad, Pa, K, Hz, V, s); this page converts for display only.
"use strict";

const API = "/api/v1";
const TOKEN_KEY = "jumboctl.token";
const JOG_PERIOD_MS = 100;      // jog + heartbeat while a jog button is held (dead-man 0.5 s)
const STALE_MS = 1000;          // no status for this long: the values shown are stale
const DEAD_MS = 5000;           // no status for this long on an open socket: reconnect
const RECONNECT_MS = [500, 1000, 2000, 3000];   // back-off of the automatic reconnection
const HOLD_MS = 1000;           // the enabling device switches after a press held this long
const CONFIRM_MS = 15000;       // an unanswered confirmation closes itself
const HISTORY_MS = 2000;        // the history view refreshes this often while shown
const TREND_S = 60;             // trend window (s of server wall time)
const TREND_DT_S = 0.2;         // trend sample spacing
const REACH_TOL_M = 0.05;       // the boom's collar this close to a hole's collar: "boom at hole"
const HOLE_R_M = 0.09;          // drawn radius of a hole in the face view
const MIN_TARGET_PX = 24;       // half of a 48 px touch target
// commands the contract lets every operator send without holding control
const CONTROL_FREE = new Set(["estop", "stop", "jog_stop", "control_take", "control_accept",
  "control_refuse", "control_release"]);

const S = {
  token: null, role: null, name: null, station: null, authError: null, info: null, plan: null,
  status: null, clock: null, ws: null, wsReady: false, stale: false, cmdId: 0, pending: new Map(),
  lastStatusMs: 0, staleMs: STALE_MS, lostAtMs: 0, reconnects: 0, reconnectTimer: 0, jog: null, jogScale: 1.0,
  units: {}, holeIndex: new Map(), myMove: null, views: { side: null, top: null }, faceMap: null,
  alarmSig: "", holesSig: "", lastQuietAck: "", trend: [], trendJoint: null, trendDrawnMs: 0,
  tab: "face", faceStale: false, historyTimer: 0, confirm: null, hold: null, planAsked: 0,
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
  dur: (s) => {   // 75 -> "1:15", 3725 -> "1:02:05"
    const t = Math.max(0, Math.round(s)), h = Math.floor(t / 3600), m = Math.floor((t % 3600) / 60);
    const ss = String(t % 60).padStart(2, "0");
    return h ? `${h}:${String(m).padStart(2, "0")}:${ss}` : `${m}:${ss}`;
  },
  clock: (date) => date.toLocaleTimeString([], { hour12: false }),
};
const num = (v) => typeof v === "number" && Number.isFinite(v);

// Rig time (s, the program's clock) -> wall-clock Date, from the newest snapshot's pair
// (t_wall, data.t_s) and the speed; null without a snapshot.
function rigToDate(t) {
  const c = S.clock;
  if (!c || !num(t)) return null;
  return new Date(1000 * (c.wall - (c.rig - t) / c.speed));
}
function rigClock(t) { const d = rigToDate(t); return d ? fmt.clock(d) : "–"; }

// ---------------------------------------------------------------- token (fragment, field)
// A token in the URL fragment (#token=..., as the server prints it at its first start) is taken,
// kept in sessionStorage (this tab only) and removed from the address bar and the history.
function tokenFromFragment() {
  const m = location.hash.match(/(?:^#|&)token=([^&]*)/);
  if (!m) return undefined;
  const tok = decodeURIComponent(m[1]);
  history.replaceState(null, "", location.pathname + location.search);
  return tok;
}

function readToken() {
  const tok = tokenFromFragment();
  if (tok !== undefined) {
    if (tok) sessionStorage.setItem(TOKEN_KEY, tok); else sessionStorage.removeItem(TOKEN_KEY);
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
  S.authError = null;
  stopJog();
  dropSocket("new token");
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
    S.authError = (info.data && info.data.detail) || "a valid token is needed";
    setRole(null, null);
    setConn("no access", "alarm");
    openLogin(S.token ? "The server refused this token (" + S.authError + "). Enter a valid one."
      : "This server needs a token: enter the one you were given, or open the address the server printed at its start (…/#token=…).");
    return false;
  }
  if (info.ok) {
    S.info = info.data;
    const speed = num(S.info.speed) && S.info.speed !== 1 ? " · ×" + S.info.speed : "";
    setText($("rig-name"), "· " + (S.info.rig || "") + speed);
    $("brand").title = "jumboctl · " + (S.info.rig || "") + speed;
    S.units = {};
    for (const a of S.info.actuators || []) S.units[a.name] = a.unit;
    buildJoints((S.info.actuators || []).map((a) => a.name));
    if (S.info.station !== undefined) S.station = S.info.station;
    setRole(S.info.role, S.info.name);
  }
  await loadPlan();
  return info.ok;
}

async function loadPlan() {
  S.planAsked = performance.now();
  const plan = await api("/plan");
  if (plan.ok && plan.data) setPlan(plan.data);
}

// ---------------------------------------------------------------- WebSocket
function connect() {
  if (S.ws || S.authError) return;
  clearTimeout(S.reconnectTimer);
  const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + API + "/ws";
  let ws;
  try { ws = new WebSocket(url); } catch (_e) { scheduleReconnect(); return; }
  S.ws = ws;
  S.wsReady = false;
  setConn(S.reconnects ? `reconnecting (${S.reconnects})` : "connecting", "warn");
  ws.onopen = () => ws.send(JSON.stringify({ type: "hello", token: S.token || null }));
  ws.onmessage = (ev) => {
    if (S.ws !== ws) return;
    let m;
    try { m = JSON.parse(ev.data); } catch (_e) { return; }
    onMessage(m);
  };
  ws.onclose = (ev) => {
    if (S.ws !== ws) return;
    lostLink();
    if (ev.code === 4401) {
      S.authError = ev.reason || "the server refused the token";
      setRole(null, null);
      setConn("token refused", "alarm");
      openLogin("The server refused the token (" + (ev.reason || "4401") + ").");
      return;
    }
    if (ev.code === 4403) { setConn("origin refused", "alarm"); refreshControls(); return; }
    scheduleReconnect();
  };
}

// The link is gone (closed, or silent too long): stop what needs it, show it, and reconnect.
function lostLink() {
  if (S.wsReady || !S.lostAtMs) S.lostAtMs = performance.now();
  S.ws = null;
  S.wsReady = false;
  stopJog(false);   // the server stops every jog of a closed socket itself
  for (const [id, p] of S.pending) { if (!p.quiet) showAck(p.name, false, "connection lost before the ack"); S.pending.delete(id); }
  closeConfirm();
  cancelHold();
  setConn("offline", "alarm");
  refreshControls();
}

function dropSocket(why) {
  const old = S.ws;
  if (!old) return;
  S.ws = null;
  S.wsReady = false;
  try { old.close(1000, why); } catch (_e) { /* already closing */ }
}

function scheduleReconnect() {
  clearTimeout(S.reconnectTimer);
  const dt = RECONNECT_MS[Math.min(S.reconnects, RECONNECT_MS.length - 1)];
  S.reconnects += 1;
  setConn(`offline · retry ${S.reconnects}`, "alarm");
  S.reconnectTimer = setTimeout(connect, dt);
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
      S.reconnects = 0;
      S.lostAtMs = 0;
      S.lastStatusMs = performance.now();   // the stream starts now
      if (m.station !== undefined) S.station = m.station;
      // a slow stream (serve --stream-hz below 2.5) is not "stale": 2.5 periods at the least
      S.staleMs = num(m.rate_hz) && m.rate_hz > 0 ? Math.max(STALE_MS, 2500 / m.rate_hz) : STALE_MS;
      setRole(m.role, m.name);
      setConn("online", "normal");
      if (!S.info || !S.plan) loadStatic();
      else loadPlan();   // the plan may have changed while the link was down
      refreshControls();
      break;
    case "status":
      S.lastStatusMs = performance.now();
      if (num(m.t_wall)) showLatency(Date.now() / 1000 - m.t_wall);
      if (num(m.t_wall) && m.data && num(m.data.t_s)) {
        S.clock = { wall: m.t_wall, rig: m.data.t_s, speed: num(m.data.speed) && m.data.speed > 0 ? m.data.speed : 1 };
      }
      S.status = m.data;
      if (S.stale) { S.stale = false; setConn("online", "normal"); }
      addTrend(m.t_wall, m.data);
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
    onAck(p, { accepted, reason: r.ok ? d.reason || "" : (r.status ? `HTTP ${r.status}: ` : "") + detailText(d), move_id: d.move_id });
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
  el.textContent = `${fmt.clock(new Date())}  ${name}: ${accepted ? "accepted" : "REFUSED"}${reason ? " — " + reason : ""}`;
  el.title = el.textContent;
  el.dataset.level = accepted ? "accepted" : "refused";
  el.dataset.command = name;
  el.dataset.accepted = accepted ? "true" : "false";
}

function showNote(text) {   // a local hint (nothing was sent)
  const el = $("ack-last");
  el.textContent = `${fmt.clock(new Date())}  ${text}`;
  el.title = el.textContent;
  el.dataset.level = "note";
  el.dataset.command = "";
  el.dataset.accepted = "";
}

function estop() {
  // both paths at once: the stop must get through whichever is up (idempotent on the server)
  stopJog();
  closeConfirm();
  command("estop", {}, {});
  if (S.ws && S.wsReady) command("estop", {}, { httpOnly: true, quiet: true });
}

// ---------------------------------------------------------------- jog (press and hold)
function startJog(actuator, dir, btn) {
  if (S.jog) stopJog();
  const lever = dir * S.jogScale;
  S.lastQuietAck = "";
  const boom = selIndex(S.status);   // a carrier: the selected boom's actuator
  S.jog = { actuator, lever, btn, timer: 0, boom };
  btn.classList.add("pressed");
  const args = boom === null ? { actuator, lever } : { actuator, lever, boom };
  const tick = () => {
    if (!S.jog) return;
    wsSend({ type: "heartbeat" });
    command("jog", args, { quiet: true, wsOnly: true });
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
  const args = j.boom === null ? { actuator: j.actuator } : { actuator: j.actuator, boom: j.boom };
  if (send) command("jog_stop", args, { quiet: true });
}

// ---------------------------------------------------------------- the enabling device (hold)
function startHold(ev) {
  const b = $("btn-enable");
  if (b.disabled || S.hold) return;
  if (ev) ev.preventDefault();
  const on = !(S.status && S.status.panel && S.status.panel.enable);
  b.classList.add("holding");
  S.hold = { on, timer: setTimeout(() => {
    S.hold = null;
    b.classList.remove("holding");
    command("enable", { on });
  }, HOLD_MS) };
}

function cancelHold(early) {
  const h = S.hold;
  if (!h) return;
  clearTimeout(h.timer);
  S.hold = null;
  $("btn-enable").classList.remove("holding");
  if (early) showNote(`enable: not sent — hold the button for ${HOLD_MS / 1000} s to switch it ${h.on ? "on" : "off"}`);
}

// ---------------------------------------------------------------- confirmation
function askConfirm(title, text, okLabel, action) {
  closeConfirm();
  $("confirm-title").textContent = title;
  $("confirm-text").textContent = text;
  $("confirm-ok").textContent = okLabel;
  S.confirm = { action, timer: setTimeout(closeConfirm, CONFIRM_MS) };
  const d = $("confirm");
  if (!d.open) d.show();   // not modal: the e-stop stays on top and usable
}

function closeConfirm() {
  if (S.confirm) clearTimeout(S.confirm.timer);
  S.confirm = null;
  const d = $("confirm");
  if (d.open) d.close();
}

const CONFIRMS = {
  abort: ["Abort the round?", "The move in progress stops and the round ends as aborted.", "Abort round"],
  pump_stop: ["Stop the pump?", "The supply pressure falls: no joint can move until the pump is started again.", "Stop pump"],
};

// ---------------------------------------------------------------- control location
// data.control (contract of issue 19): {holder, holder_name, request: {station, name, t_left_s}
// | null, timeout_s}. Absent (a server without control locations): every operator commands.
function controlInfo() {
  const c = S.status && S.status.control;
  if (!c || typeof c !== "object") return { managed: false, mine: true };
  const me = S.station;
  // the runtime's holder is a station and a name: this page holds control when both are its own
  const mine = c.holder != null && (me == null || c.holder === me) && c.holder_name === S.name;
  const req = c.request && typeof c.request === "object" ? c.request : null;
  const reqMine = !!req && (me == null || req.station === me) && req.name === S.name;
  const holderText = c.holder == null ? null : c.holder + (c.holder_name ? " (" + c.holder_name + ")" : "");
  return { managed: true, holder: c.holder, holderText, mine, req, reqMine, timeout: c.timeout_s };
}

function renderControl() {
  const ci = controlInfo();
  const panel = $("control-panel");
  const h = $("ctl-holder");
  const rq = $("ctl-request");
  panel.dataset.managed = ci.managed ? "true" : "false";
  if (!ci.managed) {
    setText(h, "not managed by this server (every operator commands)");
    h.dataset.level = "none";
    panel.dataset.mine = "none";
    rq.hidden = true;
    return;
  }
  let text = ci.holderText ? ci.holderText : "nobody: the first command takes control";
  if (ci.mine) text += " · this station";
  setText(h, text);
  h.dataset.level = ci.mine ? "mine" : ci.holder ? "other" : "free";
  panel.dataset.mine = ci.mine ? "true" : "false";
  panel.dataset.holder = ci.holder || "";
  if (ci.req) {
    const left = num(ci.req.t_left_s) ? ` · ${Math.ceil(ci.req.t_left_s)} s left` : "";
    const who = ci.req.station + (ci.req.name ? " (" + ci.req.name + ")" : "");
    setText(rq, ci.mine ? `${who} asks for control${left}` : ci.reqMine ? `asked ${ci.holderText || "the holder"} for control${left}` : `${who} asks ${ci.holderText} for control${left}`);
    rq.dataset.level = ci.mine ? "alarm" : "warn";
    rq.hidden = false;
  } else rq.hidden = true;
}

// ---------------------------------------------------------------- role and controls
function who() { return S.name && S.name !== "anonymous" ? S.name + " · " : ""; }

function setRole(role, name) {
  S.role = role;
  if (name !== undefined) S.name = name;
  const el = $("role");
  const st = S.station ? S.station + " · " : "";
  if (!role) { el.textContent = "no access"; el.dataset.level = "alarm"; }
  else if (role === "viewer") { el.textContent = st + who() + "viewer · READ-ONLY"; el.dataset.level = "warn"; }
  else { el.textContent = st + who() + role; el.dataset.level = "normal"; }
  el.title = el.textContent;
  el.dataset.role = role || "none";
  document.body.classList.toggle("readonly", role !== "operator");
  document.body.classList.toggle("noaccess", !role && !!S.authError);
  refreshControls();
}

function linkLive() { return S.wsReady && !S.stale; }

// Why a command button is disabled ("" when it is enabled), in order of precedence.
function whyDisabled(name, ci) {
  if (!S.role) return S.authError ? "no access: a token is needed" : "connecting";
  if (S.role !== "operator") return "read-only: the operator role is needed";
  if (!S.wsReady) return "no link to the rig server";
  if (S.stale) return `no status from the rig server for more than ${(S.staleMs / 1000).toFixed(1)} s`;
  // nobody holding control: the runtime gives it to the first operator command
  if (ci.managed && !CONTROL_FREE.has(name) && !ci.mine && ci.holder) {
    return "control is held by " + ci.holderText;
  }
  return "";
}

function refreshControls() {
  const st = S.status;
  const ci = controlInfo();
  const rs = st && st.round ? st.round.state : null;
  for (const b of document.querySelectorAll(".btn.cmd")) {
    const name = b.dataset.cmd || (b.id === "btn-enable" ? "enable" : b.id === "btn-move-hole" ? "move_to_hole" : b.id === "btn-ack-all" ? "acknowledge" : "");
    let why = whyDisabled(name, ci);
    if (!why) {
      if (b.id === "btn-move-hole") why = !(st && st.selected_hole) ? "tap a hole first" : rs === "running" ? "a round is running" : "";
      else if (b.id === "btn-round-start") why = !rs ? "no drill plan loaded" : rs === "running" || rs === "paused" ? "the round is " + rs : "";
      else if (b.id === "btn-round-pause") why = rs !== "running" ? "no running round" : "";
      else if (b.id === "btn-round-resume") why = rs !== "paused" ? "no paused round" : "";
      else if (b.id === "btn-round-abort") why = !(rs === "running" || rs === "paused") ? "no round to abort" : "";
      else if (b.id === "btn-ctl-take") why = ci.mine ? "this station holds control" : ci.reqMine ? "request pending" : "";
      else if (b.id === "btn-ctl-release") why = !ci.mine ? "this station does not hold control" : "";
      else if (b.id === "btn-ctl-accept" || b.id === "btn-ctl-refuse") why = !(ci.mine && ci.req) ? "no request" : "";
    }
    if (b.id.startsWith("btn-ctl-")) {
      const ask = b.id === "btn-ctl-accept" || b.id === "btn-ctl-refuse";
      const hide = !ci.managed || (ask ? !(ci.mine && ci.req) : !!(ci.mine && ci.req));
      if (b.hidden !== hide) b.hidden = hide;
      if (hide && !why) why = "not shown";
    }
    const dis = !!why;
    if (b.disabled !== dis) b.disabled = dis;
    if (b.title !== why) b.title = why;
  }
  // jog: manual mode, an active rig, a live link, and control (the server refuses it otherwise)
  let jogWhy = whyDisabled("jog", ci);
  const sb = st ? boomOf(st) : null;   // the selected boom of a carrier, else the rig
  if (!jogWhy && st) {
    if (sb.operation !== "manual") jogWhy = "jog: switch to MANUAL";
    else if (sb.state !== "active") jogWhy = "jog: the rig is not active (reset, pump start)";
  } else if (!jogWhy) jogWhy = "no status yet";
  const note = $("jog-note");
  setText(note, jogWhy ? (jogWhy.startsWith("jog:") ? jogWhy : "jog off: " + jogWhy) : "jog: press and hold");
  note.dataset.level = jogWhy ? "off" : "on";
  note.title = jogWhy;
  for (const b of document.querySelectorAll(".jog")) {
    if (b.disabled !== !!jogWhy) b.disabled = !!jogWhy;
    if (b.title !== jogWhy) b.title = jogWhy;
  }
  const ackWhy = whyDisabled("acknowledge", ci);
  for (const b of document.querySelectorAll("#alarms button.ack")) {
    const st = b.closest(".alarm").dataset.state;
    const dis = !!ackWhy || !(st === "UNACK" || st === "RTN_UNACK");
    if (b.disabled !== dis) b.disabled = dis;
    if (b.title !== ackWhy) b.title = ackWhy;
  }
  const op = S.role === "operator";
  for (const b of document.querySelectorAll(".seg-btn")) if (b.disabled === op) b.disabled = !op;
  $("face-view").classList.toggle("readonly", !!whyDisabled("select_hole", ci));
  if ($("btn-enable").disabled) cancelHold();
  if (S.confirm && $(S.confirm.button) && $(S.confirm.button).disabled) closeConfirm();
  refreshEstop();
  refreshBanner();
}

// The e-stop tells the truth: enabled for an authenticated client with a link (a stale link
// still tries both paths); disabled, saying why, when the server would refuse or not hear it.
function refreshEstop() {
  const es = $("estop");
  let sub = "", link = "up";
  if (!S.role) { sub = S.authError ? "no token" : "connecting"; link = S.authError ? "noaccess" : "connecting"; }
  else if (!S.wsReady) { sub = "no link"; link = "down"; }
  else if (S.stale) { sub = "link stale"; link = "stale"; }
  const dis = link === "noaccess" || link === "down" || link === "connecting";
  if (es.disabled !== dis) es.disabled = dis;
  setText($("estop-sub"), sub);
  es.dataset.link = link;
  es.title = dis ? "this page cannot stop the rig now (" + sub + "): use the hard-wired e-stop" : "emergency stop";
}

function refreshBanner() {
  const bn = $("banner");
  let title = "", text = "", level = "alarm";
  if (!S.role && S.authError) {
    title = S.token ? "Token refused:" : "No token:";
    text = "the server refuses every command from this page, the e-stop included (" + S.authError + "). " +
      "Open the address the server printed at its start (…/#token=…) or press Token and enter yours. " +
      "Until then, stop the rig with its hard-wired e-stop.";
  } else if (S.role && (!S.wsReady || S.stale) && (S.lostAtMs || S.stale)) {
    const since = S.lostAtMs ? performance.now() - S.lostAtMs : performance.now() - S.lastStatusMs;
    title = !S.wsReady ? "No link to the rig server" : "No status from the rig server";
    text = `for ${(since / 1000).toFixed(0)} s: the values shown are old and nothing can be commanded from this page` +
      (S.wsReady ? " (the e-stop is still tried)" : "") + ". Reconnecting automatically. Use the hard-wired e-stop.";
  }
  const show = !!title;
  if (bn.hidden === show) bn.hidden = !show;
  if (show) { setText($("banner-title"), title); setText($("banner-text"), text); bn.dataset.level = level; }
  document.body.classList.toggle("nolink", !linkLive());
}

function bindControls() {
  $("estop").addEventListener("click", estop);
  for (const b of document.querySelectorAll(".btn.cmd[data-cmd]")) {
    b.addEventListener("click", () => {
      if (b.disabled) return;
      let args = {};
      if (b.dataset.args) args = JSON.parse(b.dataset.args);
      const c = b.dataset.confirm && CONFIRMS[b.dataset.confirm];
      if (c) {
        askConfirm(c[0], c[1], c[2], () => command(b.dataset.cmd, args));
        S.confirm.button = b.id;
      } else command(b.dataset.cmd, args);
    });
  }
  $("confirm-ok").addEventListener("click", () => { const c = S.confirm; closeConfirm(); if (c) c.action(); });
  $("confirm-cancel").addEventListener("click", closeConfirm);
  const en = $("btn-enable");
  en.addEventListener("pointerdown", startHold);
  for (const evn of ["pointerup", "pointercancel", "pointerleave"]) en.addEventListener(evn, () => cancelHold(true));
  en.addEventListener("keydown", (ev) => { if ((ev.key === " " || ev.key === "Enter") && !ev.repeat) startHold(ev); });
  en.addEventListener("keyup", (ev) => { if (ev.key === " " || ev.key === "Enter") cancelHold(true); });
  en.addEventListener("contextmenu", (ev) => ev.preventDefault());
  $("btn-ack-all").addEventListener("click", () => command("acknowledge", { code: null, source: null }));
  $("boom-select").addEventListener("change", () => {   // the panel and the 2D views follow
    stopJog();
    S.trend = [];   // the trend is of one boom's joints
    if (S.status) render(S.status);
  });
  $("btn-move-hole").addEventListener("click", () => {
    const h = S.status && S.status.selected_hole;
    const bs = $("boom-select");
    const args = { hole_id: h, mode: "sequenced" };
    if (!bs.hidden && bs.value !== "") args.boom = parseInt(bs.value, 10);
    if (h) command("move_to_hole", args, { hole: h });
  });
  for (const b of document.querySelectorAll(".seg-btn")) {
    b.addEventListener("click", () => {
      S.jogScale = parseFloat(b.dataset.scale);
      for (const o of document.querySelectorAll(".seg-btn")) o.classList.toggle("on", o === b);
    });
  }
  for (const b of document.querySelectorAll(".tab")) b.addEventListener("click", () => showTab(b.dataset.tab));
  $("alarms").addEventListener("click", (ev) => {
    const b = ev.target.closest("button[data-code]");
    if (!b || b.disabled) return;
    const args = { code: b.dataset.code, source: b.dataset.source || null };
    if (b.dataset.boom) args.boom = parseInt(b.dataset.boom, 10);
    command("acknowledge", args);
  });
  const select = (hid) => { if (hid && !whyDisabled("select_hole", controlInfo())) command("select_hole", { hole_id: hid }); };
  $("face-holes").addEventListener("click", (ev) => { const g = ev.target.closest(".hole"); if (g) select(g.dataset.hole); });
  $("holes-body").addEventListener("click", (ev) => { const r = ev.target.closest("tr[data-hole]"); if (r) select(r.dataset.hole); });
  $("mwd-body").addEventListener("click", (ev) => { const r = ev.target.closest("tr[data-hole]"); if (r) showMwdHole(r.dataset.hole); });
  $("login-btn").addEventListener("click", () => openLogin());
  $("login-form").addEventListener("submit", () => useToken($("login-token").value.trim()));
  $("login-cancel").addEventListener("click", () => $("login").close());
  window.addEventListener("hashchange", () => { const t = tokenFromFragment(); if (t !== undefined) useToken(t); });
  // a jog or a hold never outlives the page's attention
  const away = () => { stopJog(); cancelHold(); };
  window.addEventListener("blur", away);
  document.addEventListener("visibilitychange", () => { if (document.hidden) away(); });
  window.addEventListener("pagehide", away);
}

function buildJoints(names) {
  const box = $("joints");
  box.textContent = "";
  if (!S.trendJoint || !names.includes(S.trendJoint)) S.trendJoint = names.includes("extension") ? "extension" : names[0] || null;
  for (const name of names) {
    const row = document.createElement("div");
    row.className = "joint";
    row.dataset.name = name;
    row.dataset.trend = name === S.trendJoint ? "true" : "false";
    row.innerHTML =
      `<div class="jsel" role="button" tabindex="0" title="show this joint in the trend"><div class="name"><span class="jn"></span><span class="mode">–</span><span class="fault"></span></div>` +
      `<div class="vals"><b class="pos">–</b> → <span class="tgt">–</span>  <span class="valve">–</span></div>` +
      `<div class="vals">A <span class="pa">–</span> / B <span class="pb">–</span> MPa</div></div>` +
      `<button type="button" class="btn jog" data-dir="-1" aria-label="jog ${name} minus">−</button>` +
      `<button type="button" class="btn jog" data-dir="1" aria-label="jog ${name} plus">+</button>`;
    row.querySelector(".jn").textContent = name.replace(/_/g, " ");
    row.querySelector(".jsel").addEventListener("click", () => setTrendJoint(name));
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
  el.dataset.stale = "false";
}

// Every 250 ms: is the status stale (> STALE_MS old)? Is the open socket dead (> DEAD_MS)?
function watchdog() {
  const age = performance.now() - S.lastStatusMs;
  const stale = S.wsReady && age > S.staleMs;
  if (stale !== S.stale) {
    S.stale = stale;
    if (stale) { setConn("stale", "alarm"); cancelHold(); stopJog(); }
    else if (S.wsReady) setConn("online", "normal");
    refreshControls();
  }
  if (S.wsReady && age > Math.max(DEAD_MS, 2 * S.staleMs)) {   // a frozen server keeps its socket open: start afresh
    dropSocket("no status");
    lostLink();
    scheduleReconnect();
  }
  const el = $("latency");
  if (!linkLive()) {
    const since = S.lastStatusMs ? (performance.now() - S.lastStatusMs) / 1000 : NaN;
    setText(el, num(since) && S.status ? `no status ${since.toFixed(1)} s` : "no status");
    el.dataset.level = "alarm";
    el.dataset.stale = "true";
    refreshBanner();
  }
  if (performance.now() - S.trendDrawnMs > 500) drawTrends();
}

// ---------------------------------------------------------------- rendering
function setText(el, text) { if (el.textContent !== text) el.textContent = text; }
function setAttr(el, k, v) { if (el.getAttribute(k) !== v) el.setAttribute(k, v); }

function render(d) {
  const stateEl = $("rig-state");
  const stateText = d.state === "active" ? "ACTIVE" : (d.state === "ready" ? "READY" : "SAFE STOP") + (d.state_reason ? " · " + d.state_reason : "");
  setText(stateEl, stateText);
  stateEl.title = stateText;
  stateEl.dataset.level = d.state === "safe_stop" ? "alarm" : d.state === "ready" ? "off" : "normal";
  stateEl.dataset.state = d.state;
  stateEl.dataset.long = stateText.length > 34 ? "true" : "false";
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
  const on = !!panel.enable;
  setText($("enable-state"), on ? "ENABLED" : "NOT ENABLED");
  setText($("enable-hint"), `hold ${HOLD_MS / 1000} s: switch ${on ? "off" : "on"}`);
  en.dataset.on = on ? "true" : "false";
  en.setAttribute("aria-label", `enabling device ${on ? "on" : "off"}; press and hold ${HOLD_MS / 1000} s to switch it ${on ? "off" : "on"}`);
  renderControl();
  renderBoomSelect(d);   // first: the joint panel and the 2D views follow the selected boom
  renderJoints(d);
  renderPump(d.pump || {});
  renderAlarms(d.alarms || []);
  renderBoom(d);
  if (window.jumboctl3D) window.jumboctl3D.update(d);
  renderHoles(d);
  renderMoveRound(d);
  if (S.tab === "holes") renderHolesTable(d);
  mwdLive(d);
  const sel = d.selected_hole || null;
  setText($("selected-hole"), sel || "none");
  setText($("selected-info"), sel ? holeInfo(d, sel) : "");
  $("btn-move-hole").textContent = sel ? "Move to hole " + sel : "Move to hole (tap a hole)";
  // a plan loaded elsewhere (another station, a script): fetch it
  const rp = d.round && d.round.plan_id;
  if (rp && (!S.plan || S.plan.plan_id !== rp) && performance.now() - S.planAsked > 2000) loadPlan();
  refreshControls();
}

// A carrier runtime (status.booms, 2 or more): the index of the boom selected (the boom the
// joint panel shows and jogs, "Move to hole" moves, the 2D views draw in full); null: one boom.
function selIndex(d) {
  const n = d && Array.isArray(d.booms) ? d.booms.length : 0;
  if (n < 2) return null;
  const i = parseInt($("boom-select").value, 10);
  return Number.isInteger(i) && i >= 0 && i < n ? i : 0;
}

// The selected boom's block of a status (joints, jog, boom points, state, operation): on a
// carrier status.booms[i], else the status itself (its top level is the one boom's).
function boomOf(d) {
  const i = selIndex(d);
  return i === null ? d : d.booms[i];
}

// A carrier runtime (status.booms): the boom selector, one option per boom.
function renderBoomSelect(d) {
  const el = $("boom-select");
  const booms = Array.isArray(d.booms) ? d.booms : [];
  el.hidden = booms.length < 2;
  const sig = booms.map((b) => b.name).join("|");
  if (el.dataset.sig === sig) return;
  el.dataset.sig = sig;
  el.textContent = "";
  booms.forEach((b, i) => {
    const o = document.createElement("option");
    o.value = String(i);
    o.textContent = `boom ${i}: ${b.name}`;
    el.appendChild(o);
  });
}

function holeInfo(d, hid) {
  const r = d.round || {};
  const st = (r.holes || {})[hid];
  const e = (r.collar_error_m || {})[hid];
  return "· " + (st || "–") + (num(e) ? " · " + fmt.mm(e) : "");
}

function renderJoints(d) {
  const i = selIndex(d);
  const b = boomOf(d);
  const jb = $("joints-boom");
  jb.hidden = i === null;
  setText(jb, i === null ? "" : `boom ${i}: ${b.name}`);
  $("joints").dataset.boom = i === null ? "" : String(i);
  const jog = b.jog || {};
  for (const j of b.joints || []) {
    let row = $("joints").querySelector(`.joint[data-name="${CSS.escape(j.name)}"]`);
    if (!row) { buildJoints((b.joints || []).map((x) => x.name)); row = $("joints").querySelector(`.joint[data-name="${CSS.escape(j.name)}"]`); }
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
  setText($("pump-reason"), p.reason || "");
  $("pump-reason").title = p.reason || "";
}

// ---------------------------------------------------------------- trends
function addTrend(tWall, d) {
  if (!num(tWall) || !d) return;
  const tr = S.trend;
  if (tr.length && tWall - tr[tr.length - 1].t < TREND_DT_S) return;
  const x = {};
  for (const j of boomOf(d).joints || []) if (num(j.x_m)) x[j.name] = j.x_m;
  tr.push({ t: tWall, p: d.pump && num(d.pump.p_supply_Pa) ? d.pump.p_supply_Pa : null, x });
  while (tr.length && tr[0].t < tWall - TREND_S - 5) tr.shift();
}

function setTrendJoint(name) {
  S.trendJoint = name;
  for (const r of $("joints").children) r.dataset.trend = r.dataset.name === name ? "true" : "false";
  drawTrends();
}

// One trace in a 100 x 100 view box over the last TREND_S s; returns [min, max, last] or null.
function drawTrace(svg, pick, minSpan) {
  const tr = S.trend;
  const line = svg.querySelector("polyline");
  if (!tr.length) { setAttr(line, "points", ""); return null; }
  const t1 = tr[tr.length - 1].t, t0 = t1 - TREND_S;
  let lo = Infinity, hi = -Infinity, last = null;
  const pts = [];
  for (const s of tr) {
    const v = pick(s);
    if (!num(v) || s.t < t0) continue;
    lo = Math.min(lo, v); hi = Math.max(hi, v); last = v;
    pts.push([s.t, v]);
  }
  if (!pts.length) { setAttr(line, "points", ""); return null; }
  const mid = (lo + hi) / 2, span = Math.max(hi - lo, minSpan);
  const a = mid - span * 0.55, b = mid + span * 0.55;
  setAttr(line, "points", pts.map(([t, v]) => `${((t - t0) / TREND_S * 100).toFixed(2)},${(100 - (v - a) / (b - a) * 100).toFixed(2)}`).join(" "));
  return [lo, hi, last];
}

function drawTrends() {
  S.trendDrawnMs = performance.now();
  const p = drawTrace($("trend-p"), (s) => s.p, 0.5e6);
  setText($("trend-p-range"), p ? `${fmt.MPa(p[2])} MPa (${fmt.MPa(p[0])}–${fmt.MPa(p[1])})` : "–");
  const name = S.trendJoint;
  const unit = S.units[name] || "m";
  setText($("trend-j-name"), name ? name.replace(/_/g, " ") + ", last 60 s" : "joint");
  const j = name ? drawTrace($("trend-j"), (s) => s.x[name], unit === "rad" ? 0.01 : 0.005) : null;
  setText($("trend-j-range"), j ? `${fmt.pos(j[2], unit)} (${fmt.pos(j[0], unit)}–${fmt.pos(j[1], unit)})` : "–");
}

// ---------------------------------------------------------------- alarms
const PRIO_RANK = { CRITICAL: 1, HIGH: 2, MEDIUM: 3, LOW: 4 };
const STATE_RANK = { UNACK: 0, RTN_UNACK: 1, ACKED: 2, SHELVED: 3, OUT_OF_SERVICE: 4, NORMAL: 5 };

function renderAlarms(list) {
  const rows = list.filter((a) => a.state !== "NORMAL");
  rows.sort((a, b) => (STATE_RANK[a.state] - STATE_RANK[b.state]) ||
    ((PRIO_RANK[a.priority] || 9) - (PRIO_RANK[b.priority] || 9)) || ((a.t_active_s || 0) - (b.t_active_s || 0)));
  const ci = controlInfo();
  const why = whyDisabled("acknowledge", ci);
  const sig = JSON.stringify(rows.map((a) => [a.code, a.source, a.boom, a.state, a.priority, a.first_out, a.text, a.t_active_s])) + why;
  const cnt = $("alarm-count");
  const unack = rows.filter((a) => a.state === "UNACK" || a.state === "RTN_UNACK").length;
  setText(cnt, unack ? `${rows.length} · ${unack} unack` : String(rows.length));
  cnt.dataset.level = unack ? "alarm" : "none";
  if (sig === S.alarmSig) return;
  S.alarmSig = sig;
  const ol = $("alarms");
  ol.textContent = "";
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
    const tm = document.createElement("span");
    tm.className = "time";
    tm.textContent = rigClock(a.t_active_s);
    tm.title = num(a.t_active_s) ? `active since ${tm.textContent} (rig time ${a.t_active_s.toFixed(1)} s)` : "";
    top.append(tm, pr, stt);
    if (a.first_out) { const fo = document.createElement("span"); fo.className = "fo"; fo.textContent = "1ST OUT"; top.append(fo); }
    const src = document.createElement("span");
    src.className = "src";
    src.textContent = (a.boom && a.boom !== a.source ? a.boom + " · " : "") + (a.source || "");   // a carrier: the boom too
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
    // a carrier's alarm names its boom: the Ack acknowledges it on that boom only
    const bi = a.boom && S.status && Array.isArray(S.status.booms) ? S.status.booms.findIndex((x) => x.name === a.boom) : -1;
    b.dataset.boom = bi >= 0 ? String(bi) : "";
    b.disabled = !!why || !(a.state === "UNACK" || a.state === "RTN_UNACK");
    b.title = why;
    b.setAttribute("aria-label", `acknowledge ${a.code} ${a.source}`);
    li.append(left, b);
    ol.append(li);
  }
}

// ---------------------------------------------------------------- move and round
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
  ml.title = text;
  ml.dataset.level = level;
  ml.dataset.moveState = mv ? mv.state : "none";
  const rl = $("round-line");
  const rp = $("round-progress");
  const r = d.round;
  if (!r) {
    setText(rl, "round: no drill plan loaded");
    rl.dataset.level = "none"; rl.dataset.state = "none";
    setText(rp, "–");
    $("round-bar-drilled").style.width = "0"; $("round-bar-skipped").style.width = "0";
    return;
  }
  const c = r.counts || {};
  const total = Object.values(c).reduce((s, v) => s + (num(v) ? v : 0), 0);
  const done = num(r.done) ? r.done : (c.drilled || 0) + (c.skipped || 0);
  const left = num(r.left) ? r.left : total - done;
  const cur = r.current ? ` · hole ${r.current} (${(r.holes || {})[r.current] || "–"})` : "";
  const line = `round: ${r.state}${cur}` + (r.reason ? " · " + r.reason : "");
  setText(rl, line);
  rl.title = line;
  rl.dataset.level = r.state === "aborted" || r.state === "paused" ? "warn" : "none";
  rl.dataset.state = r.state;
  const el = num(r.t_elapsed_s) ? r.t_elapsed_s : r.t_round_s;
  const parts = [`${done} of ${total} done` + (c.skipped ? ` (${c.skipped} skipped)` : ""), `${left} left`];
  if (num(el) && r.state !== "prepared") parts.push("elapsed " + fmt.dur(el));
  if (num(r.eta_s)) parts.push(r.eta_s > 0 ? "≈ " + fmt.dur(r.eta_s) + " to go" : "finished");
  else if (r.state === "running" || r.state === "paused") parts.push("time to go: after the first hole");
  if (r.next_hole) parts.push("next " + r.next_hole);
  const ptxt = parts.join(" · ");
  setText(rp, ptxt);
  rp.title = ptxt + " (times: the round clock, s of rig time)";
  rp.dataset.done = String(done);
  rp.dataset.left = String(left);
  $("round-bar-drilled").style.width = total ? ((c.drilled || 0) / total * 100).toFixed(1) + "%" : "0";
  $("round-bar-skipped").style.width = total ? ((c.skipped || 0) / total * 100).toFixed(1) + "%" : "0";
}

// ---------------------------------------------------------------- tabs: holes, history
function showTab(tab) {
  S.tab = tab;
  for (const b of document.querySelectorAll(".tab")) {
    const on = b.dataset.tab === tab;
    b.classList.toggle("on", on);
    b.setAttribute("aria-selected", on ? "true" : "false");
  }
  for (const p of ["face", "3d", "holes", "history", "mwd"]) $("pane-" + p).hidden = p !== tab;
  if (window.jumboctl3D) window.jumboctl3D.show(tab === "3d");   // view3d.js (a module)
  clearInterval(S.historyTimer);
  S.historyTimer = 0;
  if (tab === "face" && S.faceStale && S.plan) { buildFace(S.plan); if (S.status) renderHoles(S.status); }
  if (tab === "holes") { S.holesSig = ""; renderHolesTable(S.status || {}); }
  if (tab === "history") { loadHistory(); S.historyTimer = setInterval(loadHistory, HISTORY_MS); }
  if (tab === "mwd") { S.mwdSeq = -1; if (S.status) renderMwd(S.status); }
}

// ---------------------------------------------------------------- measure while drilling
// The live strip: the snapshot's `drilling` values (the hole being drilled) kept for 60 s of
// rig time; the MWD tab: GET /mwd when the snapshot's mwd_seq changes, GET /mwd/{hole} on a tap.
const MWD_SPAN_S = 60;
const MWD_COLORS = { penetration_rate_m_s: "#0047b3", feed_pressure_Pa: "#2a7d2a", percussion_pressure_Pa: "#c8102e", rotation_pressure_Pa: "#7a4fb3" };
// the live strip's full scales: 5 m/min (penetration rate), 250 bar (the pressures)
const MWD_SCALE = { penetration_rate_m_s: 5 / 60, feed_pressure_Pa: 250e5, percussion_pressure_Pa: 250e5, rotation_pressure_Pa: 250e5 };
const PHASE_NAMES = ["idle", "collaring", "drilling", "anti-jam retract", "re-feed", "retract", "stuck bit", "stopped on fault"];

function mwdLive(d) {
  const v = d.drilling || null;
  const box = $("mwd-live");
  if (!S.mwdLive) S.mwdLive = [];
  const buf = S.mwdLive;
  if (v && num(v.t_s)) {
    if (!buf.length || v.t_s > buf[buf.length - 1].t_s) buf.push(v);
    if (buf.length && v.t_s < buf[buf.length - 1].t_s) buf.length = 0;   // a new hole
    while (buf.length && buf[0].t_s < v.t_s - MWD_SPAN_S) buf.shift();
  }
  box.dataset.on = v ? "true" : "false";
  const hole = d.round && d.round.current;
  setText($("mwd-live-line"), v
    ? `MWD ${hole || ""}: ${PHASE_NAMES[v.phase] || v.phase} · depth ${v.depth_m.toFixed(2)} m · ${(v.penetration_rate_m_s * 60).toFixed(2)} m/min · feed ${mwdBar(v.feed_pressure_Pa)} · perc. ${mwdBar(v.percussion_pressure_Pa)} · rot. ${mwdBar(v.rotation_pressure_Pa)}`
    : "MWD: not drilling");
  if (v) drawStrip($("mwd-strip"), buf);
  if (S.tab === "mwd") renderMwd(d);
}

function mwdBar(p) { return num(p) ? (p / 1e5).toFixed(0) + " bar" : "–"; }

function drawStrip(cv, buf) {
  const g = cv.getContext("2d");
  const W = cv.width, H = cv.height;
  g.clearRect(0, 0, W, H);
  if (buf.length < 2) return;
  const t1 = buf[buf.length - 1].t_s, t0 = t1 - MWD_SPAN_S;
  for (const [k, col] of Object.entries(MWD_COLORS)) {
    const hi = MWD_SCALE[k];
    g.strokeStyle = col;
    g.lineWidth = 1.5;
    g.beginPath();
    let first = true;
    for (const r of buf) {
      if (!num(r[k])) { first = true; continue; }
      const x = (r.t_s - t0) / MWD_SPAN_S * W, y = H - 2 - Math.min(1, Math.max(0, r[k]) / hi) * (H - 4);
      if (first) g.moveTo(x, y); else g.lineTo(x, y);
      first = false;
    }
    g.stroke();
  }
}

async function renderMwd(d) {
  const seq = d.mwd_seq || 0;
  if (seq === S.mwdSeq || S.mwdBusy) return;
  S.mwdBusy = true;
  try {
    const r = await api("/mwd");
    const st = $("mwd-state");
    if (!r.ok) { setText(st, "MWD not available: " + detailText(r.data)); st.dataset.level = "warn"; return; }
    S.mwdSeq = seq;
    st.dataset.level = "none";
    const holes = (r.data && r.data.holes) || [];
    setText(st, holes.length ? `${holes.length} holes drilled with MWD · round ${r.data.round_id} · tap a hole` : "no hole drilled in this round");
    const body = $("mwd-body");
    body.textContent = "";
    for (const h of holes) {
      const tr = document.createElement("tr");
      tr.dataset.hole = h.hole_id;
      if (h.hole_id === S.mwdHole) tr.dataset.chosen = "true";
      const pr = num(h.penetration_rate_mean_m_s) ? (h.penetration_rate_mean_m_s * 60).toFixed(2) + " m/min" : "–";
      const cells = [h.hole_id, num(h.depth_max_m) ? h.depth_max_m.toFixed(2) + " m" : "–", pr, (h.rate_hz || 0).toFixed(0) + " Hz"];
      cells.forEach((t, k) => { const td = document.createElement("td"); td.textContent = t; if (k) td.className = "r"; tr.append(td); });
      body.append(tr);
    }
  } finally { S.mwdBusy = false; }
}

async function showMwdHole(hid) {
  S.mwdHole = hid;
  for (const tr of $("mwd-body").querySelectorAll("tr")) tr.dataset.chosen = tr.dataset.hole === hid ? "true" : "false";
  const r = await api("/mwd/" + encodeURIComponent(hid));
  const cv = $("mwd-hole");
  const g = cv.getContext("2d");
  g.clearRect(0, 0, cv.width, cv.height);
  if (!r.ok || !r.data) { g.fillText("MWD of " + hid + " not available", 10, 20); cv.dataset.hole = ""; return; }
  const c = r.data.columns;
  const idx = c.depth_m.map((_, i) => i).filter((i) => [1, 2, 4].includes(c.phase[i]));   // the bit advancing
  const dmax = Math.max(...idx.map((i) => c.depth_m[i]), 0.1);
  const W = cv.width, H = cv.height, top = 18, bot = H - 4;
  g.font = "11px sans-serif";
  g.fillStyle = "#0d0d0d";
  g.fillText(`${hid}: ${r.data.columns.t_s.length} samples at ${r.data.rate_hz.toFixed(1)} Hz · depth down, 0-${dmax.toFixed(1)} m`, 4, 12);
  const series = Object.entries(MWD_COLORS).filter(([k]) => idx.some((i) => num(c[k][i])));   // what was measured
  let lane = 0;
  for (const [k, col] of series) {
    const vals = idx.map((i) => c[k][i]).filter(num);
    const hi = Math.max(...vals, 1e-9), x0 = lane * W / series.length, w = W / series.length - 8;
    g.fillStyle = col;
    g.fillText(k === "penetration_rate_m_s" ? `0-${(hi * 60).toFixed(1)} m/min` : `${k.split("_")[0].slice(0, 4)}. 0-${(hi / 1e5).toFixed(0)} bar`, x0 + 2, top + 10);
    for (const i of idx) {
      const v = c[k][i];
      if (!num(v)) continue;
      g.fillRect(x0 + Math.max(0, v) / hi * w, top + 14 + c.depth_m[i] / dmax * (bot - top - 14), 1.5, 1.5);
    }
    lane += 1;
  }
  cv.dataset.hole = hid;
}


function renderHolesTable(d) {
  const plan = S.plan;
  const r = d.round || null;
  const body = $("holes-body");
  const sum = $("holes-summary");
  if (!plan || !(plan.holes || []).length) { body.textContent = ""; setText(sum, "no drill plan loaded"); return; }
  const states = (r && r.holes) || {};
  const errs = (r && r.collar_error_m) || {};
  const order = (plan.order || []).slice();
  for (const h of plan.holes) if (!order.includes(h.hole_id)) order.push(h.hole_id);
  const sig = JSON.stringify([order, states, errs, d.selected_hole || null]);
  if (sig === S.holesSig) return;
  S.holesSig = sig;
  body.textContent = "";
  const ev = [];
  order.forEach((hid, i) => {
    const h = S.holeIndex.get(hid) || {};
    const tr = document.createElement("tr");
    tr.dataset.hole = hid;
    tr.dataset.state = states[hid] || "planned";
    if (hid === d.selected_hole) tr.dataset.selected = "true";
    const e = errs[hid];
    if (num(e)) ev.push(e);
    const cells = [String(i + 1), hid, h.type || "", (states[hid] || "planned") + (h.reachable === false ? " (unreachable)" : ""), num(e) ? fmt.mm(e) : "–"];
    cells.forEach((t, k) => { const td = document.createElement("td"); td.textContent = t; if (k === 4) td.className = "r"; tr.append(td); });
    body.append(tr);
  });
  const done = r ? (r.counts || {}).drilled || 0 : 0;
  setText(sum, ev.length
    ? `${done} drilled · collar error mean ${fmt.mm(ev.reduce((s, v) => s + v, 0) / ev.length)}, max ${fmt.mm(Math.max(...ev))} (face plane)`
    : r ? `${done} drilled · no collar error yet` : "round not prepared");
}

async function loadHistory() {
  if (S.tab !== "history") return;
  const st = $("history-state");
  if (!S.role) { setText(st, "no access"); return; }
  const r = await api("/log?limit=200");
  if (S.tab !== "history") return;
  if (!r.ok) { setText(st, "history not available: " + (r.status ? `HTTP ${r.status} ` : "") + detailText(r.data)); st.dataset.level = "warn"; return; }
  const rec = ((r.data && r.data.records) || []).slice().sort((a, b) => (b.t_s || 0) - (a.t_s || 0));   // newest first
  st.dataset.level = "none";
  setText(st, `${rec.length} newest events of this run · ${fmt.clock(new Date())}`);
  const body = $("history-body");
  body.textContent = "";
  for (const e of rec) {
    const tr = document.createElement("tr");
    tr.dataset.kind = e.kind || "";
    for (const t of [rigClock(e.t_s), e.kind || "", e.source || "", e.text || ""]) {
      const td = document.createElement("td"); td.textContent = t; tr.append(td);
    }
    body.append(tr);
  }
}

// ---------------------------------------------------------------- plan and views
function setPlan(plan) {
  S.plan = plan;
  S.holeIndex = new Map();
  for (const h of plan.holes || []) S.holeIndex.set(h.hole_id, h);
  setText($("plan-id"), plan.plan_id ? "· " + plan.plan_id : "");
  S.faceMap = fitFaceMap(plan.holes || []);
  buildFace(plan);
  S.holesSig = "";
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
  S.faceStale = !(rect.width > 0);   // built while hidden (another tab): rebuilt when shown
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
    el.dataset.title = title.textContent;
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

// The 2D views: the selected boom (one boom: the boom) in full, with its feed line and bit; on a
// carrier every other boom as a grey line (its neighbours are what the operator keeps clear of),
// all in boom 0's base frame (the plan view's).
function renderBoom(d) {
  const boom = boomOf(d).boom;
  if (!boom || !Array.isArray(boom.points_base_m)) return;
  const P = boom.points_base_m;
  const sel = selIndex(d);
  const others = sel === null ? [] : d.booms.map((b, i) => [i, b]).filter(([i, b]) => i !== sel && b.boom && Array.isArray(b.boom.points_base_m));
  const faceX = S.plan ? S.plan.face_x_base_m : undefined;
  for (const [key, ax] of [["side", 2], ["top", 1]]) {
    const svg = $(key + "-view");
    const pts = P.map((p) => [p[0], p[ax]]);
    const opts = others.map(([i, b]) => [i, b.boom.points_base_m.map((p) => [p[0], p[ax]])]);
    const b = fitView(key, svg, pts.concat(...opts.map(([, q]) => q)), faceX, ax);
    const g = $(key + "-others");
    const sig = opts.map(([i]) => i).join(",");
    if (g.dataset.sig !== sig) {
      g.dataset.sig = sig;
      g.textContent = "";
      for (const [i] of opts) {
        const pl = document.createElementNS("http://www.w3.org/2000/svg", "polyline");
        pl.setAttribute("class", "boom other");
        pl.dataset.boom = String(i);
        g.appendChild(pl);
      }
    }
    opts.forEach(([, q], k) => setAttr(g.children[k], "points", q.map(([x, y]) => `${x.toFixed(4)},${(-y).toFixed(4)}`).join(" ")));
    $("boom-" + key).dataset.boom = sel === null ? "" : String(sel);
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
  const errs = (d.round && d.round.collar_error_m) || {};
  const sel = d.selected_hole || null;
  const bb = boomOf(d).boom;   // the selected boom's collar (a carrier) or the boom's
  const collar = bb && bb.collar_base_m;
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
    const e = errs[id];
    setText(el.firstChild, el.dataset.title + (states[id] ? " · " + states[id] : "") + (num(e) ? " · collar error " + fmt.mm(e) : ""));
    const label = el.querySelector(".label");
    setText(label, id === sel || reached ? id : "");
  }
  for (const gid of ["side-holes", "top-holes"]) {
    for (const c of $(gid).children) c.classList.toggle("sel", c.dataset.hole === sel);
  }
  const aim = aimOnFace(boomOf(d).boom);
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
