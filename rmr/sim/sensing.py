"""What a robot knows of the world: one sensing sweep (`SensorReadings`).

The robot-side parts of the host (the motion layer, avoidance, moveto,
parking, the scheduler agents, the natives) are handed these readings and
the map (the scenario's arena, obstacles and areas), never the world
itself (rmr/sim/world.py): a robot's pose is what it senses, with the
sensing noise model's errors, and its neighbours are relative readings
composed with that sensed pose. tests/sim/test_robot_side.py checks it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclass(slots=True)
class SensorReadings:
    """One sensing sweep of the whole fleet, stored flat; row i of `pose`
    and the pairs whose `nb_robot == i` are robot i's own readings."""
    time: float
    pose: np.ndarray        # (n, 3): sensed x, y, theta
    nb_robot: np.ndarray    # (P,) the sensing robot
    nb_other: np.ndarray    # (P,) the neighbour it senses
    nb_fwd: np.ndarray      # (P,) neighbour centre, body frame, m
    nb_left: np.ndarray
    ob_robot: np.ndarray    # (Q,) the sensing robot
    ob_fwd: np.ndarray      # (Q,) nearest point of an obstacle or wall, body frame, m
    ob_left: np.ndarray
    ed_robot: np.ndarray    # (E,) the sensing robot: obstacle and wall edges in range
    ed_a: np.ndarray        # (E, 2) one end of the edge, body frame (fwd, left)
    ed_b: np.ndarray        # (E, 2) the other end

    def neighbours(self, i: int) -> list[tuple[int, float, float]]:
        """Robot i's neighbours as (robot, fwd, left)."""
        sel = self.nb_robot == i
        return list(zip(self.nb_other[sel].tolist(), self.nb_fwd[sel].tolist(),
                        self.nb_left[sel].tolist()))

    def obstacles(self, i: int) -> list[tuple[float, float]]:
        sel = self.ob_robot == i
        return list(zip(self.ob_fwd[sel].tolist(), self.ob_left[sel].tolist()))

    def neighbour_positions(self, i: int) -> list[tuple[int, float, float]]:
        """Robot i's estimate of its neighbours' positions in the arena
        frame: its own sensed pose composed with the relative readings."""
        x, y, th = self.pose[i]
        c, s = math.cos(th), math.sin(th)
        return [(j, x + f * c - l * s, y + f * s + l * c) for j, f, l in self.neighbours(i)]
