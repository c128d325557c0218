"""form_circle through `rmr run --world`: the table of issue 12's Done-when.

Each row runs samples/uniform_circle.rmr with `rmr run --world SCENE
--robots N --seed S --json` (a subprocess: the command a user runs) and
judges the result from its JSON (true final poses, contacts, actions):

    3x3        random connected placements in the middle of a 3 m x 3 m
               arena (samples/circle.toml, region grown with N), N = 6, 8,
               12, 20, 30
    testbed    the thesis' 1.5 m x 1.5 m test-bed with its two obstacles
               (samples/testbed.toml, robots placed in area s), N = 6, 7, 8
    stagger    as 3x3 (N = 8, 12), each robot starting form_circle up to
               5 s after the others ([actions.form_circle] start_spread)
    halfrange  as 3x3 (N = 8, 12), the radio range half the circle's
               diameter (the expected circle: slot 0.2 m)

Success: every robot ends with in_formation(R, circle), the worst angular
gap within 5 % of 2 pi / N, no contact. Printed per row: success %, worst
gap error over the successful runs, contacts (robot-robot + robot-obstacle,
summed), and how the failing runs ended (E40x codes; "limit" if a run went
to the time limit, which should never happen).

    .venv/bin/python bench/bench_formation.py [--seeds 20] [--rows 3x3,testbed]
        [--sizes 6,8] [--jobs 1] [--csv out.csv]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import subprocess
import sys
import tempfile
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rmr.formation.scenes import circle_quality  # noqa: E402

PROGRAM = ROOT / "samples" / "uniform_circle.rmr"
ROWS = {"3x3": [6, 8, 12, 20, 30], "testbed": [6, 7, 8], "stagger": [8, 12],
        "halfrange": [8, 12]}
SLOT = 0.2                      # m, 2R + the sample's clearance 0.06


def scene(row: str, n: int, tmp: Path) -> Path:
    if row == "testbed":
        return ROOT / "samples" / "testbed.toml"
    text = (ROOT / "samples" / "circle.toml").read_text(encoding="utf-8")
    half = max(0.4, 0.17 * math.sqrt(n))
    text = re.sub(r"(?m)^region = .*$", f"region = [{1.5 - half:.3f}, {1.5 - half:.3f}, "
                  f"{1.5 + half:.3f}, {1.5 + half:.3f}]", text)
    if row == "stagger":
        text += "\n[actions.form_circle]\nstart_spread = 5.0\n"
    if row == "halfrange":
        radius = (SLOT / 2) / math.sin(math.pi / n)
        text = re.sub(r"(?m)^range = 1\.5$", f"range = {radius:.3f}", text)
    path = tmp / f"{row}-{n}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def run_one(row: str, n: int, seed: int, tmp: Path) -> dict:
    cmd = [sys.executable, "-m", "rmr.cli.rmr", "run", str(PROGRAM), "--world",
           str(scene(row, n, tmp)), "--robots", str(n), "--seed", str(seed), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    try:
        out = json.loads(p.stdout)
    except json.JSONDecodeError:
        return dict(row=row, n=n, seed=seed, success=False, gap=math.nan, contacts=0,
                    ended=f"exit {p.returncode}: {p.stderr.strip()[-120:]}")
    robots = out["robots"]
    formed = all(f"in_formation({r['id']}, circle)" in r["facts"] for r in robots)
    poses = [(r["pose"]["x"], r["pose"]["y"], r["pose"]["theta"]) for r in robots]
    gap = circle_quality(poses, 0.07)["worst_gap_error"]
    contacts = out["contacts"] + out["obstacle_contacts"]
    fails = [a["failed"] for r in robots for a in r["actions"] if "failed" in a]
    ended = "formed" if formed else (fails[0].split(":")[0] if fails else
                                     "limit" if out.get("stopped_at_limit") else "unfinished")
    return dict(row=row, n=n, seed=seed, success=formed and gap <= 0.05 and contacts == 0,
                gap=gap, contacts=contacts, ended=ended)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--rows", default=",".join(ROWS))
    ap.add_argument("--sizes", default="", help="only these robot counts")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--csv", type=Path)
    a = ap.parse_args(argv)
    sizes = {int(s) for s in a.sizes.split(",") if s}
    jobs = [(row, n, seed) for row in a.rows.split(",") for n in ROWS[row]
            if not sizes or n in sizes for seed in range(1, a.seeds + 1)]
    with tempfile.TemporaryDirectory() as d, ThreadPoolExecutor(a.jobs) as pool:
        results = list(pool.map(lambda j: run_one(*j, Path(d)), jobs))
    print(f"{'scene':<10} {'n':>3} {'runs':>4} {'success %':>9} {'worst gap':>9} "
          f"{'contacts':>8}  failures")
    for row in a.rows.split(","):
        for n in ROWS[row]:
            sel = [r for r in results if r["row"] == row and r["n"] == n]
            if not sel:
                continue
            ok = [r for r in sel if r["success"]]
            gap = max((r["gap"] for r in ok), default=math.nan)
            ends = Counter(r["ended"] for r in sel if not r["success"])
            print(f"{row:<10} {n:>3} {len(sel):>4} {100 * len(ok) / len(sel):>9.0f} "
                  f"{gap:>9.3f} {sum(r['contacts'] for r in sel):>8}  "
                  + ", ".join(f"{k} x{v}" for k, v in sorted(ends.items())))
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(results[0]))
            w.writeheader()
            w.writerows(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
