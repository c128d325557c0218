"""Native formation actions for the physical host (see rmr/sim/natives.py):
`form_line`, `form_shape`, `form_circle`, registered with `@native(name)`.

Each instance runs on ONE robot and sees only its `RobotIO`: its own noisy
pose, the robots it senses, and the radio. Whatever a group agrees on it
agrees on by radio; two robots never share an object.

Common to all three:

* Messages carry a 16-bit tag, the CRC of the action and its arguments, so
  a robot that already runs the next formation ignores the last one's late
  messages (the host routes every `form_shape` message to whatever
  `form_shape` runs). Payloads are tuples; their stated sizes count what a
  firmware would send (identifiers and sequence numbers 2 bytes,
  coordinates 4-byte floats).
* Pose: the sensed pose is noisy (the ultrasonic beacons), so a robot keeps
  a filtered estimate (dead reckoning from its own commands, blended with
  each reading) and corrects the neighbour positions it senses into that
  estimate's frame (the relative readings are exact, the noise is in the
  robot's own pose and heading).
* Driving: the natives set `io.velocity` (turn in place toward the next
  point, then drive and steer) and do their own safety, except `form_shape`
  / `form_line` which let the host plan and avoid (`io.goal`) until the
  robot is close to its slot and then position precisely themselves.

form_shape(R, Shape, Side), form_line(R, Theta, Spacing)
    1. announce: stand still 0.25 s, average the pose, then broadcast
       `pos(p_i, roster digest, in place, all in place)` every 0.2 s for
       the whole action;
    2. roster: every robot heard (with this tag) and itself. The group has
       agreed when, after at least `agree_time` (1.5 s), every member's
       latest message carries this robot's roster digest; a robot that
       hears a new member later re-plans with it (late starters);
    3. slots: shapes.py, centred on the centroid of the start positions,
       robots assigned by least total distance (Hungarian, computed alike
       by everyone); drive there;
    4. done: in place (within `tolerance`, facing Theta for a line) and
       every member's latest message says in place, or someone says all
       are; then keep broadcasting "all in place" for `linger` (0.6 s) so
       that the others learn it too, and return DONE.

form_circle(R, Clearance) -- thesis chapter 4, per robot:
    1. Algorithm 1: average the pose, broadcast hello(i, p_i) every 0.25 s
       until `hello_time` (1.5 s); N_i = Gabriel test on the announced
       positions (the same data at both ends, so links are symmetric);
    2. Algorithms 2+3: `hull.RoundGossip` over Joint(hull, FM bitmaps,
       leader) on reliable FIFO links (link.py: per-link sequence numbers,
       acks, retransmission), so radio loss costs time, not correctness;
    3. agreement and exact count (agreement.py): the leader's echo wave
       with the knowledge digest; `go(n)` when unanimous;
    4. Algorithm 4: `consensus.agree_on_circle` on the agreed hull and
       bitmaps; the slot (chord reserved per robot) is 2R + Clearance;
    5. Algorithm 5: `circle.MoveToCircle` on a virtual position that moves
       exactly as the rule says, one Act of at most `step` at a time, which
       the robot tracks; safety margin `margin`; settled robots drive
       precisely onto their position; a robot with no Act for
       `stuck_time` restarts Algorithm 5 from where it is;
    6. barrier: each robot broadcasts its status every 0.25 s with the set
       of robots it knows have settled (sets merge by union, multi-hop);
       Algorithm 6 (`circle.UniformTransformation`, with `balance`) starts
       when all n have;
    7. done: every robot's latest status (fresh) says it has been in place
       for 1 s (gaps ahead and behind within `done_tolerance`, corrections
       within `creep` per second) -- then no gap opens again -- or someone
       says "all done"; stop, linger, DONE.
    Failures (FAILED with `io.reason`, a code first): E400 no robot heard,
    E401 no agreement within `agree_timeout`, E402 a circle with fewer
    positions than robots, E403 `max_time` exceeded, E404 bad arguments.
"""

from __future__ import annotations

import math
import random
import struct
import zlib
from collections import deque
from dataclasses import dataclass
from typing import Any

from rmr.formation.agreement import AgreementEcho, digest
from rmr.formation.cardinality import Bitmaps
from rmr.formation.circle import TAU, MoveToCircle, UniformTransformation, on_circle
from rmr.formation.consensus import CircleParameters, LeaderKnowledge, agree_on_circle, fit_circle
from rmr.formation.hull import HullKnowledge, Joint, RoundGossip
from rmr.formation.link import ReliableLinks
from rmr.formation.network import Hello, gabriel_neighbours
from rmr.formation.shapes import SHAPES, assignment, shape_slots
from rmr.sim.natives import DONE, FAILED, RUNNING, NativeEnv, RobotIO, native

# ---------------------------------------------------------------- settings

