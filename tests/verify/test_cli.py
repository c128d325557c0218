"""`rmrc verify` and `rmr run --replay-choices` from the command line, and
the editor's quick check."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.cli.rmrc import rmrc
from rmr.verify import quick_check
from tests.vm.support import SAMPLES

PROGRAMS = Path(__file__).parent / "programs"


def rmrc_verify(*args):
    """rmrc verify in a scratch directory: a choice file it saves by default
    (PROGRAM-stem.choices.json in the working directory) stays out of the tree."""
    runner = CliRunner()
    with runner.isolated_filesystem():
        return runner.invoke(rmrc, ["verify", *map(str, args)])


def test_a_violation_exits_1_with_json_a_choice_file_and_a_replayable_run(tmp_path):
    choices = tmp_path / "c.json"
    trace = tmp_path / "cex.jsonl"
    r = rmrc_verify(PROGRAMS / "delivery_order.rmr", "--robots", 3, "--format", "json",
                    "--choices", choices, "--trace", trace)
    assert r.exit_code == 1, r.output
    data = json.loads(r.stdout)
    bad = [p for p in data["properties"] if p["holds"] is False]
    assert [(p["property"], p["code"], p["counterexample"]["length"]) for p in bad] == \
        [("assertion 0", "E503", 7)]
    assert data["complete"] and data["choices"] == str(choices)
    saved = json.loads(choices.read_text())
    assert len(saved["steps"]) == 7 and saved["violation"]["code"] == "E503"
    # rmr run replays exactly that run: the same trace, the violation at the end
    replay_trace = tmp_path / "replay.jsonl"
    view = tmp_path / "view.html"
    run = CliRunner().invoke(rmr, [
        "run", str(PROGRAMS / "delivery_order.rmr"), "--robots", "3", "--replay-choices",
        str(choices), "--json", "--trace", str(replay_trace), "--view", str(view)])
    assert run.exit_code == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["assertions"][0]["violated"] == 1
    assert out["replayed"]["steps"] == 7
    assert replay_trace.read_text() == trace.read_text()
    assert any(json.loads(line)["event"] == "assert_violated"
               for line in trace.read_text().splitlines())
    page = view.read_text()
    assert "<canvas" in page and "delivery_order.rmr" in page


def test_a_passing_program_exits_0_and_reports_state_counts():
    r = rmrc_verify(SAMPLES / "s_to_t.rmr", "--robots", 3)
    assert r.exit_code == 0, r.output
    assert "goal ?location(R, middle)" in r.stdout and "reached on every run" in r.stdout
    off = rmrc_verify(SAMPLES / "s_to_t.rmr", "--robots", 3, "--no-symmetry", "--no-por",
                      "--format", "json")
    assert json.loads(off.stdout)["states"] == 27          # 3 areas per robot, 3^3


def test_properties_in_the_languages_syntax():
    r = rmrc_verify(SAMPLES / "countdown.rmr", "--robots", 2, "--always", "not count(r1, 3)",
                    "--eventually", "done(R)", "--format", "json")
    assert r.exit_code == 1
    props = {p["property"]: p for p in json.loads(r.stdout)["properties"]}
    assert props["--always not count(r1, 3)"]["code"] == "E504"
    assert props["--always not count(r1, 3)"]["counterexample"]["length"] == 7
    assert props["--eventually done(R)"]["holds"] is True
    # a fact no run derives: the run that ends without it is the counterexample
    r = rmrc_verify(SAMPLES / "countdown.rmr", "--robots", 2, "--eventually", "count(R, 20)",
                    "--always", "not done(r1), count(r2, N), N > 5", "--format", "json")
    props = {p["property"]: p for p in json.loads(r.stdout)["properties"]}
    assert props["--eventually count(R, 20)"]["code"] == "E505"
    assert props["--eventually count(R, 20)"]["counterexample"]["length"] == 22
    # r1 counts down 10 times and records done while r2 has done at most 4 steps
    assert props["--always not done(r1), count(r2, N), N > 5"]["counterexample"]["length"] == 11


def test_a_goal_reached_on_some_runs_is_a_warning():
    r = rmrc_verify(PROGRAMS / "race_goal.rmr", "--robots", 3)
    assert r.exit_code == 0
    assert "warning[W502]" in r.stderr and "one without it: 5 steps" in r.stderr


def test_bounds_make_a_pass_a_pass_within_bounds():
    r = rmrc_verify(SAMPLES / "countdown.rmr", "--robots", 2, "--no-por", "--max-states", 10)
    assert r.exit_code == 0
    assert "W501" in r.stderr and "undecided" in r.stdout


def test_bad_input_gets_a_code_and_exit_1(tmp_path):
    cases = [
        (["--always", "count(r1"], "E506"),
        (["--action-time", "moveto=3..1"], "E507"),
        (["--max-states", "0"], "E507"),
    ]
    for args, code in cases:
        r = rmrc_verify(SAMPLES / "countdown.rmr", *args)
        assert r.exit_code == 1 and f"error[{code}]" in r.stderr, (args, r.stderr)
    bad = tmp_path / "bad.json"
    bad.write_text("{\"format\": \"rmr-choices/1\", \"robots\": [\"r1\", \"r2\"], "
                   "\"steps\": [{\"fire\": \"r1\", \"draws\": [5]}]}")
    for robots, text in (("2", "step 1 (r1 fires with draws [5]) is not possible"), ("3", "checked with robots r1, r2")):
        run = CliRunner().invoke(rmr, [
            "run", str(SAMPLES / "countdown.rmr"), "--robots", robots, "--replay-choices",
            str(bad)])
        assert run.exit_code == 1 and "error[E508]" in run.stderr and text in run.stderr
    junk = tmp_path / "junk.json"
    junk.write_text("not json")
    run = CliRunner().invoke(rmr, [
        "run", str(SAMPLES / "countdown.rmr"), "--replay-choices", str(junk)])
    assert run.exit_code == 1 and "error[E508]" in run.stderr


def test_quick_check_puts_diagnostics_on_the_assertion_and_the_goal():
    diags = quick_check(str(PROGRAMS / "delivery_order.rmr"))
    assert [(d.code, d.span.line, d.span.col) for d in diags] == [("E503", 19, 1)]
    assert "7 steps" in diags[0].message
    diags = quick_check(str(SAMPLES / "comprehension.rmr"))
    assert [(d.code, d.span.line) for d in diags] == [("W500", 20)]
    assert quick_check(str(SAMPLES / "s_to_t.rmr")) == []
    livelock = quick_check(str(PROGRAMS / "livelock.rmr"))
    assert [d.code for d in livelock] == ["E500"] and "4 steps" in livelock[0].message
