"""The uniform circle demo: `samples/uniform_circle.rmr` on the physical host
(`rmr run ... --world samples/circle.toml --view`), judged from the run's own
output (final poses, robot-robot contacts, the pose trace).

`run_circle_demo(out_dir)` writes `uniform_circle.html` (the replay) and
`uniform_circle.trace.jsonl` into out_dir, prints a short summary and returns
whether the robots formed the uniform circle: every form_circle completed,
no contact, every robot on the fitted circle (within R/4), angular gaps
within 5 % of 2 pi / n, centres never closer than 2R.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from rmr.formation.scenes import circle_quality

GAP_TOLERANCE = 0.05
RADIAL_TOLERANCE = 0.25          # robot radii


def _sample(name: str) -> Path:
    return Path(str(resources.files("rmr.samples") / name))


def _run_cli(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    code = "import sys\nfrom rmr.cli.rmr import main\nsys.argv[0] = 'rmr'\nmain()"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=timeout)


def judge(result: dict, trace: Path | None, robot_radius: float) -> dict:
    """Quality of a physical `rmr run --json` result of the circle sample."""
    robots = result["robots"]
    xy = np.array([[r["pose"]["x"], r["pose"]["y"]] for r in robots], dtype=float)
    q = circle_quality(xy, robot_radius)
    failed = [f"{r['id']}: {a.get('failed')}" for r in robots for a in r["actions"]
              if a.get("failed")]
    started = sum(1 for r in robots for a in r["actions"] if a["action"].startswith("form_circle"))
    closest = q["min_separation"]
    if trace is not None and trace.exists():
        frames: dict[float, dict[str, tuple[float, float]]] = {}
        with trace.open() as f:
            for line in f:
                if '"pose"' not in line:
                    continue
                e = json.loads(line)
                if e.get("event") == "pose":
                    frames.setdefault(e["t"], {})[e["robot"]] = (e["x"], e["y"])
        for frame in frames.values():
            pts = list(frame.values())
            for i, a in enumerate(pts):
                for b in pts[i + 1:]:
                    closest = min(closest, math.dist(a, b))
    q.update(robots=len(robots), failed=failed, started=started, contacts=result.get("contacts", 0),
             closest=closest, time=result.get("time"))
    q["ok"] = (not failed and started == len(robots) and q["contacts"] == 0
               and q["worst_gap_error"] <= GAP_TOLERANCE
               and q["radial_error"] <= RADIAL_TOLERANCE * robot_radius
               and closest >= 2 * robot_radius)
    return q


def run_circle_demo(out_dir: Path, robots: int | None = None, seed: int | None = None,
                    timeout: float = 600.0) -> bool:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    replay = out_dir / "uniform_circle.html"
    trace = out_dir / "uniform_circle.trace.jsonl"
    program, world = _sample("uniform_circle.rmr"), _sample("circle.toml")
    args = ["run", str(program), "--world", str(world), "--json", "--view", str(replay),
            "--trace", str(trace)]
    if robots is not None:
        args += ["--robots", str(robots)]
    if seed is not None:
        args += ["--seed", str(seed)]
    shown = "rmr run samples/uniform_circle.rmr --world samples/circle.toml --view " + str(replay)
    print(f"\n== {shown}")
    try:
        proc = _run_cli(args, timeout)
    except subprocess.TimeoutExpired:
        print(f"  failed: the run took longer than {timeout:.0f} s")
        return False
    try:
        result = json.loads(proc.stdout)
    except json.JSONDecodeError:
        print("  failed: the run printed no result")
        for line in (proc.stderr or proc.stdout).strip().splitlines()[-8:]:
            print("  " + line)
        return False
    from rmr.sim.scenario import load_scenario
    radius = load_scenario(world).body.radius
    q = judge(result, trace, radius)
    print(f"  robots {q['robots']}, formed in {q['time']:.1f} s (simulated)")
    print(f"  circle radius {q['radius']:.3f} m, "
          f"worst radial error {q['radial_error'] * 1000:.1f} mm")
    print(f"  worst gap error {100 * q['worst_gap_error']:.2f} % of 2π/n (limit 5 %)")
    print(f"  min separation {q['closest']:.3f} m (2R = {2 * radius:.2f} m), "
          f"{q['contacts']} contacts")
    for f in q["failed"]:
        print(f"  failed: {f}")
    print(f"  replay: {replay}")
    print(f"  uniform circle: {'formed' if q['ok'] else 'NOT formed'}")
    return bool(q["ok"]) and proc.returncode == 0


if __name__ == "__main__":
    sys.exit(0 if run_circle_demo(Path(sys.argv[1] if len(sys.argv) > 1 else "out/demo")) else 1)
