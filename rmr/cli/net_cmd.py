"""`rmr robot`, `rmr router` and `rmr fleet`: robots as processes on Zenoh
(rmr/net), and the keys of a closed fleet."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import click

from rmr.cli.base import FilePath


class NetCliError(click.ClickException):
    """A coded error of the distributed commands; exit status 1."""
    exit_code = 1

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code

    def format_message(self) -> str:
        return f"[{self.code}] {self.message}"

    def show(self, file=None) -> None:
        click.echo(f"error[{self.code}]: {self.message}", err=True)


ROBOT_LIFETIME_S = 10 * 365 * 24 * 3600.0    # "no wall-clock limit" for a robot process


def _csv(value: str | None) -> tuple[str, ...]:
    return tuple(x for x in (value or "").split(",") if x)


def load_robot_program(path: str, trust: str | None):
    """The program of one robot: verified bytecode; in a closed fleet only
    bytecode signed by the fleet's owner."""
    from rmr.cli.run_cmd import RunError, compile_source
    from rmr.codegen.decode import decode
    from rmr.codegen.verify import BytecodeError
    from rmr.diagnostics.render import Renderer
    from rmr.net.auth import AuthError, check_bytecode, load_roster
    from rmr.vm.errors import LoadError
    from rmr.vm.machine import LoadedProgram

    roster = None
    try:
        if path.endswith(".rmrb"):
            try:
                data = Path(path).read_bytes()
            except OSError as e:
                raise NetCliError("E115", f"cannot read {path}: {e.strerror}") from None
        else:
            if trust:
                raise NetCliError("E130", f"{path}: a closed fleet runs only signed bytecode; "
                                  "compile it with `rmrc compile --sign owner.key`")
            data = compile_source(path, Renderer(color=False))
        if trust:
            roster = load_roster(trust)
            check_bytecode(data, path, roster)
        program = LoadedProgram(decode(data))
    except RunError as e:
        raise NetCliError(e.code or "E201", e.message) from None
    except AuthError as e:
        raise NetCliError(e.code, e.message) from None
    except BytecodeError as e:
        raise NetCliError(e.code, f"{path}: invalid bytecode: {e}") from None
    except LoadError as e:
        raise NetCliError("E201", f"{path}: {e}") from None
    return program, roster


@click.command("robot")
@click.argument("program", type=FilePath(dir_okay=False))
@click.option("--id", "rid", required=True, help="This robot's id (e.g. r1).")
@click.option("--fleet", "fleet", required=True, help="The fleet's name (Zenoh key prefix).")
@click.option("--robots", default=None,
              help="Every robot of the fleet, comma-separated [the roster's, else this one].")
@click.option("--connect", multiple=True, help="Zenoh endpoint to connect to (a router or peer).")
@click.option("--listen", multiple=True, help="Zenoh endpoint to listen on [tcp/127.0.0.1:0].")
@click.option("--multicast", is_flag=True, help="Turn Zenoh multicast scouting on (off by default).")
@click.option("--mode", type=click.Choice(["peer", "client"]), default="peer", show_default=True)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the robot's PRNG.")
@click.option("--epoch", type=float, default=None,
              help="Wall-clock time (Unix seconds) of the fleet's t = 0 [process start].")
@click.option("--world", default=None, help="Logical world TOML (areas, travel times).")
@click.option("--driver", type=click.Choice(["logical", "bridge"]), default="logical",
              show_default=True, help="Actions: fixed delays, or published for real hardware.")
@click.option("--trust", default=None,
              help="Fleet directory of a closed fleet: only its roster's signed facts and "
                   "signed bytecode are accepted.")
@click.option("--key", "key_path", default=None, help="This robot's private key (closed fleet).")
@click.option("--inject-loss", type=float, default=0.0,
              help="Tests: drop this share of outgoing datagrams.")
@click.option("--trace", "trace_path", default=None, help="Write one JSON line per event here.")
@click.option("--tls", "tls_dir", default=None,
              help="Fleet directory whose tls/ certificates (rmr fleet certs) secure the links: "
                   "mutual TLS on tls/ endpoints.")
