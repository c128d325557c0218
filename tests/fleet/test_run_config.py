"""Issue 11, C4/H1/H5 and the smaller run items: every option and every
scenario field is checked by its field of rmr.fleet.schema, with E207 at its
file and line; the fleet-wide limits end a run with their own codes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.fleet import schema
from rmr.fleet.network import NetworkConfig

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "samples"
PROGRAMS = Path(__file__).resolve().parent / "programs"


def run(*args):
    return CliRunner().invoke(rmr, ["run", *map(str, args)])


def scenario(tmp_path, body: str, name="s.toml") -> Path:
    (tmp_path / "p.rmr").write_text("p(R).\n", encoding="utf-8")
    path = tmp_path / name
    path.write_text(body, encoding="utf-8")
    return path


# ---------------------------------------------------------------- options


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "-1", "1e400", "abc", ""])
def test_until_must_be_a_finite_time(value):
    # the reproducer: rmr run samples/token_ring.rmr --robots 4 --until nan (or inf)
    r = run(SAMPLES / "token_ring.rmr", "--robots", 4, "--until", value)
    assert r.exit_code == 1, r.output
    assert "error[E207]: invalid option value: --until must be a finite number 0 <= x" in r.output
    assert "Traceback" not in r.output and "internal error" not in r.output


@pytest.mark.parametrize("value", ["-0.1", "nan", "1", "1.5", "inf"])
def test_loss_is_a_probability_below_one_with_a_correct_message(value):
    r = run(SAMPLES / "token_ring.rmr", "--loss", value)
    assert r.exit_code == 1 and "error[E207]" in r.output
    assert "--loss" in r.output and "0 <= x < 1" in r.output
    assert "loses every datagram" not in r.output          # the old, wrong explanation


@pytest.mark.parametrize("option, value", [
    ("--robots", "0"), ("--robots", "-3"), ("--robots", "100001"), ("--robots", "1_0"),
    ("--seed", "x"), ("--seed", str(2 ** 64)), ("--latency", "-5"), ("--latency", "1.5"),
    ("--latency", str(10 ** 9)), ("--duplication", "1"), ("--duplication", "nan"),
    ("--capacity", "0"), ("--capacity", "x"), ("--work-budget", "0"),
    ("--work-budget", "1e3"), ("--profile", "../etc/passwd"), ("--profile", ""),
    ("--profile", "x.toml"),
    ("--max-in-flight-link", "0"), ("--max-in-flight", "-1"),
    ("--max-firings-per-instant", "0"), ("--wall-limit", "0"), ("--wall-limit", "nan"),
])
def test_every_option_value_is_checked_by_its_field(option, value):
    r = run(SAMPLES / "token_ring.rmr", option, value)
    assert r.exit_code == 1, r.output
    assert f"error[E207]: invalid option value: {option} must be" in r.output


# ---------------------------------------------------------------- scenario fields


# the reproducers of C4, each on line 2 of its scenario
C4 = ['until = "abc"', 'seed = "x"', 'capacity = "x"', "work_budget = [1]", "program = 5",
      "world = 5", "network = 5", "profile = 5", "areas = 5", "robots = 0", "robots = []",
      'robots = ["r1", "r1"]', 'robots = ["R1"]', "until = nan", "until = inf", "seed = 1.5",
      "capacity = 0", "limits = 3"]


@pytest.mark.parametrize("line", C4)
def test_a_bad_scenario_field_is_located_at_its_line(tmp_path, line):
    body = 'program = "p.rmr"\n' + line + "\n" if not line.startswith("program") else \
        "robots = 2\n" + line + "\n"
    path = scenario(tmp_path, body)
    r = run(path)
    assert r.exit_code == 1, r.output
    key = line.split("=")[0].strip()
    assert f"{path}:2:1: error[E207]: `{key}`" in r.output, r.output
    assert "nothing was run" in r.output


@pytest.mark.parametrize("table, line", [
    ("network", "latency_ms = 1.5"), ("network", "latency_ms = -1"), ("network", "loss = 1.0"),
    ("network", "loss = nan"), ("network", 'duplication = "x"'), ("network", "rto_ms = 0"),
    ("network", "rto_ms = -5"), ("network", "bogus = 1"), ("motion", "speed = 0"),
    ("motion", "moveto_seconds = -1"), ("sensing", 'neighbors = "some"'),
    ("limits", "in_flight = 0"), ("limits", "wall_seconds = inf"),
])
def test_a_bad_field_in_a_table_is_located_at_its_line(tmp_path, table, line):
    path = scenario(tmp_path, f'program = "p.rmr"\n\n[{table}]\n# a comment\n{line}\n')
    r = run(path)
    assert r.exit_code == 1, r.output
    assert f"{path}:5:1: error[E207]:" in r.output and f"[{table}]" in r.output


def test_inline_and_dotted_keys_are_located_too(tmp_path):
    path = scenario(tmp_path, 'program = "p.rmr"\nseed = 1\nnetwork = { loss = 2 }\n'
                              'motion.speed = -1\n[areas]\ns = { x = 1 }\nBad = {}\n')
    r = run(path)
    out = r.output
    assert r.exit_code == 1
    assert f"{path}:3:1: error[E207]: `loss` in [network]" in out
    assert f"{path}:4:1: error[E207]: `speed` in [motion]" in out
    assert f"{path}:6:1: error[E207]: `s` in [areas] gives x but not y" in out
    assert f"{path}:7:1: error[E207]: `Bad` in [areas] is not an RMR constant" in out


def _wrong_value(f: schema.Field):
    """A TOML value of the wrong kind for field f."""
    return {"int": '"seven"', "number": '"seven"', "text": "7", "bool": "7", "table": "7",
            "names": "7", "robots": "1.5"}[f.kind]


def _fields(table, prefix=()):
    for key, f in table.items():
        if key == "*":
            continue
        yield prefix + (key,), f
        if f.kind == "table":
            yield from _fields(f.schema, prefix + (key,))


@pytest.mark.parametrize("path, field", list(_fields(schema.RUN)),
                         ids=lambda x: ".".join(x) if isinstance(x, tuple) else "")
def test_every_field_of_the_run_schema_refuses_a_wrong_kind_at_its_line(tmp_path, path, field):
    """The law behind C4: whatever the key, a value of another kind is an
    E207 at the key's own line, never a traceback or a run."""
    head = "" if path == ("program",) else 'program = "p.rmr"\n'
    if len(path) == 1:
        body = head + "\n" + f"{path[0]} = {_wrong_value(field)}\n"
        line = head.count("\n") + 2
    else:
        body = head + f"\n[{path[0]}]\n{path[1]} = {_wrong_value(field)}\n"
        line = head.count("\n") + 3
    if path == ("program",):
        body = "robots = 1\n" + body
        line += 1
    file = scenario(tmp_path, body)
    r = run(file)
    assert r.exit_code == 1, r.output
    assert re.search(rf"{re.escape(str(file))}:{line}:1: error\[E207\]: `{path[-1]}`", r.output), \
        r.output


