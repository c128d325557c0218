"""docs/run.schema.json and docs/check.schema.json describe what `rmr run
--json` and `rmrc check --format json` really print: validated against the
output for every sample (logical fleet and each shipped scenario), the
strict-mode programs and the diagnostics of every test program that has some."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.cli.rmrc import rmrc

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "samples"
DOCS = ROOT / "docs"


def validator(name: str) -> jsonschema.Draft202012Validator:
    schema = json.loads((DOCS / name).read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


RUN = validator("run.schema.json")
CHECK = validator("check.schema.json")

# every sample on the logical fleet (enough robots for the names it uses) ...
LOGICAL = [[str(p), "--robots", "6"] for p in sorted(SAMPLES.glob("*.rmr"))]
# ... and every shipped scenario on the physical host, with its program
PHYSICAL = [["corridor.rmr", "corridor.toml"], ["uniform_circle.rmr", "circle.toml"],
            ["shapes.rmr", "shapes.toml"], ["time_assertion.rmr", "testbed.toml"]]
STRICT = [[str(p), "--robots", "2", "--until", "5"]
          for p in sorted((ROOT / "tests" / "cli" / "strict").glob("*.rmr"))]


def run_json(args: list[str]) -> dict:
    r = CliRunner().invoke(rmr, ["run", *args, "--json"])
    assert r.exit_code in (0, 1), r.output
    return json.loads(r.stdout)


@pytest.mark.parametrize("args", LOGICAL + STRICT, ids=lambda a: Path(a[0]).stem)
def test_logical_run_output_matches_the_schema(args):
    out = run_json(args)
    RUN.validate(out)
    assert out["schema_version"] == 1


@pytest.mark.parametrize("program,world", PHYSICAL, ids=lambda a: a)
def test_physical_run_output_matches_the_schema(program, world):
    out = run_json([str(SAMPLES / program), "--world", str(SAMPLES / world)])
    RUN.validate(out)
    assert "radio" in out and all("pose" in r for r in out["robots"])


def test_the_schema_rejects_what_it_does_not_describe():
    out = run_json([str(SAMPLES / "countdown.rmr")])
    bad = dict(out, robots=[{**out["robots"][0], "goals": [{"goal": "x"}]}])
    with pytest.raises(jsonschema.ValidationError):
        RUN.validate(bad)
    with pytest.raises(jsonschema.ValidationError):
        RUN.validate({**out, "surprise": 1})


def test_check_output_matches_the_schema():
    programs = sorted((ROOT / "tests" / "programs").rglob("*.rmr"))
    r = CliRunner().invoke(rmrc, ["check", "--format", "json", *map(str, programs),
                                  *map(str, SAMPLES.glob("*.rmr"))])
    lines = r.stdout.splitlines()
    assert len(lines) > 100
    codes = set()
    for line in lines:
        row = json.loads(line)
        CHECK.validate(row)
        codes.add(row["code"])
    assert any(c.startswith("E") for c in codes) and any(c.startswith("W") for c in codes)
