"""The replay viewer: one self-contained HTML file per run.

`Recorder` samples a run: poses every `every` physics steps, each robot's
current plan, radio messages, what each robot's VM did (facts inserted and
removed, actions started, completed and failed, fact messages sent and
received: `event(record)` takes the host's trace records), and what running
native actions expose for drawing (a native may define `overlay()`
returning `{"circle": [cx, cy, r] | None, "links": [robot index, ...]}`;
the formation's form_circle does: its target circle and Gabriel network).
`write_replay(path, recording)` writes an HTML page with the recording
inlined and a script that draws it on a canvas.

The page fetches nothing. Poses are packed as little-endian 16-bit integers
(x and y quantized to 1/65535 of the arena, heading to 1/32767 of pi,
about 0.02 mm per metre of arena and 0.005 degrees) in base64, messages as
columns of integers, so a 1,000-robot minute stays a few megabytes and
loads in well under a second (bench/bench_replay.py).

Viewer: legend (each entry toggles its overlay), scale bar in metres,
trails, zoom (wheel, +/-) and pan (drag), play speed and single steps
(buttons, space and arrow keys), a robot inspector (click a robot: its
facts, actions and messages up to the current time). Everything in the
world is drawn clipped to the arena; labels are drawn last, beside the
robot, with a halo. `window.replay` exposes the viewer's state to tests.
URL parameters: `frame=K`, `off=trails,fov,...` (overlays to start off),
`select=NAME`, `zoom=F`.
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROBOT_RGB = (214, 39, 40)       # #d62728, the robots' colour (tests look for it)
OVERLAYS = ("trails", "paths", "fov", "messages", "links", "circle", "gabriel", "labels")
EVENT_KINDS = ("insert", "remove", "action", "action_done", "action_failed", "send", "deliver",
               "goal_reached", "error", "assert_violated")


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
    radio_range: float = 0.0
    times: list[float] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)   # [frame] = (robots, 3) x, y, th
    paths: list[dict] = field(default_factory=list)      # {"t", "robot", "points"}
    messages: list[tuple] = field(default_factory=list)  # (t0, t1, src, dst); dst -1: broadcast
    events: list[tuple] = field(default_factory=list)    # (t, robot index, kind, text)
    overlays: list[dict] = field(default_factory=list)   # {"t", "robot", "circle", "links"}
    summary: dict = field(default_factory=dict)
    names: list[str] = field(default_factory=list)       # robot labels (default: index)

    def to_json(self) -> dict:
        """The page's data: small things as JSON, the bulk packed (see the module doc)."""
        n = len(self.poses[0]) if self.poses else 0
        poses = np.zeros((len(self.poses), n, 3), dtype="<u2")
        if self.poses:
            p = np.asarray(self.poses, dtype=np.float64)
            poses[:, :, 0] = np.clip(np.rint(p[:, :, 0] / self.width * 65535), 0, 65535)
            poses[:, :, 1] = np.clip(np.rint(p[:, :, 1] / self.height * 65535), 0, 65535)
            th = np.angle(np.exp(1j * p[:, :, 2]))
            poses[:, :, 2] = np.rint(th / math.pi * 32767).astype("<i2").view("<u2")
        m = np.asarray(self.messages, dtype=np.float64).reshape(-1, 4)
        order = np.argsort(m[:, 0], kind="stable")
        m = m[order]
        texts: dict[str, int] = {}
        events = [[round(t * 1000), r, EVENT_KINDS.index(k), texts.setdefault(x, len(texts))]
                  for t, r, k, x in self.events]
        return {
            "name": self.name, "width": self.width, "height": self.height,
            "radius": self.radius, "fov_angle": self.fov_angle, "fov_depth": self.fov_depth,
            "radio_range": self.radio_range, "obstacles": self.obstacles, "areas": self.areas,
            "robots": n, "names": self.names or [str(i) for i in range(n)],
            "times": [round(t, 3) for t in self.times],
            "poses": base64.b64encode(poses.tobytes()).decode("ascii"),
            "paths": self.paths,
            "messages": {"t0": np.rint(m[:, 0] * 1000).astype(int).tolist(),
                         "t1": np.rint(m[:, 1] * 1000).astype(int).tolist(),
                         "src": m[:, 2].astype(int).tolist(), "dst": m[:, 3].astype(int).tolist()},
            "events": events, "event_kinds": list(EVENT_KINDS), "texts": list(texts),
            "overlays": self.overlays, "summary": self.summary,
        }


def _areas(scenario) -> list[dict]:
    out = []
    for a in scenario.areas.values():
        if a.polygon is not None:
            out.append({"name": a.name, "polygon": [list(v) for v in a.polygon.vertices]})
        else:
            out.append({"name": a.name, "center": list(a.center), "radius": a.radius})
    return out


