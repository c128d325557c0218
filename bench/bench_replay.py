"""The replay viewer at fleet scale: file size, load time and frame time.

    .venv/bin/python bench/bench_replay.py [--robots 1000] [--seconds 60]

Builds a recording of N robots over S seconds (20 frames per second, what
`rmr run --view` keeps at 60 Hz physics): each robot wanders on a smooth
random course through an arena of 0.25 m^2 per robot, replans every 10 s,
sends a datagram to a neighbour every second and logs facts and actions,
so every layer of the page has data. Writes it with rmr.sim.replay and
opens it in headless Chromium (tests/sim/chromium_cdp.py), then reports:

  size      the HTML file (MB)
  load      navigation to the first frame drawn and the viewer ready (s),
            median of --repeat page loads
  frame     time to draw one frame with the default overlays, median and
            95th percentile over 200 frames spread over the run (ms);
            playing is smooth when the 95th percentile stays under a
            60 Hz animation frame (16.7 ms)

Exit status 1 if the load takes more than 5 s.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "sim"))

from rmr.sim.replay import Recording, write_replay  # noqa: E402

FPS = 20
LOAD_LIMIT_S = 5.0


def synthetic_recording(robots: int, seconds: float, seed: int = 1) -> Recording:
    rng = np.random.default_rng(seed)
    side = math.sqrt(robots * 0.25)
    frames = int(seconds * FPS) + 1
    times = np.arange(frames) / FPS
    start = rng.uniform(0.2, side - 0.2, size=(robots, 2))
    heading = np.cumsum(rng.normal(0, 0.08, size=(frames, robots)), axis=0) + \
        rng.uniform(-math.pi, math.pi, size=robots)
    step = 0.15 / FPS                                         # 0.15 m/s
    xy = start + np.cumsum(np.stack([np.cos(heading), np.sin(heading)], axis=-1) * step, axis=0)
    xy = np.abs(np.mod(xy, 2 * side) - side)                  # reflect off the walls
    xy = np.clip(xy, 0.08, side - 0.08)
    poses = np.concatenate([xy, heading[..., None]], axis=-1)
    names = [f"r{i + 1}" for i in range(robots)]
    rec = Recording("synthetic", side, side, 0.07, math.radians(100), 0.03, [],
                    [{"name": "s", "polygon": [[0, 0], [side / 2, 0], [side / 2, side],
                                               [0, side]]}],
                    radio_range=1.0, times=times.round(4).tolist(), poses=list(poses),
                    names=names)
    for k in range(0, frames, 10 * FPS):
        for i in range(robots):
            end = poses[min(frames - 1, k + 10 * FPS), i, :2]
            pts = np.linspace(poses[k, i, :2], end, 8).round(3).tolist()
            rec.paths.append({"t": float(times[k]), "robot": i, "points": pts})
    for s in range(int(seconds)):
        for i in range(robots):
            j = int(rng.integers(robots))
            rec.messages.append((s + i / robots, s + i / robots + 0.03, i, j))
            if s % 10 == 0:
                rec.events.append((float(s), i, "insert", f"at({names[i]}, p{s})"))
                rec.events.append((float(s), i, "action", f"moveto({names[i]}, p{s + 10})"))
                if s:
                    rec.events.append((float(s), i, "remove", f"at({names[i]}, p{s - 10})"))
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    from chromium_cdp import Browser

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rec = synthetic_recording(args.robots, args.seconds)
        page = write_replay(Path(tmp) / "replay.html", rec)
        written = time.perf_counter() - t0
        page_size = page.stat().st_size
        browser = Browser(Path(tmp) / "profile")
        try:
            loads = [browser.open(page.as_uri()) for _ in range(args.repeat)]
            frames = browser.eval("replay.frames")
            drawn = browser.eval("replay.robots")
            ms = browser.eval(f"""(() => {{
                const out = [];
                for (let j = 0; j < 200; j++) {{
                  const k = Math.floor(j * ({frames} - 1) / 199), t0 = performance.now();
                  replay.draw(k); out.push(performance.now() - t0);
                }}
                return out; }})()""")
        finally:
            browser.close()
    load = statistics.median(loads)
    p95 = sorted(ms)[int(0.95 * len(ms)) - 1]
    print(f"replay of {args.robots} robots x {args.seconds:g} s ({frames} frames, "
          f"{len(rec.messages):,} messages, {len(rec.events):,} events, {len(rec.paths):,} plans)")
    print(f"  recorded and written in {written:.2f} s")
    print(f"  size  {page_size / 1e6:.1f} MB")
    print(f"  load  {load:.2f} s median of {args.repeat} ({', '.join(f'{x:.2f}' for x in loads)})"
          f" to the first frame, {drawn} robots")
    print(f"  frame {statistics.median(ms):.1f} ms median, {p95:.1f} ms 95th percentile "
          f"({'smooth at 60 Hz' if p95 <= 16.7 else 'under 60 Hz'})")
    ok = load <= LOAD_LIMIT_S
    print(f"load {load:.2f} s (limit {LOAD_LIMIT_S:g} s): {'ok' if ok else 'TOO SLOW'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
