"""The result of a physical run: the logical fleet's result plus the
world's referee figures (poses, contacts, makespan, radio statistics)."""

from __future__ import annotations

from dataclasses import dataclass, field

from rmr.fleet.fleet import RunResult


@dataclass
class PhysicalRunResult(RunResult):
    poses: list = field(default_factory=list)           # per robot (x, y, theta)
    contacts: int = 0                                   # robot-robot
    obstacle_contacts: int = 0
    makespan: float = 0.0                               # s, last action completion
    radio: dict = field(default_factory=dict)
    corridor_order: list = field(default_factory=list)  # (t, robot, area) gate entries
    armed: list = field(default_factory=list)           # (robot, assertion, deadline s)
    physics_steps: int = 0
    stopped_at_limit: bool = False

    def as_json(self) -> dict:
        out = super().as_json()
        for r, (x, y, th) in zip(out["robots"], self.poses):
            r["pose"] = {"x": round(x, 4), "y": round(y, 4), "theta": round(th, 4)}
        out["contacts"] = self.contacts
        out["obstacle_contacts"] = self.obstacle_contacts
        out["makespan"] = round(self.makespan, 3)
        out["radio"] = self.radio
        return out

    @property
    def deadlines_met(self) -> int:
        return sum(a["met"] for a in self.assertions)

    @property
    def deadlines_missed(self) -> int:
        return sum(a["violated"] for a in self.assertions)
