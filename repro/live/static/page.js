// One person's page of `repro serve`: her pair as an animated top view, her choice posted back.
// The server pushes what the page shows (server-sent events from /user/<u>/events); no physics
// runs here: each robot replays the path the server recorded, in the arena drawn to scale.
"use strict";

const user = Number(location.pathname.split("/").filter(Boolean)[1]);
const base = `/user/${user}`;
const PLAY_MS = 8000;  // one pass of a path (T steps)
const HOLD_MS = 1200;  // the pause at its end before the next pass
const COLOURS = ["#1f5fbf", "#c8641e"];
const $ = (id) => document.getElementById(id);
const buttons = [$("choose-0"), $("choose-1")];

let view = null;       // what the server last said
let shown = null;      // the pair on the canvases, kept while she waits
let order = [0, 1];    // which robot of the pair is drawn left (A) and right (B)
let started = 0;       // when the current pair's animation started
let waitingSince = null;

function say(text) { $("status").textContent = text; }

function waitText() {
  if (view.answers === 0) return "Waiting for your first pair: the server is evaluating " +
    "its first generation of robots.";
  const seconds = Math.round((performance.now() - waitingSince) / 1000);
  return `Your answer is in. The next pair is ready as soon as the server has read it (it ` +
    `reads answers between generations): waiting ${seconds} s.`;
}

function render(next) {
  view = next;
  $("who").textContent = `user ${next.user} · condition ${next.condition}`;
  $("count").textContent = next.answers;
  document.body.className = next.status;
  if (next.status === "choose") {
    if (!shown || next.pair.number !== shown.number) {
      shown = next.pair;
      order = Math.random() < 0.5 ? [0, 1] : [1, 0];
      started = performance.now();
      $("notice").textContent = "";
    }
    document.body.dataset.pair = shown.number;
    say(shown.number > 1 ? `The next pair is ready: pair ${shown.number}. Which robot do you ` +
      `prefer?` : "Pair 1: which robot do you prefer?");
    buttons.forEach((b, side) => {
      b.disabled = false;
      b.dataset.winner = shown.robots[order[side]].id;
    });
    waitingSince = null;
    return;
  }
  buttons.forEach((b) => { b.disabled = true; });
  if (next.status === "ended") {
    say(`The run has ended: ${next.note}. Thank you.`);
    events.close();
  } else {
    waitingSince = waitingSince ?? performance.now();
    say(waitText());
  }
}

async function choose(side) {
  if (!view || view.status !== "choose") return;
  buttons.forEach((b) => { b.disabled = true; });
  const answer = {pair: shown.number, winner: Number(buttons[side].dataset.winner)};
  try {
    const response = await fetch(`${base}/answer`, {
      method: "POST", headers: {"Content-Type": "application/json"},
      body: JSON.stringify(answer)});
    const body = await response.json();
    if (response.ok) {
      $("count").textContent = body.answers;
    } else {
      $("notice").textContent = `Not taken: ${body.error}.`;
      render(view);
    }
  } catch (err) {
    $("notice").textContent = "The server could not be reached; try again.";
    render(view);
  }
}

function bounds(arena, paths) {
  const box = {x0: Infinity, x1: -Infinity, y0: Infinity, y1: -Infinity};
  const add = (x, y) => {
    box.x0 = Math.min(box.x0, x); box.x1 = Math.max(box.x1, x);
    box.y0 = Math.min(box.y0, y); box.y1 = Math.max(box.y1, y);
  };
  const b = arena.barrier, l = arena.light, half = arena.body.width / 2;
  add(-b.width / 2, b.y); add(b.width / 2, b.y + b.thickness);
  add(l.x - l.size / 2, l.y - l.size / 2); add(l.x + l.size / 2, l.y + l.size / 2);
  for (const p of [arena.goal, arena.start]) { add(p.x - half, p.y - half); add(p.x + half, p.y + half); }
  for (const path of paths) for (const [x, y] of path) add(x, y);
  return {x0: box.x0 - 1, x1: box.x1 + 1, y0: box.y0 - 1, y1: box.y1 + 1};
}

