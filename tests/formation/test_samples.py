"""End to end: the formation samples through `rmr run --world` on the
physical host, judged from the CLI's own output (poses, trace, facts)."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.formation.demo import judge, run_circle_demo
from rmr.formation.scenes import shape_error

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "samples"
R = 0.07


def run_cli(tmp_path, program, world, *extra):
    trace = tmp_path / "trace.jsonl"
    res = CliRunner().invoke(rmr, ["run", str(SAMPLES / program), "--world", str(SAMPLES / world),
                                   "--json", "--trace", str(trace), *extra])
    assert res.exit_code == 0, res.output
    return json.loads(res.output), trace


@pytest.mark.parametrize("robots", [6, 7, 8])
def test_uniform_circle_sample_forms_the_circle(tmp_path, robots):
    result, trace = run_cli(tmp_path, "uniform_circle.rmr", "circle.toml", "--robots", str(robots))
    q = judge(result, trace, R)
    assert q["robots"] == robots
    assert q["ok"], q
    assert q["worst_gap_error"] <= 0.05 and q["closest"] >= 2 * R and q["contacts"] == 0
    # completion inserts what form_circle ensures, a constant argument included
    assert [r["facts"] for r in result["robots"]] == \
        [[f"in_formation(r{i}, circle)"] for i in range(1, robots + 1)]


def test_shapes_sample_goes_through_the_four_shapes_of_fig_3_13(tmp_path):
    result, trace = run_cli(tmp_path, "shapes.rmr", "shapes.toml")
    assert result["contacts"] == 0
    for r in result["robots"]:
        assert r["facts"] == [f"in_formation({r['id']}, line)"]
        assert [a["action"].split(", ")[1] for a in r["actions"]] == \
            ["rectangle", "triangle", "rhombus", "line"]
        assert not any(a.get("failed") for a in r["actions"])
    events = [json.loads(line) for line in trace.read_text().splitlines()]
    frames: dict[float, dict[str, tuple]] = {}
    done: dict[str, list[float]] = {}
    for e in events:
        if e["event"] == "pose":
            frames.setdefault(e["t"], {})[e["robot"]] = (e["x"], e["y"])
        elif e["event"] == "action_done":
            done.setdefault(e["action"].split(", ")[1], []).append(e["t"])
    times = sorted(frames)
    for shape, side in (("rectangle", 0.4), ("triangle", 0.4), ("rhombus", 0.4), ("line", 0.25)):
        assert len(done[shape]) == 4
        t = max(done[shape])
        frame = frames[max(x for x in times if x <= t + 1e-9)]
        poses = np.array([frame[r] for r in sorted(frame)])
        assert shape_error(poses, shape, side) <= 0.03, shape


def test_circle_demo_writes_a_replay_and_reports_success(tmp_path, capsys):
    assert run_circle_demo(tmp_path)
    out = capsys.readouterr().out
    assert "uniform circle: formed" in out and "worst gap error" in out
    page = (tmp_path / "uniform_circle.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "circle" in page
