"""`rmr run --transport zenoh`: the run command's side of rmr/net/launcher.py."""

from __future__ import annotations

import json
from pathlib import Path

import click

from rmr.cli.run_cmd import RunError, _report_faults, compile_source, print_summary, robot_names


def run_on_zenoh(program: str, robots, seed, until, loss, world, as_json, renderer) -> int:
    from rmr.net.launcher import LaunchError, run_fleet
    from rmr.net.session import SessionError

    if program.endswith(".toml"):
        raise RunError("E250", "--transport zenoh runs a program (.rmr or .rmrb), not a scenario")
    if program.endswith(".rmrb"):
        try:
            data = Path(program).read_bytes()
        except OSError as e:
            raise RunError("E207", f"cannot read {program}: {e.strerror}") from None
    else:
        data = compile_source(program, renderer)
    if loss is not None and not 0.0 <= loss < 1.0:
        raise RunError("E207", "--loss is a probability, 0 <= P < 1")
    if until is not None and not (until > 0 and until < 86400):
        raise RunError("E207", "--until is the wall-clock limit in seconds, 0 < T < 86400")
    names = robot_names(robots if robots is not None else 3)
    try:
        run = run_fleet(data, names, seed=seed or 0, limit_s=until or 60.0, loss=loss or 0.0,
                        world=world)
    except (LaunchError, SessionError) as e:
        raise RunError(e.code, e.message) from None
    if as_json:
        click.echo(json.dumps(run.as_json(), ensure_ascii=False))
    else:
        print_summary(run.result, None, None)
        rejected = {r: c for r, c in run.rejected.items() if c}
        if rejected:
            click.echo("rejected datagrams: " + "; ".join(
                f"{r}: " + ", ".join(f"{k} {v}" for k, v in c.items()) for r, c in rejected.items()))
    status = _report_faults(run.result, renderer)
    if not run.quiescent:
        click.echo(f"error[E252]: the fleet was still busy after {until or 60.0:g} s of wall "
                   "time", err=True)
        status = 1
    return status