def robot(program, rid, fleet, robots, connect, listen, multicast, mode, seed, epoch, world,
          driver, trust, key_path, inject_loss, trace_path, tls_dir):
    """Run one robot of a fleet as this process, until SIGINT/SIGTERM or the
    fleet's stop command."""
    from rmr.fleet.fleet import FleetConfig, FleetError, FleetLimits
    from rmr.fleet.world import DEFAULT_WORLD, WorldError, load_world
    from rmr.net.auth import AuthError, public_hex, read_key
    from rmr.net.keys import check_name
    from rmr.net.robot import (NodeOptions, RobotNode, TraceBuffer, new_incarnation,
                               open_robot_session)
    from rmr.net.session import SessionError

    try:
        check_name("fleet", fleet)
        check_name("robot", rid)
    except ValueError as e:
        raise NetCliError("E250", str(e)) from None
    if not 0.0 <= inject_loss < 1.0:
        raise NetCliError("E250", "--inject-loss is a probability, 0 <= P < 1")
    loaded, roster = load_robot_program(program, trust)
    key = None
    if roster is not None:
        if not key_path:
            raise NetCliError("E134", "a robot of a closed fleet needs its --key")
        try:
            key = read_key(key_path)
        except AuthError as e:
            raise NetCliError(e.code, e.message) from None
        if roster.robots.get(rid) != public_hex(key):
            raise NetCliError("E132", f"{key_path} is not the key the roster has for {rid}")
    members = _csv(robots) or (tuple(roster.robots) if roster else (rid,))
    if rid not in members:
        raise NetCliError("E250", f"robot {rid} is not in the fleet ({', '.join(members)})")
    try:
        the_world = load_world(world) if world else DEFAULT_WORLD
    except WorldError as e:
        raise NetCliError("E207", str(e)) from None
    # a robot process runs as long as the robot does: no wall-clock budget (E211);
    # the fleet's growth limits (E208-E210) still hold
    config = FleetConfig(robots=members, seed=seed, world=the_world,
                         limits=FleetLimits(wall_seconds=ROBOT_LIFETIME_S))
    options = NodeOptions(fleet, rid, new_incarnation(), epoch if epoch is not None else time.time(),
                          roster, key, inject_loss, driver)
    # buffered: written when the robot's loop wakes, never on a datagram's path
    trace = TraceBuffer(trace_path) if trace_path else None
    try:
        session = open_robot_session(connect, listen, multicast, mode, tls=_tls(tls_dir, rid))
    except SessionError as e:
        raise NetCliError(e.code, e.message) from None
    try:
        try:
            node = RobotNode(loaded, config, options, session, trace)
        except FleetError as e:
            raise NetCliError(e.code, e.message) from None
        node.install_signal_handlers()
        node.serve()
        if node.limit_error is not None:
            raise NetCliError(node.limit_error.code, node.limit_error.message)
    finally:
        session.close()
        if trace:
            trace.close()


def _tls(tls_dir: str | None, node: str) -> dict | None:
    if not tls_dir:
        return None
    from rmr.net.tls import tls_settings
    try:
        return tls_settings(tls_dir, node)
    except FileNotFoundError as e:
        raise NetCliError("E250", str(e)) from None


@click.command("router")
@click.option("--listen", multiple=True, required=True,
              help="Endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).")
@click.option("--connect", multiple=True, help="Other routers to connect to.")
@click.option("--tls", "tls_dir", default=None,
              help="Fleet directory whose tls/ certificates secure the links (mutual TLS).")
def router(listen, connect, tls_dir):
    """Run a Zenoh router, for fleets that span machines, until SIGINT/SIGTERM."""
    import signal
    import threading

    from rmr.net.session import SessionError, config, open_session
    try:
        session = open_session(config("router", listen=listen, connect=connect,
                                      tls=_tls(tls_dir, "router")))
    except SessionError as e:
        raise NetCliError(e.code, e.message) from None
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    click.echo(f"router listening on {', '.join(listen)}", err=True)
    try:
        while not stop.wait(0.5):
            pass
    finally:
        session.close()


@click.group("fleet")
def fleet():
    """Keys and roster of a closed fleet (Ed25519)."""


@fleet.command("init")
@click.argument("name")
@click.option("--home", default=None, help="Where fleets live [$RMR_FLEET_HOME or ~/.rmr/fleets].")
def fleet_init(name, home):
    """Make fleet NAME: an owner key and an empty signed roster."""
    from rmr.net.auth import AuthError, init_fleet
    try:
        d = init_fleet(name, home)
    except (AuthError, ValueError) as e:
        raise NetCliError(getattr(e, "code", "E250"), getattr(e, "message", str(e))) from None
    click.echo(f"fleet {name}: {d} (owner key {d / 'owner.key'})")


@fleet.command("add")
@click.argument("name")
@click.argument("robot_id")
@click.option("--home", default=None, help="Where fleets live [$RMR_FLEET_HOME or ~/.rmr/fleets].")
def fleet_add(name, robot_id, home):
    """Make a key for robot ROBOT_ID and add it to fleet NAME's roster."""
    from rmr.net.auth import AuthError, add_robot, fleet_home
    try:
        path = add_robot(name, robot_id, home)
    except (AuthError, ValueError) as e:
        raise NetCliError(getattr(e, "code", "E250"), getattr(e, "message", str(e))) from None
    click.echo(f"robot {robot_id} of fleet {name}: key {path}")


@fleet.command("show")
@click.argument("name")
@click.option("--home", default=None, help="Where fleets live [$RMR_FLEET_HOME or ~/.rmr/fleets].")
def fleet_show(name, home):
    """Print fleet NAME's verified roster."""
    from rmr.net.auth import AuthError, fleet_home, load_roster
    try:
        roster = load_roster(fleet_home(home) / name)
    except AuthError as e:
        raise NetCliError(e.code, e.message) from None
    click.echo(json.dumps({"fleet": roster.fleet, "owner": roster.owner,
                           "robots": roster.robots}, indent=2))


@fleet.command("certs")
@click.argument("name")
@click.option("--home", default=None, help="Where fleets live [$RMR_FLEET_HOME or ~/.rmr/fleets].")
@click.option("--san", multiple=True, help="Another host name or address the certificates name.")
def fleet_certs(name, home, san):
    """Make fleet NAME's TLS CA and a certificate for its router and each robot."""
    from rmr.net.auth import AuthError, fleet_home, load_roster
    from rmr.net.tls import make_certs
    d = fleet_home(home) / name
    try:
        roster = load_roster(d)
    except AuthError as e:
        raise NetCliError(e.code, e.message) from None
    out = make_certs(d, sorted(roster.robots), list(san))
    click.echo(f"fleet {name}: TLS CA and certificates for router, "
               f"{', '.join(sorted(roster.robots))} in {out}")
