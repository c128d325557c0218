"""Deadlines -> the scheduler (thesis §3.4.3, Fig. 3.7): robot-side glue.

When a time assertion arms at a robot (its start fact), that is event E
with the assertion's deadline: the robot's `SchedulerAgent` asks for E's
leader over the radio, joins or leads, and the leader grants turns in
deadline order. A gated `moveto` at a robot with no armed assertion asks
for the area itself with a far deadline (first come, first served among
such robots). Each robot reads only its own VM's armed assertions.
"""

from __future__ import annotations

import math
from typing import Callable

from rmr.sim.radio import MessagePool
from rmr.sim.scheduler import SchedulerAgent

FAR_DEADLINE_S = 300.0          # deadline of a gated moveto with no armed assertion


def agent_busy(a: SchedulerAgent) -> bool:
    if a.role == "leader":
        return bool(a.schedule)
    return a.role in ("querying", "member") and math.isnan(a.finished_at)


class Deadlines:
    """The fleet's scheduler agents, and which of them have work (`engaged`:
    ticked every control tick)."""

    def __init__(self, n: int, pool: MessagePool, policy: str,
                 armed: Callable[[int], list]) -> None:
        # armed(i): robot i's VM's armed time assertions, (aid, key, gen, deadline ms)
        self.armed = armed
        self.agents = [SchedulerAgent(i, pool, policy, service_estimate=3.0,
                                      max_gather=4.0, gather_share=0.5) for i in range(n)]
        self.engaged: set[int] = set()
        self._seen: list[set] = [set() for _ in range(n)]
        self.log: list[tuple[int, int, float]] = []     # (robot, assertion, deadline s)

    def watch(self, i: int, now: float) -> None:
        """Robot i's VM may have armed assertions: each new one is an event."""
        seen = self._seen[i]
        for aid, key, generation, deadline_ms in self.armed(i):
            tag = (aid, key, generation)
            if tag in seen:
                continue
            seen.add(tag)
            self.log.append((i, aid, deadline_ms / 1000))
            self.trigger(i, f"assertion{aid}", deadline_ms / 1000, now)

    def trigger(self, i: int, event: str, deadline: float, now: float) -> None:
        a = self.agents[i]
        if a.role == "leader" and a.schedule:
            a.deadline = min(a.deadline, deadline)
            return
        if a.role in ("querying", "member") and not a.granted and math.isnan(a.finished_at):
            return                                   # already asking
        a.granted, a.finished_at = False, math.nan
        a.trigger(now, event, deadline)
        self.engaged.add(i)

    def ask_for_area(self, i: int, gate: str, now: float) -> None:
        """Robot i's moveto waits for exclusive area `gate`."""
        d = self.earliest_deadline(i)
        self.trigger(i, f"area:{gate}", d if d is not None else now + FAR_DEADLINE_S, now)

    def earliest_deadline(self, i: int) -> float | None:
        ds = [deadline for _, _, _, deadline in self.armed(i)]
        return min(ds) / 1000 if ds else None

    def receive(self, i: int, now: float, src: int, payload) -> None:
        a = self.agents[i]
        a.receive(now, src, payload)
        if agent_busy(a):
            self.engaged.add(i)

    def tick(self, now: float) -> None:
        for i in sorted(self.engaged):
            self.agents[i].tick(now)

    def settle(self, now: float, moving) -> None:
        """Grants nobody needs (no moveto, no armed assertion) are released;
        agents with nothing left to do are no longer ticked."""
        for i in sorted(self.engaged):
            a = self.agents[i]
            if a.granted and i not in moving and self.earliest_deadline(i) is None:
                a.finish(now)

    def prune(self) -> None:
        for i in sorted(self.engaged):
            if not agent_busy(self.agents[i]):
                self.engaged.discard(i)
