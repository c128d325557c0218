"""Robots as processes on Zenoh (rmr/net), all on loopback, in one run:

  latency    fact hop latency through two `rmr robot` processes (a token
             passed back and forth, one VM firing per hop), p50/p99, against
             raw Zenoh pub/sub ping-pong between two processes in the same run
             (rounds alternating the two)
  throughput sustained facts/s from one robot process to another
  signing    Ed25519 sign and verify per datagram (closed fleet), in-process
  ring       wall time of a 16-process token ring against the logical fleet

    python bench/bench_transport.py [--hops 400] [--facts 1000] [--robots 16] [--rounds 3]
                                    [--markdown]

It prints one Markdown table (docs/distributed.md); `--markdown` says so
to bench/docblocks.py and changes nothing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rmr.net import codec, launcher  # noqa: E402
from rmr.net.auth import new_key  # noqa: E402
from rmr.net.launcher import Watcher, ZenohFleet  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
WARMUP = 20            # first hops / pings of a round, not counted


def compile_program(text: str, out: Path) -> Path:
    src = out.with_suffix(".rmr")
    src.write_text(text)
    subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", "compile", str(src), "-o", str(out),
                    "-q"], check=True, cwd=ROOT)
    return out


def percentile(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def traced_fleet(program: Path, robots: tuple[str, ...], name: str, workdir: Path):
    """Start a fleet whose robots write traces; returns (fleet, trace paths)."""
    fleet = ZenohFleet(program, robots, fleet=name)
    fleet.start_router()
    time.sleep(0.3)
    traces = {}
    for rid in robots:
        traces[rid] = workdir / f"{name}-{rid}.jsonl"
        argv = [sys.executable, "-m", "rmr.cli.rmr", "robot", str(program), "--id", rid,
                "--fleet", name, "--connect", fleet.endpoint, "--robots", ",".join(robots),
                "--epoch", repr(fleet.epoch), "--trace", str(traces[rid])]
        fleet.procs[rid] = fleet._spawn(argv, f"{rid}.log")
    return fleet, traces


def rmr_latency(hops: int, workdir: Path, name: str = "latency") -> list[float]:
    # the token starts when r1 sees r2 alive, so no hop waits for a process to start;
    # the first WARMUP hops are left out, as raw Zenoh's first pings are
    program = compile_program(textwrap.dedent(f"""\
        include "fleet.rmr".
        !next(r1, r2). !next(r2, r1).
        alive(r1, r2) -o token(r1, {hops + WARMUP}).
        token(A, K), !next(A, B), K > 0, J = K - 1 -o token(B, J).
        """), workdir / "pingpong.rmrb")
    fleet, traces = traced_fleet(program, ("r1", "r2"), name, workdir)
    watcher = Watcher(fleet)
    try:
        if not watcher.wait_quiescent(120):
            raise SystemExit("the ping-pong fleet did not finish")
    finally:
        watcher.close()
        fleet.stop()
    sends, delivers = {}, {}
    for rid, path in traces.items():
        for line in path.read_text().splitlines():
            e = json.loads(line)
            if e["event"] == "send":
                sends[(e["robot"], e["to"], e["seq"])] = e["wall"]
            elif e["event"] == "deliver":
                delivers[(e["robot"], e["to"], e["seq"])] = e["wall"]
    hops = sorted((sends[k], delivers[k]) for k in sends if k in delivers)
    return [(d - t) * 1000 for t, d in hops[WARMUP:]]


RAW_PONG = """
import sys, time, zenoh, json
c = zenoh.Config(); c.insert_json5("mode", '"peer"')
c.insert_json5("scouting/multicast/enabled", "false")
c.insert_json5("connect/endpoints", json.dumps([sys.argv[1]]))
s = zenoh.open(c)
sub = s.declare_subscriber("raw/ping", lambda x: s.put("raw/pong", x.payload.to_bytes()))
time.sleep(float(sys.argv[2]))
"""


def raw_latency(n: int, endpoint: str) -> list[float]:
    pong = subprocess.Popen([sys.executable, "-c", RAW_PONG, endpoint, str(30)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    import threading

    import zenoh
    from rmr.net.session import config, open_session
    s = open_session(config("peer", connect=[endpoint]))
    got = threading.Event()
    s.declare_subscriber("raw/pong", lambda x: got.set())
    time.sleep(1.0)
    one_way = []
    try:
        for i in range(n + WARMUP):
            got.clear()
            t = time.perf_counter()
            s.put("raw/ping", b"x" * 120)
            if not got.wait(2.0):
                continue
            if i >= WARMUP:
                one_way.append((time.perf_counter() - t) * 500)   # half the round trip, ms
    finally:
        s.close()
        pong.kill()
    return one_way


def throughput(facts: int, workdir: Path) -> float:
    program = compile_program(textwrap.dedent(f"""\
        !peer(r1, r2).
        count(r1, {facts}).
        count(A, K), !peer(A, B), K > 0, J = K - 1 -o count(A, J), got(B, K).
        got(B, K) -o !seen(B, K).
        """), workdir / "stream.rmrb")
    fleet, traces = traced_fleet(program, ("r1", "r2"), "stream", workdir)
    watcher = Watcher(fleet)
    try:
        if not watcher.wait_quiescent(300):
            raise SystemExit("the stream fleet did not finish")
        seen = sum(f.startswith("!seen(") for f in watcher.state("r2")["robot"]["facts"])
    finally:
        watcher.close()
        fleet.stop()
    assert seen == facts, (seen, facts)
    events = [json.loads(line) for p in traces.values() for line in p.read_text().splitlines()]
    first = min(e["wall"] for e in events if e["event"] == "send")
    last = max(e["wall"] for e in events if e["event"] == "deliver")
    return facts / (last - first)


def signing(n: int) -> tuple[float, float, float, float]:
    """µs per datagram: Ed25519 sign, verify (over the codec's bytes), and
    the binary codec's encode and decode of one token datagram."""
    key = new_key()
    pub = key.public_key()
    d = codec.Datagram("lab", "r1", 1, "r2", 1, "data", 7, ("token", ("r2", 12)))
    body = codec.encode(d)
    t = time.perf_counter()
    sigs = [key.sign(body) for _ in range(n)]
    t_sign = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for s in sigs:
        pub.verify(s, body)
    t_verify = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for _ in range(n):
        codec.encode(d)
    t_encode = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for _ in range(n):
        codec.decode(body)
    t_decode = (time.perf_counter() - t) / n
    return t_sign * 1e6, t_verify * 1e6, t_encode * 1e6, t_decode * 1e6


def ring(robots: int, workdir: Path) -> tuple[float, float]:
    program = ROOT / "samples/token_ring.rmr"
    data = compile_program(program.read_text(), workdir / "ring.rmrb").read_bytes()
    t = time.perf_counter()
    launcher.run_fleet(data, tuple(f"r{i}" for i in range(1, robots + 1)), limit_s=120)
    zenoh_wall = time.perf_counter() - t
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run", str(program), "--robots",
                    str(robots), "--json"], check=True, capture_output=True, cwd=ROOT)
    logical_wall = time.perf_counter() - t
    return zenoh_wall, logical_wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hops", type=int, default=400)
    ap.add_argument("--facts", type=int, default=1000,
                    help="facts streamed r1 -> r2 (under the 1,024-per-link in-flight limit)")
    ap.add_argument("--robots", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3,
                    help="latency rounds, rmr and raw Zenoh alternating")
    ap.add_argument("--markdown", action="store_true",
                    help="the output is already the Markdown table (for bench/docblocks.py)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        workdir = Path(d)
        # rounds alternate the two, so that a change of the machine's load
        # between them weighs on both alike
        lat, raw = [], []
        for i in range(args.rounds):
            lat += rmr_latency(args.hops, workdir, f"latency{i}")
            router = ZenohFleet(workdir / "none", ())
            router.start_router()
            time.sleep(0.3)
            try:
                raw += raw_latency(args.hops, router.endpoint)
            finally:
                router.stop()
        fps = throughput(args.facts, workdir)
        zw, lw = ring(args.robots, workdir)
    s_us, v_us, e_us, d_us = signing(2000)
    p50, p99 = percentile(lat, 50), percentile(lat, 99)
    r50, r99 = percentile(raw, 50), percentile(raw, 99)
    print(f"| measure | rmr robot | raw Zenoh | ratio |")
    print(f"| --- | ---: | ---: | ---: |")
    print(f"| hop latency p50 (ms, {len(lat)} hops, {args.rounds} rounds) | {p50:.3f} | {r50:.3f} | {p50 / r50:.2f} |")
    print(f"| hop latency p99 (ms) | {p99:.3f} | {r99:.3f} | {p99 / r99:.2f} |")
    print(f"| sustained facts/s, r1 -> r2 | {fps:,.0f} | | |")
    print(f"| Ed25519 sign / verify per datagram (µs) | {s_us:.1f} / {v_us:.1f} | | |")
    print(f"| codec encode / decode per datagram (µs) | {e_us:.1f} / {d_us:.1f} | | |")
    print(f"| token ring, {args.robots} processes vs logical fleet (wall s) | {zw:.2f} | "
          f"{lw:.2f} (logical) | {zw / lw:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
