"""Algorithm 1: network construction.

Robot r_i keeps r_j as a neighbour when r_j is within the active range and no
robot it senses lies strictly inside the circle whose diameter is p_i p_j (the
Gabriel test). A witness inside that circle is closer than d_ij to both ends,
hence within the sensing range of both, so r_i and r_j decide the same way
and the links are symmetric. The result is the Gabriel graph of the
range-limited unit-disk graph: it contains that graph's minimum spanning
forest, so it is connected whenever the range graph is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

Position = tuple[float, float]


@dataclass(frozen=True)
class Hello:
    """Msg_i = {r_i, p_i}, broadcast once within the communication range."""
    robot: int
    position: Position


def inside_diameter_circle(a: Position, b: Position, w: Position) -> bool:
    """w strictly inside the circle with diameter ab (Thales: angle awb is obtuse)."""
    return (a[0] - w[0]) * (b[0] - w[0]) + (a[1] - w[1]) * (b[1] - w[1]) < 0.0


def gabriel_neighbours(me: Position, hellos: Iterable[Hello],
                       sensed: Sequence[Position], active_range: float) -> frozenset[int]:
    """N_i from the messages r_i received and the absolute positions of the
    robots it senses (S_i^absolute)."""
    chosen = set()
    for hello in hellos:
        if math.dist(me, hello.position) > active_range:
            continue
        if not any(inside_diameter_circle(me, hello.position, w) for w in sensed):
            chosen.add(hello.robot)
    return frozenset(chosen)


def range_graph(positions: Mapping[int, Position], reach: float) -> dict[int, frozenset[int]]:
    """Who is within `reach` of whom: the unit-disk graph (UDG). Driver helper."""
    ids = sorted(positions)
    links: dict[int, set[int]] = {i: set() for i in ids}
    for a_index, a in enumerate(ids):
        for b in ids[a_index + 1:]:
            if math.dist(positions[a], positions[b]) <= reach:
                links[a].add(b)
                links[b].add(a)
    return {i: frozenset(s) for i, s in links.items()}


def build_network(positions: Mapping[int, Position], active_range: float,
                  sensing_range: float | None = None,
                  communication_range: float | None = None) -> dict[int, frozenset[int]]:
    """Every robot runs Algorithm 1 on what it senses and hears. Driver helper."""
    sensing_range = active_range if sensing_range is None else sensing_range
    communication_range = active_range if communication_range is None else communication_range
    heard = range_graph(positions, communication_range)
    seen = range_graph(positions, sensing_range)
    return {i: gabriel_neighbours(positions[i],
                                  (Hello(j, positions[j]) for j in heard[i]),
                                  [positions[j] for j in seen[i]],
                                  active_range)
            for i in positions}


def is_connected(links: Mapping[int, Iterable[int]]) -> bool:
    ids = list(links)
    if not ids:
        return True
    seen = {ids[0]}
    frontier = [ids[0]]
    while frontier:
        i = frontier.pop()
        for j in links[i]:
            if j not in seen:
                seen.add(j)
                frontier.append(j)
    return len(seen) == len(ids)


def edges(links: Mapping[int, Iterable[int]]) -> set[tuple[int, int]]:
    return {(min(i, j), max(i, j)) for i, js in links.items() for j in js}