def test_unknown_and_missing_keys(tmp_path):
    path = scenario(tmp_path, 'robotz = 3\n')
    r = run(path)
    assert r.exit_code == 1
    assert f"{path}:1:1: error[E207]: unknown key `robotz`" in r.output
    assert "missing `program`" in r.output


def test_a_good_scenario_still_runs(tmp_path):
    path = scenario(tmp_path, 'program = "p.rmr"\nrobots = ["a", "b"]\nseed = 3\nuntil = 2\n'
                              "capacity = 100\nwork_budget = 1000\n[network]\nlatency_ms = 0\n"
                              "rto_ms = 7\n[limits]\nin_flight = 10\nwall_seconds = 30\n"
                              "[areas]\ns = { x = 0, y = 0 }\n")
    r = run(path, "--json")
    assert r.exit_code == 0, r.output
    assert '"id": "a"' in r.stdout


# ---------------------------------------------------------------- H1


@pytest.mark.parametrize("rto", [0, -5])
def test_a_zero_or_negative_retransmission_timeout_is_refused(tmp_path, rto):
    # the reproducer: [network] rto_ms = 0 retransmitted forever at one instant
    path = scenario(tmp_path, f'program = "{SAMPLES / "token_ring.rmr"}"\nrobots = 4\n'
                              f"until = 1\n[network]\nloss = 0.5\nrto_ms = {rto}\n")
    r = run(path)
    assert r.exit_code == 1
    assert f"{path}:6:1: error[E207]: `rto_ms` in [network] must be" in r.output
    with pytest.raises(ValueError, match="rto_ms"):
        NetworkConfig(rto_ms=rto)


def test_every_retransmission_lies_in_the_future():
    """The invariant behind H1: a timeout is at least 1 ms, so no message is
    retransmitted twice at one virtual instant, whatever the loss."""
    from rmr.fleet.fleet import FleetConfig, run_fleet
    from tests.vm.support import compile_text, sample
    trace = []
    run_fleet(compile_text(sample("token_ring.rmr")),
              FleetConfig(robots=("r1", "r2", "r3", "r4"), until_ms=20_000,
                          network=NetworkConfig(latency_ms=0, loss=0.6, rto_ms=1)), trace.append)
    last = {}
    for rec in trace:
        key = (rec.get("robot"), rec.get("to"), rec.get("seq"))
        if rec["event"] == "send":
            last[key] = rec["t"]
        elif rec["event"] == "retransmit":
            assert rec["t"] > last[key]
            last[key] = rec["t"]
    assert any(rec["event"] == "retransmit" for rec in trace)