CIRCLE_DEFAULTS = dict(
    l=32, k=64, gamma=1.2, fm_margin=3.0, area_bound="dilated",
    slot_radii=None,          # None: (2R + Clearance) / R, at least 2.8 when Clearance <= 0
    margin=0.02,              # m added to 2R in the motion safety checks
    catch_up=0.006,           # m: the next Act starts when the robot is this close to the last
    step=0.02,                # m, the Act-phase step of Algorithms 5 and 6
    cruise=0.5,               # share of max_speed
    hello_time=1.5, hello_period=0.25, average_time=0.25,
    quiet=0.3, retry=0.5, link_timeout=0.2, status_period=0.25,
    uniform_tolerance=0.01,   # gap to the successor within (1 + tol) 2 pi / n counts as in place
    balance=True,             # Algorithm 6 also evens out a short gap behind (circle.py)
    done_tolerance=0.02,      # gap within (1 + this) 2 pi / n counts as in place for the done test
    creep=0.01,               # m per second a robot in place may be nudged and count as settled
    on_circle=0.25,           # radial distance, in robot radii, counted as on the circle
    position_tolerance=0.004, # m, how precisely a settled robot takes its position
    still_time=1.0, linger=0.75,
    stuck_time=3.0,           # s without an Act before Algorithm 5 restarts from where the robot is
    agree_timeout=30.0, max_time=600.0,
    # after agreement the circle must form within move_time + per_robot * n
    # seconds, else E403 (a formation that cannot finish says so, long
    # before a run's time limit)
    move_time=60.0, per_robot=6.0,
    map_margin=0.03,          # m a robot's body on the circle keeps from walls and obstacles
    start_spread=0.0,         # s: each robot starts up to this late (its own seeded draw), to
                              # test robots that start the action apart
)

# the thesis' §4.4 parameters (l = 10, k = 4, gamma = 1.2, no margin,
# area of the hull of the centres, robots touching on the circle)
THESIS_CIRCLE_OPTIONS = dict(l=10, k=4, gamma=1.2, fm_margin=0.0, area_bound="thesis",
                             slot_radii=2.0)

SHAPE_DEFAULTS = dict(
    average_time=0.25, period=0.2, agree_time=1.5, tolerance=0.01, heading_tolerance=0.08,
    fine_range=0.05, cruise=0.5, linger=0.6, max_time=180.0,
)


def _options(env: NativeEnv, name: str, defaults: dict) -> dict:
    """Defaults, overridden by env.options (flat, or nested under the
    action's name); `thesis = true` selects the thesis' circle parameters."""
    raw = env.options or {}
    nested = raw.get(name)
    given = dict(nested) if isinstance(nested, dict) else {k: v for k, v in raw.items()
                                                           if not isinstance(v, dict)}
    out = dict(defaults)
    if given.pop("thesis", False) and name == "form_circle":
        out.update(THESIS_CIRCLE_OPTIONS)
    for k, v in given.items():
        if k in out:
            out[k] = v
    return out


def _tag(name: str, args: tuple) -> int:
    return zlib.crc32(repr((name,) + tuple(args)).encode()) & 0xFFFF


def _strip_robot(args: tuple, env: NativeEnv) -> tuple:
    """The host may pass the owner as the first argument; drop it."""
    args = tuple(args)
    if args and isinstance(args[0], str) and args[0] == env.robot:
        return args[1:]
    return args


def _wrap(a: float) -> float:
    return (a + math.pi) % TAU - math.pi


# ---------------------------------------------------------------- body: pose and driving

