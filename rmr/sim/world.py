"""The physical world: pymunk discs, differential drive, sensing, contacts.

Robots are dynamic discs of the profile's radius; obstacles and the arena
walls are static shapes. Every physics step (60 Hz) the world writes each
robot's body velocity from its wheel command and reads poses back, both
through `pymunk.batch` (one call for the whole fleet, not one per body).
Contacts are counted from the space's arbiters: a contact is an arbiter's
first step, classified robot-robot or robot-obstacle.

Sensing (`sense()`) gives what a robot's own sensors give and nothing else:
its pose with Gaussian localization noise (the thesis' ultrasonic beacons),
the relative positions of neighbours within sensing range, and the nearest
point of each obstacle or wall within range. Relative positions are in the
robot's body frame: `fwd` along its heading, `left` to its left.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.autogeometry
import pymunk.batch as batch

from rmr.sim import _kernels
from rmr.sim.scenario import Scenario
from rmr.sim.sensing import SensorReadings, wrap_angle

PHYSICS_RATE = 60.0
_POSE = batch.BodyFields.POSITION | batch.BodyFields.ANGLE
_VEL = batch.BodyFields.VELOCITY | batch.BodyFields.ANGULAR_VELOCITY
_ARB = (batch.ArbiterFields.BODY_A_ID | batch.ArbiterFields.BODY_B_ID
        | batch.ArbiterFields.IS_FIRST_CONTACT | batch.ArbiterFields.NORMAL)


_NO_NOISE = np.empty(0)
_NO_NOISE2 = np.empty((0, 2))

VERLET_SKIN = 0.10      # m, of the neighbour list kept between rebuilds


def pairs_within(xy: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """All ordered pairs (i, j), i != j, with |xy[i] - xy[j]| <= r, by a
    uniform cell list (cells of side r): O(n + pairs). Each unordered pair
    is found once (own cell with i < j, and 4 of the 8 neighbour cells)
    and emitted both ways."""
    n = len(xy)
    if n < 2:
        e = np.empty(0, dtype=np.intp)
        return e, e
    xs = np.ascontiguousarray(xy[:, 0])
    ys = np.ascontiguousarray(xy[:, 1])
    cx = np.floor((xs - xs.min()) / r).astype(np.intp)
    cy = np.floor((ys - ys.min()) / r).astype(np.intp)
    m = int(cy.max()) + 3                            # one empty ring of cells
    key = (cx + 1) * m + (cy + 1)
    ncells = (int(cx.max()) + 3) * m
    order = np.argsort(key, kind="stable")
    count = np.bincount(key, minlength=ncells)
    first = np.cumsum(count) - count
    I, J = [], []
    r2 = r * r
    for off in (0, m - 1, m, m + 1, 1):              # self, then E-S, E, E-N, N
        probe = key + off
        cnt = count[probe]
        tot = int(cnt.sum())
        if tot == 0:
            continue
        i = np.repeat(np.arange(n, dtype=np.intp), cnt)
        j = order[np.repeat(first[probe] - (np.cumsum(cnt) - cnt), cnt) + np.arange(tot)]
        dx = xs[j] - xs[i]
        dy = ys[j] - ys[i]
        keep = dx * dx + dy * dy <= r2
        if off == 0:
            keep &= i < j
        I.append(i[keep])
        J.append(j[keep])
    i = np.concatenate(I)
    j = np.concatenate(J)
    return np.concatenate([i, j]), np.concatenate([j, i])


class World:
    """A scenario's arena and fleet in pymunk."""

    def __init__(self, scenario: Scenario, poses=None, *, physics_rate: float = PHYSICS_RATE,
                 seed: int | None = None):
        self.scenario = scenario
        body = scenario.body
        self.radius = body.radius
        self.max_speed = body.max_speed
        self.max_turn_rate = body.max_turn_rate
        # differential drive: wheel speeds v -+ w*L/2 within +-max_speed
        self.wheelbase = 2 * body.max_speed / body.max_turn_rate
        self.dt = 1.0 / physics_rate
        self.time = 0.0
        self.steps = 0
        self.rng = np.random.default_rng(scenario.seed if seed is None else seed)
        poses = scenario.initial_poses if poses is None else poses
        self.n = len(poses)

        space = pymunk.Space()
        space.collision_slop = 0.0002
        space.iterations = 6
        if self.n > 200:
            space.use_spatial_hash(7 * self.radius, 2 * self.n)   # measured best near 0.5 m
        self.space = space
        self._robot_bodies = []
        mass = 1.0
        moment = pymunk.moment_for_circle(mass, 0, self.radius)
        for p in poses:
            b = pymunk.Body(mass, moment)
            b.position = (float(p.x), float(p.y))
            b.angle = float(p.theta)
            s = pymunk.Circle(b, self.radius)
            s.friction = 0.0
            s.elasticity = 0.0
            space.add(b, s)
            self._robot_bodies.append(b)
        static = space.static_body
        w, h = scenario.width, scenario.height
        t = 0.05                                 # walls: segments whose inner face is the arena edge
        for a, b2 in (((-t, -t), (w + t, -t)), ((w + t, -t), (w + t, h + t)),
                      ((w + t, h + t), (-t, h + t)), ((-t, h + t), (-t, -t))):
            space.add(pymunk.Segment(static, a, b2, t))
        for ob in scenario.obstacles:
            vs = list(ob.vertices)
            parts = [vs] if _convex(vs) else [list(p) for p in
                                               pymunk.autogeometry.convex_decomposition(vs + [vs[0]], 1e-4)]
            for part in parts:
                space.add(pymunk.Poly(static, part))
        self._obstacle_edges = []      # (bbox lo, bbox hi, edge starts, edge vectors)
        for ob in scenario.obstacles:
            vs = np.array(ob.vertices, dtype=float)
            self._obstacle_edges.append((vs.min(axis=0), vs.max(axis=0), vs,
                                         np.roll(vs, -1, axis=0) - vs))

        # native iteration order of the batch API -> robot index
        buf = batch.Buffer()
        batch.get_space_bodies(space, batch.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        index_of = {b.id: i for i, b in enumerate(self._robot_bodies)}
        native = np.array([index_of.get(int(x), -1) for x in ids], dtype=np.int64)
        # records of the batch API also include the static body (kept at rest)
        self._rows = np.nonzero(native >= 0)[0]
        self._native = native[self._rows]
        self._robot_ids = np.array(sorted(index_of), dtype=np.uintp)
        self._robot_of_id = np.array([index_of[k] for k in sorted(index_of)], dtype=np.int64)
        self._touch = None          # (a, b, nx, ny) of the last step's contacts
        self._pose_buf = batch.Buffer()
        self._arb_buf = batch.Buffer()
        self._vel = np.zeros((len(native), 3))
        self._vel_buf = batch.Buffer()
        self._vel_buf.set_float_buf(self._vel)
        self.pose = np.zeros((self.n, 3))
        self.wheel = np.zeros((self.n, 2))      # commanded (v, w)
        self.contacts_robot = 0
        self.contacts_obstacle = 0
        self._verlet = None         # (i, j, positions at build, range): see _pairs
        self._read_poses()

    # ------------------------------------------------------------ motion

    def command(self, v: np.ndarray, w: np.ndarray) -> None:
        """Set each robot's forward speed v (m/s) and turn rate w (rad/s),
        scaled down together so that no wheel exceeds max_speed."""
        v = np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), (self.n,)))
        w = np.ascontiguousarray(np.broadcast_to(np.asarray(w, dtype=float), (self.n,)))
        _kernels.wheel_command(v, w, 0.5 * self.wheelbase, float(self.max_speed), self.wheel)

    def step(self) -> None:
        """One physics step."""
        rows, robots = self._rows, self._native
        if self._touch is not None:
            th = self.pose[:, 2]
            v = self.wheel[:, 0]
            vx, vy = self._unpenetrating(v * np.cos(th), v * np.sin(th))
            self._vel[rows, 0] = vx[robots]
            self._vel[rows, 1] = vy[robots]
            self._vel[rows, 2] = self.wheel[robots, 1]
        else:
            _kernels.body_velocities(self._vel, rows, robots, self.pose, self.wheel)
        batch.set_space_bodies(self.space, _VEL, self._vel_buf)
        self.space.step(self.dt)
        self.time += self.dt
        self.steps += 1
        self._read_poses()
        self._count_contacts()

    def _unpenetrating(self, vx, vy):
        """Chipmunk moves bodies by the velocity set before the step, before
        its solver runs; so a wheel command must not push into a contact
        it is already in: drop the velocity component along the contact
        normal (pointing from body a to body b)."""
        a, b, nx, ny = self._touch
        vx, vy = vx.copy(), vy.copy()
        ra = a >= 0
        d = np.maximum(0.0, vx[a[ra]] * nx[ra] + vy[a[ra]] * ny[ra])
        np.subtract.at(vx, a[ra], d * nx[ra])
        np.subtract.at(vy, a[ra], d * ny[ra])
        rb = b >= 0
        d = np.maximum(0.0, -(vx[b[rb]] * nx[rb] + vy[b[rb]] * ny[rb]))
        np.add.at(vx, b[rb], d * nx[rb])
        np.add.at(vy, b[rb], d * ny[rb])
        return vx, vy

    def _robot_index(self, ids):
        k = np.searchsorted(self._robot_ids, ids)
        k = np.minimum(k, len(self._robot_ids) - 1)
        return np.where(self._robot_ids[k] == ids, self._robot_of_id[k], -1)

    def _read_poses(self) -> None:
        buf = self._pose_buf
        buf.clear()
        batch.get_space_bodies(self.space, _POSE, buf)
        rec = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 3)
        # record: [angle, x, y]
        _kernels.poses_from_records(rec, self._rows, self._native, self.pose)

    def _count_contacts(self) -> None:
        buf = self._arb_buf
        buf.clear()
        batch.get_space_arbiters(self.space, _ARB, buf)
        ints = np.frombuffer(buf.int_buf(), dtype=np.uintp).reshape(-1, 3)
        if len(ints) == 0:
            self._touch = None
            return
        normal = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 2)
        a = self._robot_index(ints[:, 0])
        b = self._robot_index(ints[:, 1])
        self._touch = (a, b, normal[:, 0].copy(), normal[:, 1].copy())
        first = ints[:, 2] == 1
        if not first.any():
            return
        a_robot, b_robot = a[first] >= 0, b[first] >= 0
        self.contacts_robot += int((a_robot & b_robot).sum())
        self.contacts_obstacle += int((a_robot ^ b_robot).sum())

    def true_poses(self) -> np.ndarray:
        out = self.pose.copy()
        out[:, 2] = wrap_angle(out[:, 2])
        return out

    # ------------------------------------------------------------ sensing

    def sense(self) -> SensorReadings:
        sc = self.scenario
        noise = sc.sensing
        n = self.n
        # the same draws, in the same order, as ever: positions, then headings
        nxy = (self.rng.normal(0.0, noise.position_noise, (n, 2)) if noise.position_noise > 0
               else _NO_NOISE2)
        nth = self.rng.normal(0.0, noise.heading_noise, n) if noise.heading_noise > 0 else _NO_NOISE
        x, y, c, s, sensed = _kernels.sense_poses(self.pose, nxy, nth)
        if noise.position_bias_x or noise.position_bias_y:
            sensed[:, 0] += noise.position_bias_x
            sensed[:, 1] += noise.position_bias_y
        xy = np.column_stack([x, y])
        ui, uj = self._verlet_pairs(x, y, noise.range)
        i, j, fwd, left = _kernels.neighbours(x, y, c, s, ui, uj, noise.range)
        if noise.neighbor_noise > 0 and len(i):
            fwd = fwd + self.rng.normal(0.0, noise.neighbor_noise, len(i))
            left = left + self.rng.normal(0.0, noise.neighbor_noise, len(i))
        oi, of, ol, ei, ea, eb = self._sense_obstacles(xy, c, s, noise.range, x, y)
        return SensorReadings(self.time, sensed, i, j, fwd, left, oi, of, ol, ei, ea, eb)

    def _verlet_pairs(self, x, y, r):
        """The Verlet list's unordered pairs (see `_pairs`), rebuilt when
        needed."""
        v = self._verlet
        half = 0.5 * VERLET_SKIN
        if v is None or v[3] != r or len(v[2]) != len(x) or \
                _kernels.verlet_moved(x, y, v[4], v[5], half * half):
            xy = np.column_stack([x, y])
            ci, cj = pairs_within(xy, r + VERLET_SKIN)
            m = len(ci) // 2
            v = self._verlet = (ci[:m].copy(), cj[:m].copy(), xy, r, x.copy(), y.copy())
        return v[0], v[1]

    def _pairs(self, xy, r):
        """Ordered pairs within r and their offsets, from a Verlet list: the
        unordered pairs within r + skin, rebuilt (cell list) once some robot
        has moved more than skin / 2 since the last build, so that no pair
        within r can be missing from it. Same layout as `pairs_within`: each
        unordered pair once, then the same pairs the other way round."""
        v = self._verlet
        half = 0.5 * VERLET_SKIN
        if v is None or v[3] != r or len(v[2]) != len(xy) or \
                float(((xy - v[2]) ** 2).sum(axis=1).max(initial=0.0)) > half * half:
            ci, cj = pairs_within(xy, r + VERLET_SKIN)
            m = len(ci) // 2
            v = self._verlet = (ci[:m].copy(), cj[:m].copy(), xy.copy(), r,
                                np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]))
        ui, uj = v[0], v[1]
        x = np.ascontiguousarray(xy[:, 0])
        y = np.ascontiguousarray(xy[:, 1])
        dx = x.take(uj) - x.take(ui)
        dy = y.take(uj) - y.take(ui)
        keep = dx * dx + dy * dy <= r * r
        ki, kj, dx, dy = ui[keep], uj[keep], dx[keep], dy[keep]
        m = len(ki)
        d = np.empty((2 * m, 2))
        d[:m, 0], d[m:, 0], d[:m, 1], d[m:, 1] = dx, -dx, dy, -dy
        return np.concatenate([ki, kj]), np.concatenate([kj, ki]), d

    def _sense_obstacles(self, xy, c, s, rng, xc=None, yc=None):
        """Nearest point of each wall and obstacle within range, and every
        wall or obstacle edge that comes within range, in the body frame."""
        w, h = self.scenario.width, self.scenario.height
        R, F, L = [], [], []
        ER, EA, EB = [], [], []
        x, y = xy[:, 0], xy[:, 1]
        if xc is not None:              # the walls in one compiled pass (same order)
            wr, wf, wl, wa, wb = _kernels.walls(xc, yc, c, s, float(w), float(h), float(rng))
            if not self._obstacle_edges:
                return wr, wf, wl, wr.copy(), wa, wb
            R, F, L, ER, EA, EB = [wr], [wf], [wl], [wr], [wa], [wb]

        def body(rows, px, py):
            dx, dy = px - x[rows], py - y[rows]
            return np.column_stack([dx * c[rows] + dy * s[rows], -dx * s[rows] + dy * c[rows]])

        def edge(rows, a, b):
            ER.append(rows)
            EA.append(body(rows, a[0], a[1]))
            EB.append(body(rows, b[0], b[1]))

        for near, nearest, a, b in () if xc is not None else (
                (x <= rng, lambda r: (np.zeros(len(r)), y[r]), (0.0, 0.0), (0.0, h)),
                (w - x <= rng, lambda r: (np.full(len(r), w), y[r]), (w, 0.0), (w, h)),
                (y <= rng, lambda r: (x[r], np.zeros(len(r))), (0.0, 0.0), (w, 0.0)),
                (h - y <= rng, lambda r: (x[r], np.full(len(r), h)), (0.0, h), (w, h))):
            rows = np.nonzero(near)[0]
            if len(rows):
                q = body(rows, *nearest(rows))
                R.append(rows)
                F.append(q[:, 0])
                L.append(q[:, 1])
                edge(rows, a, b)
        for lo, hi, a, ab in self._obstacle_edges:
            rows = np.nonzero((x >= lo[0] - rng) & (x <= hi[0] + rng)
                              & (y >= lo[1] - rng) & (y <= hi[1] + rng))[0]
            if len(rows) == 0:
                continue
            px = x[rows, None] - a[None, :, 0]
            py = y[rows, None] - a[None, :, 1]
            l2 = np.maximum((ab ** 2).sum(axis=1), 1e-18)
            t = np.clip((px * ab[:, 0] + py * ab[:, 1]) / l2, 0.0, 1.0)
            qx = a[None, :, 0] + t * ab[:, 0]
            qy = a[None, :, 1] + t * ab[:, 1]
            d2 = (qx - x[rows, None]) ** 2 + (qy - y[rows, None]) ** 2
            inrange = d2 <= rng * rng
            k = np.argmin(d2, axis=1)
            m = np.arange(len(rows))
            keep = inrange[m, k]
            if keep.any():
                q = body(rows[keep], qx[m, k][keep], qy[m, k][keep])
                R.append(rows[keep])
                F.append(q[:, 0])
                L.append(q[:, 1])
            ri, ei = np.nonzero(inrange)
            if len(ri):
                rr = rows[ri]
                edge(rr, (a[ei, 0], a[ei, 1]), (a[ei, 0] + ab[ei, 0], a[ei, 1] + ab[ei, 1]))
        e1 = np.empty(0)
        e2 = np.empty((0, 2))
        cat = (lambda parts, empty: np.concatenate(parts) if parts else empty)
        return (cat(R, e1.astype(np.intp)), cat(F, e1), cat(L, e1),
                cat(ER, e1.astype(np.intp)), cat(EA, e2), cat(EB, e2))


def _convex(vs) -> bool:
    sign = 0
    for k in range(len(vs)):
        (x0, y0), (x1, y1), (x2, y2) = vs[k], vs[(k + 1) % len(vs)], vs[(k + 2) % len(vs)]
        cross = (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1)
        if abs(cross) > 1e-12:
            if sign and (cross > 0) != (sign > 0):
                return False
            sign = 1 if cross > 0 else -1
    return True