# ---------------------------------------------------------------- H5


def test_a_fleet_whose_messages_multiply_ends_with_a_code():
    # the reproducer of H5: 12 robots, weighted links, copies doubling
    r = run(PROGRAMS / "path_explosion.rmr", "--robots", 12, "--until", 5)
    assert r.exit_code == 1
    m = re.search(r"error\[(E20[89])\]: more than \d+ fact messages in flight", r.output)
    assert m, r.output
    assert "busiest links r" in r.output and "by predicate: path" in r.output


def test_growth_at_one_instant_is_bounded_by_the_firings_limit():
    r = run(PROGRAMS / "path_explosion.rmr", "--robots", 12, "--until", 5,
            "--max-firings-per-instant", 500, "--max-in-flight", 10 ** 6,
            "--max-in-flight-link", 10 ** 6)
    assert r.exit_code == 1
    assert re.search(r"error\[E210\]: more than 500 rule firings at the virtual instant "
                     r"t=[0-9.]+s .*most firings at r\d+ \d+.*outputs by predicate: path",
                     r.output), r.output


def test_the_per_link_limit_names_the_link():
    r = run(PROGRAMS / "path_explosion.rmr", "--robots", 12, "--max-in-flight-link", 20)
    assert r.exit_code == 1
    assert re.search(r"error\[E208\]: more than 20 fact messages in flight on the link "
                     r"r\d+->r\d+", r.output), r.output


def test_the_wall_clock_budget_ends_a_run():
    r = run(PROGRAMS / "path_explosion.rmr", "--robots", 12, "--wall-limit", 0.001,
            "--max-in-flight", 10 ** 6, "--max-in-flight-link", 10 ** 6)
    assert r.exit_code == 1
    assert "error[E211]: the run took more than 0.001 s of wall time" in r.output
    assert "most firings: r" in r.output


def test_limits_come_from_the_scenario_too(tmp_path):
    path = scenario(tmp_path, f'program = "{PROGRAMS / "path_explosion.rmr"}"\nrobots = 12\n'
                              "[limits]\nin_flight_per_link = 5\n")
    r = run(path, "--include-path", str(PROGRAMS))      # the program is outside tmp_path
    assert r.exit_code == 1 and "error[E208]: more than 5 fact messages" in r.output


# ---------------------------------------------------------------- smaller


def test_an_empty_program_shows_its_w006(tmp_path):
    empty = tmp_path / "empty.rmr"
    empty.write_text("", encoding="utf-8")
    r = run(empty)
    assert "warning[W006]" in r.output
    assert r.exit_code == 0


def test_the_tables_never_print_a_program_string_raw(tmp_path):
    # found by fuzz_bytecode (crashes/bytecode/ff2b0cb2c35540ad.bin): string
    # constants reached the terminal raw; also rich markup in a string
    prog = tmp_path / "s.rmr"
    prog.write_text('type say(robot, string).\nsay(R, "a\\nb[red]x[/red]").\n', encoding="utf-8")
    r = run(prog, "--robots", 1)
    assert r.exit_code == 0, r.output
    assert "[red]x[/red]" in r.output                  # markup shown, not applied
    assert not re.search("[\x00-\x08\x0b-\x1f\x7f-\x9f]", r.output)
    j = run(prog, "--robots", 1, "--json")
    assert j.stdout.isascii()


def test_a_scenario_cannot_reach_files_outside_its_tree(tmp_path):
    """`program =` and `world =` are confined like includes (issue 11)."""
    from click.testing import CliRunner

    from rmr.cli.rmr import rmr
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "prog.rmr").write_text("p(r1).\np(R) -o q(R).\n")
    (tmp_path / "proj").mkdir()
    scenario = tmp_path / "proj" / "run.toml"
    scenario.write_text('robots = 1\nprogram = "/etc/passwd"\n')
    r = CliRunner().invoke(rmr, ["run", str(scenario)])
    assert r.exit_code == 1 and "E207" in r.output and f"{scenario}:2:" in r.output
    assert "root:" not in r.output                      # nothing of the file is shown
    scenario.write_text('robots = 1\nprogram = "../outside/prog.rmr"\n')
    refused = CliRunner().invoke(rmr, ["run", str(scenario)])
    assert refused.exit_code == 1 and "outside the scenario's directory tree" in refused.output
    allowed = CliRunner().invoke(rmr, ["run", str(scenario), "--json",
                                       "--include-path", str(tmp_path / "outside")])
    assert allowed.exit_code == 0, allowed.output
    assert '"q(r1)"' in allowed.output
