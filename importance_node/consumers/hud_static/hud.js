// Driver HUD: draws the estimator's ticks pushed by the hud node over a WebSocket.
// Ego-centred view (x forward = up, y left = left), objects coloured green -> red by
// importance, the important ones labelled with cause and time to conflict, the ego plan,
// the alert as a banner. Reconnects by itself; "no data" when the stream is stale.
// A number the node could not make sense of arrives as null and shows as unknown ("?");
// objects without a position are listed but not drawn.
// Timing: window.hud.ticks holds one record per tick received, wall-clock times [ms] on
// this machine's clock (the hud bench publishes with header stamp = publish time):
// [stamp, hud node callback, hud node sent, page onmessage, drawn, own frame (1/0)].
// "drawn" = the end of the requestAnimationFrame callback that painted it or, for a tick
// superseded by a newer one before its frame came (own frame 0), of the frame that painted
// the newer one (then it was out of date).
"use strict";

const TICK_RECORDS = 20000;
const hud = {
  ticks: [], frames: 0, received: 0, superseded: 0, connects: 0,
  staleTimeout: 0.5, viewRange: 40, maxLabels: 5, last: null, lastAt: 0, serverStale: true,
};
window.hud = hud;

const canvas = document.getElementById("view");
const ctx = canvas.getContext("2d");
const statusEl = document.getElementById("status");
const bannerEl = document.getElementById("banner");
const nodataEl = document.getElementById("nodata");
const topEl = document.getElementById("top");
const metaEl = document.getElementById("meta");
let pending = null;
let waiting = [];  // ticks received since the last frame (the newest is drawn)
let scheduled = false;

function nowMs() { return performance.timeOrigin + performance.now(); }

function colour(importance, important) {
  const v = Math.min(Math.max(importance || 0, 0), 1);
  const a = important ? 0.95 : 0.45;
  return `rgba(${Math.round(255 * v)}, ${Math.round(255 * (1 - v))}, 0, ${a})`;
}

function ttcText(ttc) { return ttc === null ? "" : `, TTC ${ttc.toFixed(1)} s`; }

// A coasted track (missing from the object list for a moment): say it is predicted.
function unseenText(o) { return o.unseen_words ? `, ${o.unseen_words}` : ""; }

function importanceText(v) { return v === null ? "?" : v.toFixed(2); }

function placed(o) { return o.x !== null && o.y !== null; }

function setStatus(kind, text) {
  statusEl.className = kind;
  statusEl.textContent = text;
  nodataEl.classList.toggle("shown", kind !== "live");
  if (kind !== "live") { nodataEl.textContent = "no data"; }
}

function drawScene(frame) {
  const w = canvas.width, h = canvas.height;
  const scale = (Math.min(w, h) / 2) / hud.viewRange;
  // ego frame (x forward, y left) -> canvas (right, down), ego at the centre
  const px = (x, y) => [w / 2 - y * scale, h / 2 - x * scale];
  ctx.clearRect(0, 0, w, h);
  ctx.strokeStyle = "#333";
  for (let r = 10; r <= hud.viewRange; r += 10) {
    ctx.beginPath(); ctx.arc(w / 2, h / 2, r * scale, 0, 2 * Math.PI); ctx.stroke();
  }
  if (frame.plan.length) {
    ctx.strokeStyle = "#3a8cff"; ctx.lineWidth = 3; ctx.beginPath();
    ctx.moveTo(...px(0, 0));
    for (const [x, y] of frame.plan) { ctx.lineTo(...px(x, y)); }
    ctx.stroke(); ctx.lineWidth = 1;
  }
  ctx.fillStyle = "#3a8cff";
  ctx.fillRect(w / 2 - 0.9 * scale, h / 2 - 2.3 * scale, 1.8 * scale, 4.6 * scale);
  for (const o of frame.objects) {
    if (!placed(o)) { continue; }
    const [cx, cy] = px(o.x, o.y);
    ctx.save(); ctx.translate(cx, cy); ctx.rotate(-o.yaw);
    ctx.fillStyle = colour(o.importance, o.important);
    const l = Math.max(o.length ?? 0, 0.4) * scale, wd = Math.max(o.width ?? 0, 0.4) * scale;
    ctx.fillRect(-wd / 2, -l / 2, wd, l);
    ctx.restore();
  }
  ctx.font = "13px sans-serif";
  for (const o of frame.labelled.filter(placed)) {
    // Labelled objects beyond the view are pinned to its edge, with their distance.
    const r = Math.hypot(o.x, o.y);
    const k = r > hud.viewRange * 0.95 ? hud.viewRange * 0.95 / r : 1;
    const [cx, cy] = px(o.x * k, o.y * k);
    let text = `${o.class_words} ${o.id}: ${o.cause_words}${ttcText(o.ttc)}${unseenText(o)}`;
    if (k < 1) {
      text += ` (${r.toFixed(0)} m)`;
      ctx.fillStyle = colour(o.importance, true);
      ctx.beginPath(); ctx.arc(cx, cy, 6, 0, 2 * Math.PI); ctx.fill();
    }
    ctx.fillStyle = "#fff";
    const width = ctx.measureText(text).width;
    const tx = cx + 8 + width > w ? cx - 8 - width : cx + 8;
    ctx.fillText(text, Math.max(tx, 2), Math.min(Math.max(cy - 8, 14), h - 4));
  }
}

