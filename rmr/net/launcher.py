"""`rmr run --transport zenoh`: a fleet of robot processes on this machine.

It starts a Zenoh router on a free loopback port and N `rmr robot`
processes connected to it, all with one epoch (t = 0) and the run's seed;
it watches their status until the fleet is quiescent — every robot alive
and started, no event pending at any robot (no action running, no timer,
no retransmission), nothing in flight, and every fact message sent
delivered — on two readings in a row, or until the wall-clock limit;
then it asks each robot for its final state (a Zenoh query), tells the
fleet to stop, and returns the same RunResult as the logical fleet.

Invariant: every process it starts is in its own process group and is
ended (SIGTERM, then SIGKILL) before run_fleet returns, whatever happens.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from rmr.fleet.fleet import RobotReport, RunResult
from rmr.net import keys
from rmr.net.session import config as session_config, open_session
from rmr.vm.errors import VMFault, Where

QUIET_READINGS = 2
POLL_S = 0.2


class LaunchError(Exception):
    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _python() -> list[str]:
    return [sys.executable, "-m", "rmr.cli.rmr"]


@dataclass
class ZenohFleet:
    """The processes of one local Zenoh fleet (also driven by the tests:
    kill a robot, restart the router, ...)."""
    program: Path
    robots: tuple[str, ...]
    seed: int = 0
    fleet: str = "fleet"
    loss: float = 0.0
    world: str | None = None
    trust: str | None = None               # fleet directory of a closed fleet
    tls: str | None = None                 # fleet directory with tls/ certificates
    trace_dir: Path | None = None          # each robot traces to trace_dir/ID.jsonl
    epoch: float = field(default_factory=time.time)
    port: int = field(default_factory=free_port)
    router: subprocess.Popen | None = None
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    logs: Path = field(default_factory=lambda: Path(tempfile.mkdtemp(prefix="rmr-zenoh-")))

    @property
    def endpoint(self) -> str:
        return f"{'tls' if self.tls else 'tcp'}/127.0.0.1:{self.port}"

    def _spawn(self, argv: list[str], log: str) -> subprocess.Popen:
        out = open(self.logs / log, "ab")
        return subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out, stderr=out,
                                start_new_session=True, env={**os.environ, "NO_COLOR": "1"})

    def start_router(self) -> None:
        argv = [*_python(), "router", "--listen", self.endpoint]
        if self.tls:
            argv += ["--tls", self.tls]
        self.router = self._spawn(argv, "router.log")

    def start_robot(self, rid: str) -> None:
        argv = [*_python(), "robot", str(self.program), "--id", rid, "--fleet", self.fleet,
                "--connect", self.endpoint, "--robots", ",".join(self.robots),
                "--seed", str(self.seed), "--epoch", repr(self.epoch)]
        if self.loss:
            argv += ["--inject-loss", str(self.loss)]
        if self.world:
            argv += ["--world", self.world]
        if self.trust:
            argv += ["--trust", self.trust, "--key", str(Path(self.trust) / "keys" / f"{rid}.key")]
        if self.tls:
            argv += ["--tls", self.tls]
        if self.trace_dir is not None:
            argv += ["--trace", str(self.trace(rid))]
        self.procs[rid] = self._spawn(argv, f"{rid}.log")

    def trace(self, rid: str) -> Path:
        return Path(self.trace_dir) / f"{rid}.jsonl"

    def trace_events(self, rid: str) -> list[dict]:
        """The robot's trace so far (its loop writes it when it wakes)."""
        p = self.trace(rid)
        if not p.exists():
            return []
        out = []
        for line in p.read_text(errors="replace").splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                pass                          # a line being written
        return out

    def start(self) -> None:
        self.start_router()
        time.sleep(0.3)
        for rid in self.robots:
            self.start_robot(rid)

    def kill(self, proc: subprocess.Popen | None, sig: int = signal.SIGKILL) -> None:
        if proc is None or proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, grace_s: float = 5.0) -> None:
        for p in [*self.procs.values(), self.router]:
            self.kill(p, signal.SIGTERM)
        deadline = time.time() + grace_s
        for p in [*self.procs.values(), self.router]:
            if p is None:
                continue
            try:
                p.wait(max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                self.kill(p, signal.SIGKILL)
                p.wait(5)

    def log(self, rid: str) -> str:
        p = self.logs / f"{rid}.log"
        return p.read_text(errors="replace") if p.exists() else ""


def _open_retrying(cfg, within_s: float = 10.0):
    """A client session to a router that may still be starting."""
    from rmr.net.session import SessionError
    deadline = time.time() + within_s
    while True:
        try:
            return open_session(cfg)
        except SessionError:
            if time.time() > deadline:
                raise
            time.sleep(0.2)


class Watcher:
    """The launcher's own Zenoh session: robots' statuses, state queries."""

    def __init__(self, fleet: ZenohFleet) -> None:
        self.fleet = fleet
        tls = None
        if fleet.tls:
            from rmr.net.tls import tls_settings
            tls = tls_settings(fleet.tls, "router")
        self.session = _open_retrying(session_config("client", connect=[fleet.endpoint], tls=tls))
        self.statuses: dict[str, dict] = {}
        self.tokens: set[str] = set()           # liveliness keys: robot and incarnation
        self._lock = threading.Lock()
        self._subs = [
            self.session.declare_subscriber(keys.status(fleet.fleet), self._on_status),
            self.session.liveliness().declare_subscriber(keys.alive(fleet.fleet, "**"),
                                                         self._on_alive, history=True),
        ]

    def _on_status(self, sample) -> None:
        try:
            st = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        if isinstance(st, dict) and st.get("robot") in self.fleet.robots:
            with self._lock:
                self.statuses[st["robot"]] = st

    def _on_alive(self, sample) -> None:
        key = str(sample.key_expr)
        parts = key.split("/")
        if len(parts) != 5:
            return
        if str(sample.kind).endswith("PUT"):
            with self._lock:
                self.tokens.add(key)
        else:       # confirmed by a query, as robots do (robot.py: _confirm_gone)
            threading.Thread(target=self._confirm_gone, args=(key,), daemon=True).start()

    def _confirm_gone(self, key: str) -> None:
        try:
            still = any(r.ok is not None for r in self.session.liveliness().get(key, timeout=0.5))
        except Exception:  # noqa: BLE001 - a closing session
            still = False
        if not still:
            with self._lock:
                self.tokens.discard(key)

    def quiet(self) -> tuple | None:
        """A fingerprint of the fleet when it looks quiescent, else None."""
        with self._lock:
            sts = [self.statuses.get(r) for r in self.fleet.robots]
            alive = {k.split("/")[3] for k in self.tokens}
        if any(s is None or not s["started"] for s in sts) or alive != set(self.fleet.robots):
            return None
        if any(s["pending"] or s["in_flight"] or s["running"] for s in sts):
            return None
        if sum(s["sent"] for s in sts) != sum(s["delivered"] for s in sts):
            return None
        return tuple((s["robot"], s["inc"], s["events"], s["sent"], s["delivered"]) for s in sts)

    def wait_quiescent(self, limit_s: float) -> bool:
        deadline = time.time() + limit_s
        last, same = None, 0
        while time.time() < deadline:
            fp = self.quiet()
            if fp is not None and fp == last:
                same += 1
                if same >= QUIET_READINGS:
                    return True
            else:
                same = 0
            last = fp
            for rid, p in self.fleet.procs.items():
                if p.poll() is not None:
                    raise LaunchError("E251", f"robot process {rid} exited with status "
                                      f"{p.returncode}: {self.fleet.log(rid)[-600:]}")
            time.sleep(POLL_S)
        return False

    def state(self, rid: str) -> dict:
        for _ in range(3):
            for reply in self.session.get(keys.state(self.fleet.fleet, rid), timeout=5.0):
                if reply.ok is not None:
                    return json.loads(reply.ok.payload.to_bytes())
            time.sleep(0.2)
        raise LaunchError("E251", f"robot {rid} did not answer for its state")

    def stop_fleet(self) -> None:
        self.session.put(keys.control(self.fleet.fleet), b"stop")

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        self.session.close()


@dataclass
class ZenohResult:
    result: RunResult
    rejected: dict[str, dict[str, int]]
    quiescent: bool
    wall_s: float

    def as_json(self) -> dict:
        doc = self.result.as_json()
        doc["transport"] = {"kind": "zenoh", "quiescent": self.quiescent,
                            "wall_seconds": round(self.wall_s, 3), "rejected": self.rejected}
        return doc


def collect(watcher: Watcher, robots: tuple[str, ...], seed: int, quiescent: bool,
            started: float) -> ZenohResult:
    states = {rid: watcher.state(rid) for rid in robots}
    reports, faults, warnings = [], [], []
    assertions: list[dict] = []
    network: dict[str, int] = {}
    for rid in robots:
        st = states[rid]
        r = st["robot"]
        fault = _fault(r.get("error"))
        if fault:
            faults.append(fault)
        reports.append(RobotReport(r["id"], r["facts"], r["actions"], r["firings"], fault))
        for k, v in st["network"].items():
            network[k] = network.get(k, 0) + v
        for w in st["warnings"]:
            if w not in warnings:
                warnings.append(w)
        for i, a in enumerate(st["assertions"]):
            if i == len(assertions):
                assertions.append(dict(a))
            else:
                for k in ("met", "violated", "pending"):
                    assertions[i][k] += a[k]
    time_ms = round(max(states[r]["time"] for r in robots) * 1000)
    result = RunResult(seed, reports, assertions, network, time_ms, warnings,
                       sum(states[r]["events"] for r in robots), faults)
    return ZenohResult(result, {r: states[r]["rejected"] for r in robots}, quiescent,
                       time.time() - started)


def _fault(doc: dict | None) -> VMFault | None:
    if not doc:
        return None
    where = Where(doc["rule"] or "", doc.get("file") or "<no debug info>", doc.get("line") or 0)
    return VMFault(doc["code"], doc["message"], doc["robot"], where if doc["rule"] else None,
                   round(doc["t"] * 1000))


def run_fleet(program_bytes: bytes, robots: tuple[str, ...], *, seed: int = 0,
              limit_s: float = 60.0, loss: float = 0.0, world: str | None = None,
              trust: str | None = None, fleet_name: str | None = None) -> ZenohResult:
    """Run the program on len(robots) robot processes; see the module docstring."""
    workdir = Path(tempfile.mkdtemp(prefix="rmr-fleet-"))
    program = workdir / "program.rmrb"
    program.write_bytes(program_bytes)
    if trust:
        from rmr.net.auth import read_key, sign_bytecode
        owner = read_key(Path(trust) / "owner.key")
        program.with_suffix(".rmrb.sig").write_bytes(sign_bytecode(program_bytes, owner))
    name = fleet_name or f"run{os.getpid()}x{int(time.time() * 1000) % 100000}"
    fleet = ZenohFleet(program, robots, seed=seed, fleet=name, loss=loss, world=world,
                       trust=trust)
    started = time.time()
    watcher = None
    try:
        fleet.start()
        watcher = Watcher(fleet)
        quiescent = watcher.wait_quiescent(limit_s)
        result = collect(watcher, robots, seed, quiescent, started)
        watcher.stop_fleet()
        return result
    finally:
        fleet.stop()
        if watcher is not None:
            watcher.close()