class Recorder:
    """Samples a run each physics step (keeps every `every`-th). `natives`,
    when set, yields (robot index, running native) pairs to poll for overlays."""

    def __init__(self, scenario, every: int = 2, fov=None):
        from rmr.sim.avoidance import FieldOfView
        fov = fov or FieldOfView()
        self.every = every
        self._k = 0
        self._plans_seen: dict[int, object] = {}
        self._overlay_seen: dict[int, tuple] = {}
        self.natives = None
        self._index: dict[str, int] = {}
        radio = getattr(scenario, "radio", None)
        self.rec = Recording(
            scenario.name, scenario.width, scenario.height, scenario.body.radius,
            fov.angle, fov.depth,
            [[list(v) for v in ob.vertices] for ob in scenario.obstacles], _areas(scenario),
            radio_range=float(getattr(radio, "range", 0.0) or 0.0))

    def frame(self, sim) -> None:
        nav = sim.navigator
        if nav is not None:
            for i, p in enumerate(nav.plans):
                if p is not None and p.found and self._plans_seen.get(i) is not p:
                    self._plans_seen[i] = p
                    self.rec.paths.append({"t": round(sim.world.time, 3), "robot": i,
                                           "points": [[round(x, 3), round(y, 3)]
                                                      for x, y in p.waypoints]})
        if self._k % self.every == 0:
            self.sample(sim.world.time, sim.world.true_poses())
        self._k += 1

    def sample(self, t: float, poses) -> None:
        self.rec.times.append(round(float(t), 4))
        self.rec.poses.append(np.array(poses, dtype=np.float64).reshape(-1, 3))
        if self.natives is not None:
            self._poll_overlays(t)

    def _poll_overlays(self, t: float) -> None:
        for i, native in self.natives():
            overlay = getattr(native, "overlay", None)
            if overlay is None:
                continue
            o = overlay()
            circle = None if o.get("circle") is None else [round(float(v), 4) for v in o["circle"]]
            key = (tuple(circle or ()), tuple(o.get("links", ())))
            if self._overlay_seen.get(i) != key:
                self._overlay_seen[i] = key
                self.rec.overlays.append({"t": round(float(t), 3), "robot": i, "circle": circle,
                                          "links": [int(j) for j in o.get("links", ())]})

    def follow(self, host) -> None:
        """Poll the native actions running on a PhysicalFleet (rmr/sim/host.py)."""
        self.natives = lambda: ((i, run.impl) for i, runs in list(host.running.items())
                                for run in runs)

    def tee(self, trace):
        """A trace callback feeding this recorder, then `trace` (may be None)."""
        def both(record: dict) -> None:
            self.event(record)
            if trace is not None:
                trace(record)
        return both

    def message(self, t0: float, t1: float, src: int, dst: int) -> None:
        self.rec.messages.append((t0, t1, src, -1 if dst is None else dst))

    def event(self, record: dict) -> None:
        """A host trace record: keeps what the robot inspector shows."""
        kind = record.get("event")
        if kind not in EVENT_KINDS:
            return
        if not self._index:
            self._index = {name: i for i, name in enumerate(self.rec.names)}
        i = self._index.get(record.get("robot"))
        if i is None:
            return
        if kind in ("send", "deliver"):
            text = f"{record.get('fact', '')} {'to' if kind == 'send' else 'from'} "
            other = record.get("to") if kind == "send" else record.get("robot")
            text += str(other)
            if kind == "deliver":         # the receiver's record: at the receiving robot
                i = self._index.get(record.get("to"), i)
                text = f"{record.get('fact', '')} from {record.get('robot')}"
        elif kind in ("action", "action_done", "action_failed"):
            text = record.get("action", "")
            if kind == "action_failed":
                text += f": {record.get('reason', record.get('message', ''))}"
        elif kind in ("error",):
            text = f"{record.get('code')}: {record.get('message')}"
        elif kind == "assert_violated":
            text = f"line {record.get('line')}"
        else:
            text = record.get("fact", "")
        self.rec.events.append((float(record.get("t", 0.0)), i, kind, text))

    def recording(self, **summary) -> Recording:
        self.rec.summary.update({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                                 for k, v in summary.items()})
        return self.rec


def write_replay(path: str | Path, recording: Recording) -> Path:
    """Write the self-contained replay page and return its path."""
    path = Path(path)
    data = json.dumps(recording.to_json(), separators=(",", ":"), allow_nan=False,
                      default=lambda o: None if isinstance(o, float) and math.isnan(o) else str(o))
    data = data.replace("</", "<\\/")           # keep the JSON inside its <script>
    page = (_page_template().replace("__TITLE__", html.escape(recording.name))
            .replace("__ROBOT_RGB__", ",".join(map(str, ROBOT_RGB)))
            .replace("__DATA__", data))
    path.write_text(page, encoding="utf-8")
    return path


def _page_template() -> str:
    from importlib import resources
    return resources.files("rmr.sim").joinpath("replay.html").read_text(encoding="utf-8")