function drawSide(frame) {
  topEl.replaceChildren(...frame.labelled.map((o) => {
    const li = document.createElement("li");
    li.dataset.id = o.id;
    li.dataset.cause = o.cause_name;
    li.textContent = `${o.class_words} ${o.id} (${importanceText(o.importance)}): ` +
      `${o.cause_words}${ttcText(o.ttc)}${unseenText(o)}`;
    return li;
  }));
  const a = frame.alert;
  const level = a ? a.level : 0;
  bannerEl.className = `level-${level}`;
  bannerEl.dataset.level = String(level);
  bannerEl.textContent = a && level > 0 ? a.text : "";
  const unplaced = frame.unplaced ? ` (${frame.unplaced} without a position)` : "";
  metaEl.textContent = `tick ${frame.seq} · ${frame.objects.length} objects${unplaced} · ` +
    `${frame.frame_id}`;
}

function draw() {
  scheduled = false;
  const frame = pending;
  pending = null;
  if (!frame) { return; }
  drawScene(frame);
  drawSide(frame);
  hud.frames += 1;
  const drawn = nowMs();
  for (const f of waiting) {
    hud.ticks.push([f.stamp_ms, f.received_ms, f.sent_ms, f.page_ms, drawn, f === frame ? 1 : 0]);
  }
  waiting = [];
  if (hud.ticks.length > TICK_RECORDS) { hud.ticks.splice(0, hud.ticks.length - TICK_RECORDS); }
}

function onTick(frame) {
  hud.received += 1;
  frame.page_ms = nowMs();
  hud.last = frame;
  hud.lastAt = nowMs();
  hud.serverStale = false;
  if (pending) { hud.superseded += 1; }  // only the newest is drawn at the next frame
  pending = frame;
  waiting.push(frame);
  setStatus("live", "live");
  if (!scheduled) { scheduled = true; requestAnimationFrame(draw); }
}

function onMessage(event) {
  const msg = JSON.parse(event.data);
  if (msg.type === "hello") {
    hud.staleTimeout = msg.stale_timeout; hud.viewRange = msg.view_range;
    hud.maxLabels = msg.max_labels;
  } else if (msg.type === "tick") {
    onTick(msg);
  } else if (msg.type === "alert" && hud.last) {
    hud.last.alert = msg.alert;
    drawSide(hud.last);
  } else if (msg.type === "plan" && hud.last) {
    hud.last.plan = msg.plan;
    drawScene(hud.last);
  } else if (msg.type === "stale") {
    hud.serverStale = true;
    setStatus("nodata", "no data");
  }
}

// The token of the page's URL (when the HUD needs one) goes on to its WebSocket.
const token = new URLSearchParams(location.search).get("token");
const wsUrl = `ws://${location.host}/ws` + (token ? `?token=${encodeURIComponent(token)}` : "");

function connect() {
  const ws = new WebSocket(wsUrl);
  ws.onopen = () => { hud.connects += 1; };
  ws.onmessage = onMessage;
  ws.onclose = () => {
    setStatus("connecting", "no data (reconnecting)");
    setTimeout(connect, 500);
  };
  ws.onerror = () => ws.close();
}

// The stream is stale when no tick came for stale_timeout, whatever the server says.
setInterval(() => {
  const silent = (nowMs() - hud.lastAt) / 1000 > hud.staleTimeout;
  if (statusEl.className === "live" && (silent || hud.serverStale)) {
    setStatus("nodata", "no data");
  }
}, 100);

setStatus("connecting", "no data (connecting)");
connect();
