"""Zenoh fleets on loopback: each test starts its own router on a free
port and its own robot processes, all ended by the fixture."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def compile_to(src: Path, out: Path) -> Path:
    proc = subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", "compile", str(src), "-o",
                           str(out), "-q"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return out


def logical_facts(program: str, robots: int, *extra: str) -> dict[str, list[str]]:
    proc = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run", program, "--robots",
                           str(robots), "--json", *extra], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return {r["id"]: sorted(r["facts"]) for r in json.loads(proc.stdout)["robots"]}


@pytest.fixture
def fleets():
    """ZenohFleet objects made by a test; all stopped at its end."""
    made = []
    yield made
    for f in made:
        f.stop(grace_s=3.0)
