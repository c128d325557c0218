"""`rmr run --world SCENARIO --seed N`: the seed governs every random
choice, the random placement of the robots included."""

from __future__ import annotations

import json

from click.testing import CliRunner

from rmr.cli.rmr import rmr
from tests.vm.support import SAMPLES


def start_poses(*args: str) -> list[tuple[float, float]]:
    # countdown.rmr never moves a robot: its final poses are where it was placed
    r = CliRunner().invoke(rmr, ["run", str(SAMPLES / "countdown.rmr"), "--world", "testbed",
                                 "--json", *args])
    assert r.exit_code == 0, r.output
    return [(x["pose"]["x"], x["pose"]["y"]) for x in json.loads(r.output)["robots"]]


def test_the_seed_draws_the_random_placement():
    default = start_poses()
    assert start_poses() == default                          # reproducible
    assert start_poses("--seed", "1") == default             # testbed.toml says seed = 1
    other = start_poses("--seed", "2")
    assert len(other) == len(default) and other != default
    assert start_poses("--seed", "2") == other
