"""Shapes of §3.5.3 (Fig. 3.13) and the line of Fig. 3.1: slot geometry and
the assignment of robots to slots.

Every robot of a group computes the same slots from the same roster (the
robots' announced start positions, agreed by radio in actions.py):

* the shape is centred on the centroid of the start positions;
* `line`: n slots `spacing` apart along direction `theta` (a single file,
  the first slot ahead in direction theta);
* `rectangle` (side x side/2), `triangle` (equilateral, side), `rhombus`
  (side, angles 60 and 120 degrees): the vertices first, then each further
  robot on the edge whose robots are spaced widest, spread evenly along it
  (four robots in a triangle: three vertices and the middle of the base);
* then robots go to slots by the assignment of least total distance
  (straight paths of such an assignment do not cross), computed exactly
  (Hungarian method), ties broken by the order of the roster.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

SHAPES = ("line", "rectangle", "triangle", "rhombus")
Position = tuple[float, float]


def _polygon(shape: str, side: float) -> list[Position]:
    if shape == "rectangle":
        w, h = side, side / 2.0
        return [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    if shape == "triangle":
        h = side * math.sqrt(3) / 2
        return [(-side / 2, -h / 3), (side / 2, -h / 3), (0.0, 2 * h / 3)]
    if shape == "rhombus":
        a, b = side * math.sqrt(3) / 2, side / 2        # half diagonals
        return [(0.0, -b), (a, 0.0), (0.0, b), (-a, 0.0)]
    raise ValueError(f"unknown shape {shape!r}")


def shape_slots(shape: str, n: int, side: float, centre: Position = (0.0, 0.0),
                theta: float = 0.0) -> list[Position]:
    """n slot positions of `shape`, rotated by theta, around `centre`."""
    if n < 1:
        return []
    if shape == "line":
        local = [((k - (n - 1) / 2) * side, 0.0) for k in range(n)]
        local.reverse()                                  # slot 0 is ahead
    else:
        vertices = _polygon(shape, side)
        if n <= len(vertices):
            local = vertices[:n]
        else:
            lengths = [math.dist(vertices[e], vertices[(e + 1) % len(vertices)])
                       for e in range(len(vertices))]
            extra = [0] * len(vertices)
            for _ in range(n - len(vertices)):        # to the edge with the widest spacing
                e = max(range(len(vertices)), key=lambda e: (lengths[e] / (extra[e] + 1), -e))
                extra[e] += 1
            local = list(vertices)
            for e, count in enumerate(extra):
                (ax, ay), (bx, by) = vertices[e], vertices[(e + 1) % len(vertices)]
                for j in range(1, count + 1):
                    t = j / (count + 1)
                    local.append((ax + t * (bx - ax), ay + t * (by - ay)))
    c, s = math.cos(theta), math.sin(theta)
    return [(centre[0] + x * c - y * s, centre[1] + x * s + y * c) for x, y in local]


def min_slot_distance(shape: str, n: int, side: float) -> float:
    pts = shape_slots(shape, n, side)
    return min((math.dist(a, b) for i, a in enumerate(pts) for b in pts[i + 1:]), default=math.inf)


def assignment(start: Sequence[Position], goal: Sequence[Position]) -> list[int]:
    """goal index of each start: least total straight-line distance."""
    cost = np.array([[math.dist(a, b) for b in goal] for a in start], dtype=float)
    return hungarian(cost)


def hungarian(cost: np.ndarray) -> list[int]:
    """Minimum-cost perfect matching of a square matrix: column of each row
    (Kuhn-Munkres with potentials, O(n^3), deterministic)."""
    n = cost.shape[0]
    u = [0.0] * (n + 1)
    v = [0.0] * (n + 1)
    match = [0] * (n + 1)
    way = [0] * (n + 1)
    for row in range(1, n + 1):
        match[0] = row
        col0 = 0
        minv = [math.inf] * (n + 1)
        used = [False] * (n + 1)
        while True:
            used[col0] = True
            r0 = match[col0]
            delta, col1 = math.inf, 0
            for c in range(1, n + 1):
                if not used[c]:
                    cur = cost[r0 - 1, c - 1] - u[r0] - v[c]
                    if cur < minv[c]:
                        minv[c], way[c] = cur, col0
                    if minv[c] < delta:
                        delta, col1 = minv[c], c
            for c in range(n + 1):
                if used[c]:
                    u[match[c]] += delta
                    v[c] -= delta
                else:
                    minv[c] -= delta
            col0 = col1
            if match[col0] == 0:
                break
        while col0:
            col1 = way[col0]
            match[col0] = match[col1]
            col0 = col1
    out = [0] * n
    for c in range(1, n + 1):
        if match[c]:
            out[match[c] - 1] = c - 1
    return out