function draw(canvas, arena, box, path, step, colour) {
  const ctx = canvas.getContext("2d"), W = canvas.width, H = canvas.height;
  const s = Math.min(W / (box.x1 - box.x0), H / (box.y1 - box.y0));
  const ox = (W - s * (box.x1 - box.x0)) / 2, oy = (H - s * (box.y1 - box.y0)) / 2;
  const px = (x) => ox + (x - box.x0) * s, py = (y) => H - oy - (y - box.y0) * s;
  ctx.clearRect(0, 0, W, H);
  ctx.strokeStyle = "#e2ddd2"; ctx.lineWidth = 1;
  for (let x = Math.ceil(box.x0); x <= box.x1; x++) line(ctx, px(x), py(box.y0), px(x), py(box.y1));
  for (let y = Math.ceil(box.y0); y <= box.y1; y++) line(ctx, px(box.x0), py(y), px(box.x1), py(y));
  const b = arena.barrier, l = arena.light, g = arena.goal, st = arena.start;
  ctx.fillStyle = "#777";
  ctx.fillRect(px(-b.width / 2), py(b.y + b.thickness), b.width * s, b.thickness * s);
  ctx.fillStyle = "#f2c81b";
  ctx.fillRect(px(l.x - l.size / 2), py(l.y + l.size / 2), l.size * s, l.size * s);
  ctx.setLineDash([4, 4]); ctx.strokeStyle = "#3a8a3a"; ctx.lineWidth = 2;
  ctx.strokeRect(px(g.x - arena.body.width / 2), py(g.y + arena.body.length / 2),
                 arena.body.width * s, arena.body.length * s);
  ctx.setLineDash([]); ctx.strokeStyle = "#333";
  line(ctx, px(st.x) - 6, py(st.y) - 6, px(st.x) + 6, py(st.y) + 6);
  line(ctx, px(st.x) - 6, py(st.y) + 6, px(st.x) + 6, py(st.y) - 6);
  if (!path) return;
  trace(ctx, path, path.length - 1, px, py, "rgba(0,0,0,0.15)");
  trace(ctx, path, step, px, py, colour);
  ctx.fillStyle = colour;
  ctx.beginPath();
  ctx.arc(px(path[step][0]), py(path[step][1]), arena.body.width / 2 * s, 0, 2 * Math.PI);
  ctx.fill();
}

function line(ctx, x0, y0, x1, y1) {
  ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
}

function trace(ctx, path, last, px, py, colour) {
  ctx.strokeStyle = colour; ctx.lineWidth = 2; ctx.beginPath();
  ctx.moveTo(px(path[0][0]), py(path[0][1]));
  for (let k = 1; k <= last; k++) ctx.lineTo(px(path[k][0]), py(path[k][1]));
  ctx.stroke();
}

function frame(now) {
  if (view) {
    const paths = shown ? shown.robots.map((r) => r.xy) : [];
    const box = bounds(view.arena, paths);
    const steps = paths.length ? paths[0].length : 1;
    const t = Math.max(0, now - started) % (PLAY_MS + HOLD_MS);  // a frame may predate it
    const step = Math.min(steps - 1, Math.floor(t / PLAY_MS * steps));
    [0, 1].forEach((side) => draw($(`canvas-${side}`), view.arena, box,
      shown ? paths[order[side]] : null, step, COLOURS[side]));
    if (view.status === "wait" && waitingSince !== null) say(waitText());
  }
  requestAnimationFrame(frame);
}

buttons.forEach((b, side) => b.addEventListener("click", () => choose(side)));
const LOST = "The connection to the server was lost; retrying…";
const RETRY_MS = [1000, 30000];  // the first reopening's wait, and the longest
let events = null;
let retryMs = RETRY_MS[0];

// The event stream. A browser retries it by itself after a dropped connection, but gives up
// for good after a reply other than 200 (the server's 503 when it holds too many): then the
// page opens it again itself, later each time, so that "retrying" stays true.
function listen() {
  events = new EventSource(`${base}/events`);
  events.onmessage = (message) => {
    retryMs = RETRY_MS[0];
    if ($("notice").textContent === LOST) $("notice").textContent = "";
    render(JSON.parse(message.data));
  };
  events.onerror = () => {
    if (view && view.status === "ended") return;
    $("notice").textContent = LOST;
    if (events.readyState === EventSource.CLOSED) {
      setTimeout(listen, retryMs);
      retryMs = Math.min(RETRY_MS[1], 2 * retryMs);
    }
  };
}

listen();
requestAnimationFrame(frame);