class Body:
    """A robot's filtered pose and its drive controller (differential drive:
    turn in place, then drive and steer)."""

    def __init__(self, env: NativeEnv, cruise: float, blend: float = 0.15):
        self.env = env
        self.cruise = max(1e-3, cruise * env.max_speed)
        self.blend = blend
        self.est: list[float] | None = None
        self.command = (0.0, 0.0)
        self.last_time: float | None = None
        self.io_pose = (0.0, 0.0, 0.0)

    def update(self, io: RobotIO) -> tuple[float, float, float]:
        x, y, th = io.pose
        self.io_pose = io.pose
        if self.est is None:
            self.est = [x, y, th]
        else:
            dt = max(0.0, io.time - (self.last_time or io.time))
            v, w = self.command
            ex, ey, eth = self.est
            ex += v * dt * math.cos(eth)
            ey += v * dt * math.sin(eth)
            eth += w * dt
            a = self.blend
            self.est = [ex + a * (x - ex), ey + a * (y - ey), eth + a * _wrap(th - eth)]
        self.last_time = io.time
        return tuple(self.est)

    @property
    def xy(self) -> tuple[float, float]:
        return (self.est[0], self.est[1])

    def sensed(self, io: RobotIO) -> list[tuple[str, float, float]]:
        """Neighbours in the frame of the filtered estimate."""
        px, py, pth = self.io_pose
        ex, ey, eth = self.est
        d = eth - pth
        c, s = math.cos(d), math.sin(d)
        out = []
        for rid, x, y in io.neighbours:
            rx, ry = x - px, y - py
            out.append((rid, ex + rx * c - ry * s, ey + rx * s + ry * c))
        return out

    def stop(self, io: RobotIO) -> None:
        self.command = (0.0, 0.0)
        io.velocity = (0.0, 0.0)

    def drive_to(self, io: RobotIO, target: tuple[float, float], tolerance: float,
                 speed: float | None = None) -> bool:
        """One tick toward target; True (and stopped) once within tolerance."""
        ex, ey, eth = self.est
        dx, dy = target[0] - ex, target[1] - ey
        d = math.hypot(dx, dy)
        if d <= tolerance:
            self.stop(io)
            return True
        e = _wrap(math.atan2(dy, dx) - eth)
        turn_rate = 4.0
        if abs(e) > 0.5:
            v, w = 0.0, max(-turn_rate, min(turn_rate, 5.0 * e))
        else:
            top = self.cruise if speed is None else speed
            v = min(top, 6.0 * d) * math.cos(e)
            w = max(-turn_rate, min(turn_rate, 5.0 * e))
        self.command = (v, w)
        io.velocity = (v, w)
        return False

    def turn_to(self, io: RobotIO, heading: float, tolerance: float) -> bool:
        e = _wrap(heading - self.est[2])
        if abs(e) <= tolerance:
            self.stop(io)
            return True
        w = max(-3.0, min(3.0, 4.0 * e))
        self.command = (0.0, w)
        io.velocity = (0.0, w)
        return False


def _average(samples: list[tuple[float, float]]) -> tuple[float, float]:
    return (sum(p[0] for p in samples) / len(samples), sum(p[1] for p in samples) / len(samples))


# ---------------------------------------------------------------- form_shape / form_line

POS_SIZE = 1 + 2 + 2 + 8 + 4 + 1      # kind, tag, robot, x y (float32), roster digest, flags


class FormShape:
    """One robot's part in a shape or line formation."""

    def __init__(self, name: str, shape: str, side: float, theta: float, face: float | None,
                 args: tuple, env: NativeEnv):
        self.env = env
        self.o = _options(env, name, SHAPE_DEFAULTS)
        self.shape, self.side, self.theta, self.face = shape, float(side), float(theta), face
        self.tag = _tag(name, (shape, float(side), float(theta)))
        self.body = Body(env, float(self.o["cruise"]))
        self.t0: float | None = None
        self.samples: list[tuple[float, float]] = []
        self.start: tuple[float, float] | None = None
        self.roster: dict[int, tuple[float, float]] = {}
        self.names: dict[int, str] = {env.index: env.robot}
        self.latest: dict[int, tuple[int, bool, bool]] = {}   # digest, in place, all in place
        self.next_send = 0.0
        self.plan_digest: int | None = None
        self.slot: tuple[float, float] | None = None
        self.in_place = False
        self.all_in_place_at: float | None = None
        self.sent = 0

    def _digest(self) -> int:
        data = b"".join(struct.pack("<iff", i, *self.roster[i]) for i in sorted(self.roster))
        return zlib.crc32(data)

    def tick(self, io: RobotIO) -> str:
        if self.t0 is None:
            self.t0 = io.time
        self.body.update(io)
        elapsed = io.time - self.t0
        for sender, payload in io.inbox:
            if (isinstance(payload, tuple) and len(payload) == 8 and payload[0] == "P"
                    and payload[1] == self.tag):
                _, _, idx, x, y, d, here, everyone = payload
                self.roster[idx] = (x, y)
                self.names[idx] = sender
                self.latest[idx] = (d, here, everyone)
        if elapsed > self.o["max_time"]:
            self.body.stop(io)
            io.reason = (f"E403: {self.shape} formation not reached within {self.o['max_time']} s "
                         f"({len(self.roster)} robots in the group)")
            return FAILED
        if self.start is None:                     # 1. stand still and average the pose
            self.samples.append(self.body.xy)
            self.body.stop(io)
            if elapsed < self.o["average_time"]:
                return RUNNING
            self.start = _average(self.samples)
            self.roster[self.env.index] = self.start
        my = self._digest()
        others = [i for i in self.roster if i != self.env.index]
        agreed = (elapsed >= self.o["agree_time"]
                  and all(self.latest.get(i, (None,))[0] == my for i in others))
        if agreed and self.plan_digest != my:      # 3. slots, computed alike by everyone
            ids = sorted(self.roster)
            centre = _average([self.roster[i] for i in ids])
            slots = shape_slots(self.shape, len(ids), self.side, centre, self.theta)
            chosen = assignment([self.roster[i] for i in ids], slots)
            self.slot = slots[chosen[ids.index(self.env.index)]]
            self.plan_digest = my
            self.in_place = False
        if self.slot is not None and self.plan_digest == my:
            self._drive(io)
        else:
            self.body.stop(io)
        everyone_here = self.in_place and self.plan_digest == my and agreed and (
            all(self.latest[i][1] and self.latest[i][0] == my for i in others)
            or any(self.latest[i][2] and self.latest[i][0] == my for i in others))
        if everyone_here and self.all_in_place_at is None:
            self.all_in_place_at = io.time
        if not everyone_here and self.all_in_place_at is not None and not self.in_place:
            self.all_in_place_at = None
        if io.time >= self.next_send:               # 1./4. announce
            io.send(None, ("P", self.tag, self.env.index, self.start[0], self.start[1], my,
                           self.in_place, self.all_in_place_at is not None), POS_SIZE)
            self.sent += 1
            self.next_send = io.time + self.o["period"]
        if self.all_in_place_at is not None and io.time - self.all_in_place_at >= self.o["linger"]:
            self.body.stop(io)
            io.goal = None
            return DONE
        return RUNNING

    def _drive(self, io: RobotIO) -> None:
        tol = self.o["tolerance"]
        d = math.dist(self.body.xy, self.slot)
        if self.in_place:
            if d > 3 * tol:                       # pushed away: go back
                self.in_place = False
            else:
                self.body.stop(io)
                return
        if d > self.o["fine_range"]:
            io.goal = self.slot                   # the host plans and avoids
            self.body.command = (0.0, 0.0)
            return
        # close: precise positioning, unless a robot is in the way
        near = [q for _, *q in self.body.sensed(io)
                if math.dist(q, self.slot) < 2 * self.env.radius + 0.005]
        if near:
            self.body.stop(io)
            return
        if not self.body.drive_to(io, self.slot, tol, speed=0.05):
            return
        if self.face is not None and not self.body.turn_to(io, self.face,
                                                            self.o["heading_tolerance"]):
            return
        self.in_place = True


