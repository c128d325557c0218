"""The replay viewer: one self-contained HTML file per run.

`Recorder` samples a `Simulation` (poses every `every` physics steps, each
robot's current plan, radio messages); `write_replay(path, recording)`
writes an HTML page with the recording inlined as JSON and a small script
that draws it on a canvas: arena, areas, obstacles, robots with headings
and fields of view, planned paths, messages in flight, a time slider and
play/pause. Nothing is fetched from the network.

The page keeps `#status` up to date with what it drew, e.g.
`t=1.50 robots=6 robot_px=2210 frame=23/400`; robot_px counts canvas pixels
of the robot colour, so a headless browser can check that robots are drawn.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

ROBOT_RGB = (214, 39, 40)       # #d62728; the status element counts these pixels


@dataclass
class Recording:
    name: str
    width: float
    height: float
    radius: float
    fov_angle: float
    fov_depth: float
    obstacles: list[list[list[float]]]
    areas: list[dict]
    times: list[float] = field(default_factory=list)
    poses: list[list[list[float]]] = field(default_factory=list)    # [frame][robot] = [x, y, th]
    paths: list[dict] = field(default_factory=list)      # {"t", "robot", "points"}
    messages: list[dict] = field(default_factory=list)   # {"t0", "t1", "src", "dst"}
    summary: dict = field(default_factory=dict)
    names: list[str] = field(default_factory=list)       # robot labels (default: index)

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _areas(scenario) -> list[dict]:
    out = []
    for a in scenario.areas.values():
        if a.polygon is not None:
            out.append({"name": a.name, "polygon": [list(v) for v in a.polygon.vertices]})
        else:
            out.append({"name": a.name, "center": list(a.center), "radius": a.radius})
    return out


class Recorder:
    """Samples a Simulation each physics step (keeps every `every`-th)."""

    def __init__(self, scenario, every: int = 2, fov=None):
        from rmr.sim.avoidance import FieldOfView
        fov = fov or FieldOfView()
        self.every = every
        self._k = 0
        self._plans_seen: dict[int, object] = {}
        self.rec = Recording(
            scenario.name, scenario.width, scenario.height, scenario.body.radius,
            fov.angle, fov.depth,
            [[list(v) for v in ob.vertices] for ob in scenario.obstacles], _areas(scenario))

    def frame(self, sim) -> None:
        nav = sim.navigator
        if nav is not None:
            for i, p in enumerate(nav.plans):
                if p is not None and p.found and self._plans_seen.get(i) is not p:
                    self._plans_seen[i] = p
                    self.rec.paths.append({"t": round(sim.world.time, 3), "robot": i,
                                           "points": [[round(x, 4), round(y, 4)]
                                                      for x, y in p.waypoints]})
        if self._k % self.every == 0:
            self.sample(sim.world.time, sim.world.true_poses())
        self._k += 1

    def sample(self, t: float, poses) -> None:
        self.rec.times.append(round(float(t), 4))
        self.rec.poses.append([[round(float(x), 4), round(float(y), 4), round(float(th), 3)]
                               for x, y, th in poses])

    def message(self, t0: float, t1: float, src: int, dst: int) -> None:
        self.rec.messages.append({"t0": round(t0, 4), "t1": round(t1, 4), "src": src, "dst": dst})

    def recording(self, **summary) -> Recording:
        self.rec.summary.update({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                 for k, v in summary.items()})
        return self.rec


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>RMR replay: __TITLE__</title>
<style>
 body { font: 14px system-ui, sans-serif; margin: 12px; background: #fafafa; color: #222; }
 canvas { background: #fff; border: 1px solid #999; display: block; }
 #bar { display: flex; gap: 10px; align-items: center; margin: 8px 0; width: 720px; }
 #slider { flex: 1; }
 #status, #summary { font-family: monospace; }
</style></head>
<body>
<h3>RMR replay: __TITLE__</h3>
<canvas id="arena" width="720" height="720"></canvas>
<div id="bar"><button id="play">Play</button>
<input id="slider" type="range" min="0" max="0" value="0" step="1">
<span id="clock">t = 0.00 s</span></div>
<div id="status">loading</div>
<div id="summary"></div>
<script id="recording" type="application/json">__DATA__</script>
<script>
"use strict";
const rec = JSON.parse(document.getElementById("recording").textContent);
const canvas = document.getElementById("arena");
const ctx = canvas.getContext("2d");
const slider = document.getElementById("slider");
const playBtn = document.getElementById("play");
const statusEl = document.getElementById("status");
const clockEl = document.getElementById("clock");
const ROBOT = "rgb(__ROBOT_RGB__)";
const ROBOT_RGB = [__ROBOT_RGB__];
const pad = 10;
const scale = Math.min((canvas.width - 2 * pad) / rec.width, (canvas.height - 2 * pad) / rec.height);
canvas.height = Math.ceil(rec.height * scale + 2 * pad);
const X = x => pad + x * scale;
const Y = y => canvas.height - pad - y * scale;
const frames = rec.times.length;
slider.max = Math.max(0, frames - 1);
document.getElementById("summary").textContent =
  Object.entries(rec.summary).map(([k, v]) => k + "=" + v).join("  ");

function poly(points) {
  ctx.beginPath();
  points.forEach(([x, y], i) => i ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y)));
  ctx.closePath();
}
function pathAt(robot, t) {
  let best = null;
  for (const p of rec.paths) if (p.robot === robot && p.t <= t + 1e-9) best = p;
  return best;
}
function draw(k) {
  const t = frames ? rec.times[k] : 0;
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.strokeStyle = "#333"; ctx.lineWidth = 2;
  ctx.strokeRect(X(0), Y(rec.height), rec.width * scale, rec.height * scale);
  for (const a of rec.areas) {
    ctx.fillStyle = "rgba(31,119,180,0.12)"; ctx.strokeStyle = "rgba(31,119,180,0.6)";
    ctx.lineWidth = 1;
    let cx, cy;
    if (a.polygon) {
      poly(a.polygon); ctx.fill(); ctx.stroke();
      cx = a.polygon.reduce((s, p) => s + p[0], 0) / a.polygon.length;
      cy = a.polygon.reduce((s, p) => s + p[1], 0) / a.polygon.length;
    } else {
      ctx.beginPath(); ctx.arc(X(a.center[0]), Y(a.center[1]), a.radius * scale, 0, 2 * Math.PI);
      ctx.fill(); ctx.stroke(); [cx, cy] = a.center;
    }
    ctx.fillStyle = "rgba(31,119,180,0.9)"; ctx.font = "13px sans-serif";
    ctx.fillText(a.name, X(cx) - 8, Y(cy));
  }
  ctx.fillStyle = "#888";
  for (const o of rec.obstacles) { poly(o); ctx.fill(); }
  const poses = frames ? rec.poses[k] : [];
  ctx.lineWidth = 1; ctx.setLineDash([4, 3]); ctx.strokeStyle = "rgba(44,160,44,0.8)";
  for (let i = 0; i < poses.length; i++) {
    const p = pathAt(i, t);
    if (!p) continue;
    ctx.beginPath();
    p.points.forEach(([x, y], j) => j ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y)));
    ctx.stroke();
  }
  ctx.setLineDash([]);
  let inflight = 0;
  ctx.strokeStyle = "rgba(148,103,189,0.9)"; ctx.lineWidth = 1.5;
  for (const m of rec.messages) {
    if (m.t0 <= t && t <= m.t1 && poses[m.src] && poses[m.dst]) {
      inflight++;
      const [x0, y0] = poses[m.src], [x1, y1] = poses[m.dst];
      const f = (t - m.t0) / Math.max(1e-9, m.t1 - m.t0);
      ctx.beginPath(); ctx.moveTo(X(x0), Y(y0)); ctx.lineTo(X(x1), Y(y1)); ctx.stroke();
      ctx.fillStyle = "rgb(148,103,189)";
      ctx.beginPath(); ctx.arc(X(x0 + f * (x1 - x0)), Y(y0 + f * (y1 - y0)), 3, 0, 2 * Math.PI); ctx.fill();
    }
  }
  const r = rec.radius * scale, half = rec.fov_angle / 2, depth = (rec.fov_depth + rec.radius) * scale;
  for (const [x, y, th] of poses) {
    ctx.fillStyle = "rgba(255,127,14,0.15)";
    ctx.beginPath(); ctx.moveTo(X(x), Y(y));
    ctx.arc(X(x), Y(y), r + depth, -th - half, -th + half); ctx.closePath(); ctx.fill();
  }
  for (let i = 0; i < poses.length; i++) {
    const [x, y, th] = poses[i];
    ctx.fillStyle = ROBOT;
    ctx.beginPath(); ctx.arc(X(x), Y(y), r, 0, 2 * Math.PI); ctx.fill();
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(X(x), Y(y));
    ctx.lineTo(X(x + rec.radius * Math.cos(th)), Y(y + rec.radius * Math.sin(th))); ctx.stroke();
    ctx.fillStyle = "#fff"; ctx.font = "10px sans-serif"; const label = rec.names && rec.names[i] ? rec.names[i] : String(i);
    ctx.fillText(label, X(x) - 3 * label.length, Y(y) + 12);
  }
  clockEl.textContent = "t = " + t.toFixed(2) + " s";
  const img = ctx.getImageData(0, 0, canvas.width, canvas.height).data;
  let px = 0;
  for (let j = 0; j < img.length; j += 4)
    if (img[j] === ROBOT_RGB[0] && img[j + 1] === ROBOT_RGB[1] && img[j + 2] === ROBOT_RGB[2]) px++;
  statusEl.textContent = "t=" + t.toFixed(2) + " robots=" + poses.length + " robot_px=" + px +
    " messages=" + inflight + " frame=" + (k + 1) + "/" + frames;
}
let playing = false, last = null;
function tick(now) {
  if (!playing) return;
  if (last === null) last = now;
  const t = rec.times[+slider.value] + (now - last) / 1000;
  last = now;
  let k = +slider.value;
  while (k + 1 < frames && rec.times[k + 1] <= t) k++;
  if (k + 1 >= frames) { playing = false; playBtn.textContent = "Play"; }
  slider.value = k; draw(k);
  requestAnimationFrame(tick);
}
playBtn.onclick = () => {
  playing = !playing; playBtn.textContent = playing ? "Pause" : "Play"; last = null;
  if (playing) { if (+slider.value + 1 >= frames) slider.value = 0; requestAnimationFrame(tick); }
};
slider.oninput = () => draw(+slider.value);
const start = new URLSearchParams(location.search).get("frame");
slider.value = start === null ? 0 : Math.min(frames - 1, Math.max(0, +start));
draw(+slider.value);
</script>
</body></html>
"""


def write_replay(path: str | Path, recording: Recording) -> Path:
    """Write the self-contained replay page and return its path."""
    path = Path(path)
    data = json.dumps(recording.to_json(), separators=(",", ":"), allow_nan=False,
                      default=lambda o: None if isinstance(o, float) and math.isnan(o) else str(o))
    data = data.replace("</", "<\\/")           # keep the JSON inside its <script>
    page = (_PAGE.replace("__TITLE__", html.escape(recording.name))
            .replace("__ROBOT_RGB__", ",".join(map(str, ROBOT_RGB)))
            .replace("__DATA__", data))
    path.write_text(page, encoding="utf-8")
    return path
