"""One host: a formation scene gives the same result whether `rmr run
--world` or the experiments' runner (rmr/formation/scenes.py) runs it."""

from __future__ import annotations

import json

from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rmr.cli.run_cmd import run as run_cli
from rmr.formation.scenes import plan_program, run_natives
from rmr.sim.scenario import parse_scenario

SCENE = """
name = "three"
seed = {seed}
[arena]
width = 1.5
height = 1.5
[robots]
profile = "pibot"
count = 3
placement = "random"
region = [0.4, 0.4, 1.1, 1.1]
[sensing]
range = 0.5
position_noise = 0.005
[radio]
range = 1.5
loss = {loss}
bandwidth = 31250
latency = 0.005
"""


def test_a_plan_is_the_program_of_actions_in_order():
    text = plan_program([("form_shape", ("rectangle", 0.4)), ("form_line", (1.5, 0.25))])
    assert "start(R) -o form_shape(R, rectangle, 0.4)." in text
    assert "in_formation(R, rectangle) -o form_line(R, 1.5, 0.25)." in text
    assert "?in_formation(R, line)." in text


@settings(max_examples=2, deadline=None, suppress_health_check=list(HealthCheck))
@given(seed=st.integers(0, 50), loss=st.sampled_from([0.0, 0.1]))
def test_the_result_for_a_scene_does_not_depend_on_the_command(tmp_path_factory, seed, loss):
    tmp = tmp_path_factory.mktemp("scene")
    text = SCENE.format(seed=seed, loss=loss)
    (tmp / "scene.toml").write_text(text)
    plan = [("form_line", (0.0, 0.25))]
    (tmp / "plan.rmr").write_text(plan_program(plan))
    out = CliRunner().invoke(run_cli, [str(tmp / "plan.rmr"), "--world", str(tmp / "scene.toml"),
                                       "--until", "60", "--json"])
    assert out.exit_code in (0, 1), out.output
    by_cli = json.loads(out.output)
    sc, diags = parse_scenario(text, str(tmp / "scene.toml"))
    assert not diags
    run = run_natives(sc, plan, until=60)
    # the whole result: facts, actions, poses, contacts, radio, assertions
    # (the CLI adds its schema version and --strict's list)
    by_cli.pop("schema_version"), by_cli.pop("strict_failures")
    assert by_cli == json.loads(json.dumps(run.result.as_json()))
    assert run.finished == all("in_formation" in " ".join(r["facts"]) for r in by_cli["robots"])


@settings(max_examples=2, deadline=None, suppress_health_check=list(HealthCheck))
@given(seed=st.integers(0, 50), config=st.sampled_from(["default", "thesis-2.2R"]))
def test_the_formation_experiment_runs_on_the_host_rmr_run_uses(tmp_path_factory, seed,
                                                                config):
    """`rmr experiment formation`'s runs are `rmr run --world` runs: the
    same scene (its arena, robots and form_circle options) through the CLI
    gives the experiment's result, whole."""
    from rmr.formation.experiments import FORMATION_CONFIGS, formation_run, native_scenario_text
    tmp = tmp_path_factory.mktemp("formation")
    n, until = 4, 90
    (tmp / "scene.toml").write_text(native_scenario_text(n, seed, FORMATION_CONFIGS[config]))
    (tmp / "plan.rmr").write_text(plan_program([("form_circle", (0.06,))]))
    out = CliRunner().invoke(run_cli, [str(tmp / "plan.rmr"), "--world", str(tmp / "scene.toml"),
                                       "--until", str(until), "--json"])
    assert out.exit_code in (0, 1), out.output
    by_cli = json.loads(out.output)
    by_cli.pop("schema_version"), by_cli.pop("strict_failures")
    run = formation_run(config, n, seed, until=until)
    assert by_cli == json.loads(json.dumps(run.result.as_json()))


def test_robot_side_modules_cannot_reach_the_world():
    """The robot-side code (natives, the chapter-4 algorithms, avoidance,
    the scheduler agent) imports neither the world, the host, nor the
    experiments' referee: what it knows comes through RobotIO / readings."""
    import ast
    from pathlib import Path
    root = Path(__file__).resolve().parents[2] / "rmr"
    robot_side = [root / "formation" / f"{m}.py" for m in
                  ("actions", "agreement", "cardinality", "circle", "consensus", "hull",
                   "link", "network", "shapes")] + [root / "sim" / "avoidance.py",
                                                    root / "sim" / "scheduler.py"]
    forbidden = ("rmr.sim.world", "rmr.sim.host", "rmr.sim.scene", "rmr.formation.scenes",
                 "pymunk")
    readings_only = {"SensorReadings", "wrap_angle"}     # a data type and a function
    for path in robot_side:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if (isinstance(node, ast.ImportFrom) and node.module == "rmr.sim.world"
                    and {a.name for a in node.names} <= readings_only):
                continue
            for name in names:
                assert not name.startswith(forbidden), f"{path.name} imports {name}"