class Refused:
    """A native that cannot start (bad arguments): fails at its first tick,
    with the reason, instead of raising inside the host."""

    def __init__(self, reason: str):
        self.reason = reason

    def tick(self, io: RobotIO) -> str:
        io.reason = self.reason
        return FAILED


def _numbers(name: str, args: tuple, env: NativeEnv, count: int, first_atom: bool = False):
    rest = _strip_robot(args, env)
    if len(rest) < count:
        return None, f"E404: {name}: expected {count} arguments after the robot, got {len(rest)}"
    out = []
    for k, v in enumerate(rest[:count]):
        if first_atom and k == 0:
            out.append(str(v))
            continue
        try:
            out.append(float(v))
        except (TypeError, ValueError):
            return None, f"E404: {name}: argument {k + 2} must be a number, not {v!r}"
    return out, ""


@native("form_shape")
def form_shape(args: tuple, env: NativeEnv):
    values, why = _numbers("form_shape", args, env, 2, first_atom=True)
    if values is None:
        return Refused(why)
    shape, side = values
    if shape not in SHAPES:
        return Refused(f"E404: form_shape: unknown shape `{shape}` (expected one of "
                       f"{', '.join(SHAPES)})")
    if side < 2 * env.radius:
        return Refused(f"E404: form_shape: side {side} m is less than a robot's diameter "
                       f"({2 * env.radius} m)")
    return FormShape("form_shape", shape, side, 0.0, None, args, env)


@native("form_line")
def form_line(args: tuple, env: NativeEnv):
    values, why = _numbers("form_line", args, env, 2)
    if values is None:
        return Refused(why)
    theta, spacing = values
    if spacing < 2 * env.radius:
        return Refused(f"E404: form_line: spacing {spacing} m is less than a robot's diameter "
                       f"({2 * env.radius} m)")
    return FormShape("form_line", "line", spacing, theta, theta, args, env)


# ---------------------------------------------------------------- form_circle

HELLO_SIZE = 1 + 2 + 2 + 8                 # kind, tag, robot, x y (float32)
VERTEX_BYTES = 2 + 8                       # robot, x y (float32)


