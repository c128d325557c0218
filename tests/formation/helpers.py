"""Placements for the formation tests."""

from __future__ import annotations

import math
import random


def scattered(n: int, seed: int, spread: float = 3.0, min_gap: float = 0.05) -> dict[int, tuple[float, float]]:
    """n points in a square, pairwise at least min_gap apart (robots do not overlap)."""
    rng = random.Random(seed)
    pts: list[tuple[float, float]] = []
    while len(pts) < n:
        p = (rng.uniform(0, spread), rng.uniform(0, spread))
        if all(math.dist(p, q) >= min_gap for q in pts):
            pts.append(p)
    return dict(enumerate(pts))