def knowledge_bytes(knowledge: Joint) -> int:
    hull, bitmaps, _ = knowledge.parts
    return VERTEX_BYTES * len(hull.vertices) + len(bitmaps.words) * ((bitmaps.l + 7) // 8) + 2


def _status_size(mask: int) -> int:
    return 1 + 2 + 2 + 1 + max(1, (mask.bit_length() + 7) // 8) + 2 + 1 + 2


@dataclass
class CircleStatus:
    """What a robot last said about itself (status broadcasts)."""
    heard_at: float
    phase: str
    ok: bool
    still_for: float
    all_done: bool
    position: int = -1              # the circle position it settled on (Algorithm 5), or -1


class FormCircle:
    """One robot's run of the chapter-4 pipeline."""

    def __init__(self, clearance: float, args: tuple, env: NativeEnv):
        self.env = env
        self.o = o = _options(env, "form_circle", CIRCLE_DEFAULTS)
        R = env.radius
        self.R = R
        slot_radii = o["slot_radii"]
        if slot_radii is None:
            slot_radii = (2 * R + clearance) / R if clearance > 0 else 2.8
        self.params = CircleParameters(gamma=float(o["gamma"]), slot_radii=float(slot_radii),
                                       fm_margin=float(o["fm_margin"]), area_bound=o["area_bound"])
        self.tag = _tag("form_circle", (float(clearance),))
        self.body = Body(env, float(o["cruise"]))
        self.me = env.index
        self.names: dict[int, str] = {env.index: env.robot}
        self.phase = "average"
        self.t0: float | None = None
        self.samples: list[tuple[float, float]] = []
        self.p: tuple[float, float] | None = None
        self.hellos: dict[int, tuple[float, float]] = {}
        self.next_hello = 0.0
        self.neighbours: frozenset[int] = frozenset()
        self.link = ReliableLinks(self.me, self.tag, float(o["link_timeout"]), env.seed)
        self.gossip: RoundGossip | None = None
        self.early: list[tuple[int, Any]] = []
        self.agreement: AgreementEcho | None = None
        self.my_digest: int | None = None
        self.knowledge_id = None
        self.changed_at = 0.0
        self.wave = None
        self.wave_done_at = -math.inf
        self.n: int | None = None
        self.circle = None
        self.mover: MoveToCircle | None = None
        self.spreader: UniformTransformation | None = None
        self.virtual: tuple[float, float] | None = None
        self.progress_at: float | None = None
        self.trail: deque = deque()
        self.restarts = 0
        self.stuck_after = float(o["stuck_time"])
        self.settled = False
        self.settled_mask = 0
        self.status: dict[int, CircleStatus] = {}
        self.next_status = 0.0
        self.ok_since: float | None = None
        self.all_done_at: float | None = None
        self.agreed_at: float | None = None
        self.settled_at: float | None = None
        self.uniform_at: float | None = None
        self.sent_frames = 0
        self.sent_bytes = 0
        self.rng = random.Random(env.seed)
        self.wake_at: float | None = None
        self.detour: float | None = None       # the position angle it drives to by the map
        self.detours = 0

    # -------------------------------------------------------- radio

    def _send(self, io: RobotIO, dst: int | None, payload: tuple, size: int) -> None:
        name = None if dst is None else self.names.get(dst)
        if dst is not None and name is None:
            return
        io.send(name, payload, size)
        self.sent_frames += 1
        self.sent_bytes += size

    def _link_send(self, recipients, body, size) -> None:
        self.link.send(frozenset(recipients) & self.neighbours, body, size)

    def _dispatch(self, io: RobotIO) -> None:
        for sender, payload in io.inbox:
            if not isinstance(payload, tuple) or len(payload) < 2 or payload[1] != self.tag:
                continue
            kind = payload[0]
            if kind == "H":
                _, _, idx, x, y = payload
                self.names[idx] = sender
                if self.phase in ("average", "hello"):
                    self.hellos[idx] = (x, y)
            elif kind == "S":
                _, _, idx, phase, mask, ok, still, all_done, position = payload
                self.names.setdefault(idx, sender)
                self.settled_mask |= mask
                self.status[idx] = CircleStatus(io.time, phase, ok, still, all_done, position)
            elif kind in ("D", "A"):
                if len(payload) == 5:
                    self.names.setdefault(payload[2], sender)
                for src, body in self.link.receive(payload):
                    self._deliver(src, body)

    def _deliver(self, src: int, body: tuple) -> None:
        if self.gossip is None:
            self.early.append((src, body))
            return
        if src not in self.neighbours:
            return
        if body[0] == "G":
            self._gossip_out(self.gossip.receive(body[1]))
        elif body[0] == "W" and self.agreement is not None:
            self.agreement.receive(src, body[1], self._digest())

    def _gossip_out(self, sends) -> None:
        for s in sends:
            m = s.message
            size = 1 + 2 + (knowledge_bytes(m.payload) if m.payload is not None else 0)
            recipients = self.neighbours if s.to is None else frozenset({s.to})
            self._link_send(recipients, ("G", m), size)

    def _digest(self) -> int:
        k = self.gossip.knowledge
        if k is not self.knowledge_id:
            self.knowledge_id = k
            self.my_digest = digest(k)
        return self.my_digest

    def _flush(self, io: RobotIO) -> None:
        for dst, frame, size in self.link.poll(io.time):
            self._send(io, dst, frame, size)

    # -------------------------------------------------------- tick

    def tick(self, io: RobotIO) -> str:
        o = self.o
        if self.t0 is None:
            if self.wake_at is None:
                spread = float(o["start_spread"])
                self.wake_at = io.time + (self.rng.uniform(0.0, spread) if spread > 0 else 0.0)
            if io.time < self.wake_at:
                self.body.update(io)
                self.body.stop(io)
                io.inbox.clear()                   # not listening yet
                return RUNNING
            self.t0 = io.time
        self.body.update(io)
        elapsed = io.time - self.t0
        self._dispatch(io)
        result = self._step(io, elapsed)
        self._flush(io)
        if self.phase in ("move", "uniform", "linger") and io.time >= self.next_status:
            self._broadcast_status(io)
        if result == FAILED:
            self.body.stop(io)
        return result

    def _fail(self, io: RobotIO, reason: str) -> str:
        io.reason = reason
        return FAILED

    def _step(self, io: RobotIO, elapsed: float) -> str:
        o = self.o
        if elapsed > o["max_time"]:
            return self._fail(io, f"E403: uniform circle not formed within {o['max_time']} s "
                                  f"(phase {self.phase})")
        if self.agreed_at is not None and self.phase in ("move", "uniform"):
            budget = float(o["move_time"]) + float(o["per_robot"]) * self.n
            if io.time - self.agreed_at > budget:
                settled = bin(self.settled_mask).count("1")
                return self._fail(io, f"E403: uniform circle not formed within {budget:g} s of "
                                      f"the agreement (phase {self.phase}, {settled} of "
                                      f"{self.n} robots known settled, {self.restarts} "
                                      "restarts of Algorithm 5 at this robot)")
        if self.phase == "average":                 # stand still, average the pose
            self.body.stop(io)
            self.samples.append(self.body.xy)
            if elapsed < o["average_time"]:
                return RUNNING
            self.p = _average(self.samples)
            self.phase = "hello"
        if self.phase == "hello":                   # Algorithm 1
            self.body.stop(io)
            if io.time >= self.next_hello:
                self._send(io, None, ("H", self.tag, self.me, self.p[0], self.p[1]), HELLO_SIZE)
                self.next_hello = io.time + o["hello_period"]
            if elapsed < o["hello_time"]:
                return RUNNING
            self._start_gossip(io)
            if self.phase == "isolated":
                return self._fail(io, f"E400: heard no robot within the active range "
                                      f"({min(self.env.comm_range, self.env.sensing_range)} m) "
                                      f"in {o['hello_time']} s: an isolated robot, or the radio "
                                      "loses everything")
        if self.phase == "gossip":                  # Algorithms 2, 3 and the agreement
            self.body.stop(io)
            return self._agree(io, elapsed)
        if self.phase == "move":                    # Algorithm 5
            return self._move(io)
        if self.phase == "uniform":                 # Algorithm 6
            return self._uniform(io)
        if self.phase == "linger":
            self.body.stop(io)
            if io.time - self.all_done_at >= o["linger"] and self.link.pending() == 0:
                return DONE
            if io.time - self.all_done_at >= 4 * o["linger"]:
                return DONE
            return RUNNING
        return RUNNING

    def overlay(self) -> dict:
        """What the replay viewer draws for this robot (rmr/sim/replay.py): its
        Gabriel neighbours (robot indices) and, once agreed, the target circle."""
        c = self.circle
        return {"links": sorted(self.neighbours),
                "circle": None if c is None else [c.centre[0], c.centre[1], c.radius]}

    def _start_gossip(self, io: RobotIO) -> None:
        o = self.o
        active = min(self.env.comm_range, self.env.sensing_range)
        hellos = [Hello(j, p) for j, p in sorted(self.hellos.items())]
        self.neighbours = gabriel_neighbours(self.p, hellos, [h.position for h in hellos], active)
        initial = Joint((HullKnowledge.of(self.me, *self.p),
                         Bitmaps.of(self.me, self.env.seed, int(o["k"]), int(o["l"])),
                         LeaderKnowledge(self.me)))
        if not self.neighbours:
            self.phase = "isolated"
            return
        self.gossip = RoundGossip(self.me, self.neighbours, initial)
        self.agreement = AgreementEcho(self.me, self.neighbours, self._wave_send)
        self.phase = "gossip"
        self.changed_at = io.time
        self._gossip_out(self.gossip.start())
        early, self.early = self.early, []
        for src, body in early:
            self._deliver(src, body)

    def _wave_send(self, recipients, body, size) -> None:
        self._link_send(recipients, ("W", body), size)

    def _agree(self, io: RobotIO, elapsed: float) -> str:
        o = self.o
        before = self.my_digest
        d = self._digest()
        if d != before:
            self.changed_at = io.time
        a = self.agreement
        if a.go is None:
            if elapsed > o["agree_timeout"]:
                return self._fail(io, "E401: no agreement on the circle within "
                                      f"{o['agree_timeout']} s "
                                      f"({len(self.neighbours)} Gabriel neighbours; radio loss "
                                      "or a disconnected network)")
            leader = self.gossip.knowledge.parts[2].robot
            if (leader == self.me and self.gossip.returned
                    and io.time - self.changed_at >= o["quiet"]):
                if self.wave is not None and a.finished(self.wave) is not None:
                    self.wave, self.wave_done_at = None, io.time
                if self.wave is None and io.time - self.wave_done_at >= o["retry"]:
                    self.wave = a.start_wave(d)
            if a.go is None:
                return RUNNING
        # Algorithm 4: every robot holds the agreed knowledge, hence the same circle
        n, agreed = a.go
        if agreed != d:
            return self._fail(io, "E401: agreed knowledge differs from this robot's "
                                  "(internal error)")
        hull, bitmaps, _ = self.gossip.knowledge.parts
        self.n = n
        self.circle = agree_on_circle(hull.vertices, bitmaps, self.R, self.params)
        room = math.floor(self.circle.n_estimate + 1e-9)
        if room < n:
            return self._fail(io, f"E402: the agreed circle has {room} positions for {n} robots "
                                  f"(n estimate {self.circle.n_estimate:.1f}: FM "
                                  f"{self.circle.fm_estimate:.1f}, area "
                                  f"{self.circle.area_estimate:.1f})")
        # room on the map (walls, static obstacles): move the circle, or
        # shrink it down to n positions, alike at every robot
        fitted, why = fit_circle(self.circle, n, self.env.map_clearance,
                                 self.R + float(o["map_margin"]), self.env.map_bounds)
        if fitted is None:
            return self._fail(io, f"E402: {why}")
        self.circle = fitted
        # the safety margin never exceeds what a slot leaves between two
        # bodies (the thesis' slot of 2R leaves none)
        margin = max(0.0, min(float(o["margin"]), self.circle.slot - 2 * self.R))
        r_eff = self.R + margin / 2
        self.mover = MoveToCircle(self.circle, r_eff, occupied_within=2 * r_eff)
        self.agreed_at = io.time
        self.phase = "move"
        return RUNNING

    # -------------------------------------------------------- movement

    def _positions(self, io: RobotIO) -> list[tuple[float, float]]:
        return [(x, y) for _, x, y in self.body.sensed(io)]

    def _virtual_step(self, io: RobotIO, controller) -> bool:
        """Algorithms 5 and 6 are Sense-Process-Act rules on exact positions:
        the robot keeps a virtual position that moves exactly as the rule
        says (one Act of at most `step` at a time) and tracks it; the next
        Act is computed when it has caught up. True when the rule wants no
        move and the robot is there."""
        o = self.o
        if self.virtual is None:
            self.virtual = self.body.xy
        caught_up = math.dist(self.body.xy, self.virtual) <= o["catch_up"]
        if caught_up:
            nxt = controller.act(self.virtual, self._positions(io), o["step"])
            if nxt == self.virtual:
                self.body.drive_to(io, self.virtual, o["position_tolerance"], speed=0.05)
                return True
            self.virtual = nxt
            self.progress_at = io.time
        self.body.drive_to(io, self.virtual, 0.0005)
        return False

    def _move(self, io: RobotIO) -> str:
        o = self.o
        if not self.settled:
            if self.progress_at is None:
                self.progress_at = io.time
            if io.time - self.progress_at > self.stuck_after:
                # boxed in for a while (robots that moved at the same time can
                # leave each other no safe Act): start Algorithm 5 afresh from
                # here, aiming at the position nearest the current ray
                m = self.mover
                m.target_angle, m.in_lane, m.lane_used = None, False, False
                self.restarts += 1
                self.progress_at = io.time
                self.stuck_after = self.o["stuck_time"] * (1.0 + self.rng.random())
            if self.detour is not None or self._map_blocks(io):
                self._detour(io)
                return RUNNING
            self._virtual_step(io, self.mover)
            there = math.dist(self.body.xy, self.virtual) <= o["position_tolerance"]
            if self.mover.settled and there:
                self.settled = True
                self.settled_mask |= 1 << self.me
                self.settled_at = io.time
            return RUNNING
        self.body.drive_to(io, self.virtual, o["position_tolerance"], speed=0.05)
        if bin(self.settled_mask).count("1") >= self.n:
            self.spreader = UniformTransformation(self.circle, self.mover.robot_radius, self.n,
                                                  tolerance=o["uniform_tolerance"],
                                                  on_circle_tolerance=o["on_circle"] * self.R,
                                                  balance=bool(o["balance"]))
            self.phase = "uniform"
            self.uniform_at = io.time
        return RUNNING

    def _map_blocks(self, io: RobotIO) -> bool:
        """Algorithm 5's next Act (its straight way in, or its lane) would take
        the robot into a wall or a static obstacle of its map."""
        clearance = self.env.map_clearance
        if clearance is None or self.virtual is None:
            return False
        m = self.mover
        if m.settled or math.dist(self.body.xy, self.virtual) > self.o["catch_up"]:
            return False
        probe = MoveToCircle(m.circle, m.robot_radius, m.target_angle, m.settled, m.shifts,
                             m.in_lane, m.lane_used, m.occupied_within)
        nxt = probe.act(self.virtual, self._positions(io), self.o["step"])
        if nxt == self.virtual:
            return False
        need = self.R + 0.01
        steps = max(1, int(math.dist(self.virtual, nxt) / 0.01))
        return any(clearance(self.virtual[0] + (nxt[0] - self.virtual[0]) * k / steps,
                             self.virtual[1] + (nxt[1] - self.virtual[1]) * k / steps) < need
                   for k in range(1, steps + 1))

    def _detour(self, io: RobotIO) -> None:
        """The way Algorithm 5 would take is blocked by the map: drive to a
        free position of the circle by the robot's planner (A* on its map and
        the avoidance of moveto, io.goal), then hand back to Algorithm 5 for
        the last centimetres. Free: no sensed robot within a slot of it."""
        m = self.mover
        count = m.positions
        sensed = self._positions(io)
        occupied = m.occupied_within or m.circle.slot
        # positions other robots said (by radio) they settled on
        taken = {st.position for i, st in self.status.items()
                 if i != self.me and st.position >= 0 and st.phase == "move"}

        def free(angle):
            if round(angle / (TAU / count)) % count in taken:
                return False
            p = on_circle(m.circle, angle)
            return all(math.dist(p, q) >= occupied for q in sensed)

        here = self.body.xy
        angles = [TAU / count * k for k in range(count)]
        angles = [a for a in angles if free(a)] or angles
        best = min(angles, key=lambda a: math.dist(here, on_circle(m.circle, a)))
        if self.detour is None or not free(self.detour) or \
                math.dist(here, on_circle(m.circle, best)) < \
                math.dist(here, on_circle(m.circle, self.detour)) - 0.05:
            self.detour = best
            self.detours += 1
        goal = on_circle(m.circle, self.detour)
        self.progress_at = io.time
        if math.dist(self.body.xy, goal) <= 0.03:
            # there (by the planner's tolerance): Algorithm 5 takes the last step
            m.target_angle, m.in_lane, m.lane_used = self.detour, False, False
            self.detour, self.virtual = None, self.body.xy
            self.body.stop(io)
            return
        self.body.command = (0.0, 0.0)
        io.goal = goal

    def _uniform(self, io: RobotIO) -> str:
        o = self.o
        sp = self.spreader
        self._virtual_step(io, sp)
        # in place: not merely blocked, but the successor is seen and its gap
        # is right; settled: the rule's corrections over the last second stay
        # within `creep` (sensed positions jitter by millimetres, which at 20
        # robots is the whole tolerance, so the rule keeps nudging and, as it
        # only ever moves robots clockwise, the ring creeps)
        sensed = self._positions(io)
        gap = sp.successor_gap(self.virtual, sensed)
        back = sp.predecessor_gap(self.virtual, sensed)
        target = TAU / sp.n
        in_place = (gap is not None and gap <= target * (1.0 + o["done_tolerance"])
                    and (back is None or back >= target * (1.0 - o["done_tolerance"]))
                    and math.dist(self.body.xy, self.virtual) <= 2 * o["position_tolerance"])
        self.trail.append((io.time, self.virtual))
        while len(self.trail) > 2 and self.trail[1][0] <= io.time - 1.0:
            self.trail.popleft()
        creeping = math.dist(self.trail[0][1], self.virtual) > o["creep"]
        if not in_place or creeping:
            self.ok_since = None
        elif self.ok_since is None:
            self.ok_since = io.time
        if self._everyone_still(io):
            self.all_done_at = io.time
            self.phase = "linger"
            self.body.stop(io)
        return RUNNING

    def _everyone_still(self, io: RobotIO) -> bool:
        o = self.o
        if any(s.all_done for s in self.status.values()) and self.ok_since is not None:
            return True
        if self.ok_since is None or io.time - self.ok_since < o["still_time"]:
            return False
        fresh = 2.5 * o["status_period"]
        others = [s for i, s in self.status.items() if i != self.me]
        if len(others) < self.n - 1:
            return False
        return all(s.ok and io.time - s.heard_at <= fresh and s.still_for >= o["still_time"]
                   for s in others)

    def _broadcast_status(self, io: RobotIO) -> None:
        still = 0.0 if self.ok_since is None else io.time - self.ok_since
        m = self.mover
        position = (round(m.target_angle / (TAU / m.positions)) % m.positions
                    if m is not None and m.settled and self.phase == "move" else -1)
        payload = ("S", self.tag, self.me, self.phase, self.settled_mask,
                   self.ok_since is not None, round(still, 2), self.phase == "linger", position)
        self._send(io, None, payload, _status_size(self.settled_mask))
        self.next_status = io.time + self.o["status_period"] * (0.9 + 0.2 * self.rng.random())


@native("form_circle")
def form_circle(args: tuple, env: NativeEnv):
    values, why = _numbers("form_circle", args, env, 1)
    if values is None:
        return Refused(why)
    return FormCircle(values[0], args, env)
