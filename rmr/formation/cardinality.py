"""Algorithm 3: distributed cardinality estimation (Flajolet-Martin).

Each robot fills k bitmaps x_1..x_k of l bits: in bitmap a it sets bit y + 1,
where y is the number of leading zeros of an (l - 1)-bit random string, so
P(y = m) = 2^-(m+1) for m < l - 1. Bitmaps travel with the hulls of
Algorithm 2 and merge by OR, so at quiescence every robot holds the OR over
all robots. Algorithm 4 reads R_a, the number of low-order ones of x_a, and
estimates n by 1.2897 * 2^(sum R_a / k), 1.2897 = 1/phi.

Flajolet and Martin: E[R] ~ log2(phi n), phi = 0.77351, sigma(R) ~ 1.12127,
so log2 of the estimate has mean ~ log2 n and spread ~ 1.12127 / sqrt(k)
(k independent bitmaps, no stochastic averaging). R <= l, so the estimate
saturates at 1.2897 * 2^l: l must exceed log2 n by a few bits.

The random strings come from a seeded hash of (seed, robot, a): a robot
needs nothing but its identifier and the fleet-wide seed, and every
experiment is reproducible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

PHI = 0.77351
SIGMA_INFINITY = 1.12127
THESIS_SCALE = 1.2897           # Algorithm 4 line 5, = 1/PHI to four places

_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        x = (x + np.uint64(0x9E3779B97F4A7C15)) & _M64
        x = ((x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & _M64
        x = ((x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & _M64
        return x ^ (x >> np.uint64(31))


def leading_zeros(robots: np.ndarray, seed: int, k: int, l: int) -> np.ndarray:
    """y for each robot (rows) and bitmap (columns): the number of leading
    zeros of an (l-1)-bit random string, i.e. min(Geometric(1/2) - 1, l - 1)."""
    robots = np.asarray(robots, dtype=np.uint64).reshape(-1, 1)
    a = np.arange(k, dtype=np.uint64).reshape(1, -1)
    with np.errstate(over="ignore"):
        h = _splitmix64(_splitmix64(np.uint64(seed) * np.uint64(0x632BE59BD9B4E019) ^ robots)
                        ^ (a * np.uint64(0xD6E8FEB86659FD93)))
    low_bit = h & (~h + np.uint64(1))
    y = np.where(h == 0, 64, np.log2(low_bit.astype(np.float64)).astype(np.int64))
    return np.minimum(y, l - 1)


@dataclass(frozen=True)
class Bitmaps:
    """x_1..x_k of one robot, or the OR of several robots'. Bit 0 is bit 1."""
    words: tuple[int, ...]
    l: int

    @staticmethod
    def of(robot: int, seed: int, k: int, l: int) -> "Bitmaps":
        if not 2 <= l <= 64:
            raise ValueError("l must be between 2 and 64")
        y = leading_zeros(np.array([robot]), seed, k, l)[0]
        return Bitmaps(tuple(1 << int(v) for v in y), l)

    def join(self, other: "Bitmaps") -> "Bitmaps":
        return Bitmaps(tuple(a | b for a, b in zip(self.words, other.words)), self.l)

    def entries(self) -> int:
        return len(self.words)

    def ranks(self) -> tuple[int, ...]:
        """y_a: the number of continuous ones from bit 1 (Algorithm 4 line 2)."""
        return tuple(_low_ones(w) for w in self.words)

    def estimate(self, scale: float = THESIS_SCALE) -> float:
        """p-hat = 1.2897 * 2^(sum y_a / k)."""
        r = self.ranks()
        return scale * 2.0 ** (sum(r) / len(r))

    def saturated(self) -> bool:
        return any(v >= self.l for v in self.ranks())


def _low_ones(word: int) -> int:
    return ((word ^ (word + 1)).bit_length()) - 1


def log2_estimates(n: int, k: int, l: int, seeds: np.ndarray) -> np.ndarray:
    """log2 of the estimate over n robots, one per seed: the OR every robot
    ends with, computed directly. For experiments and tests."""
    robots = np.arange(n)
    out = np.empty(len(seeds))
    for s_index, seed in enumerate(seeds):
        y = leading_zeros(robots, int(seed), k, l)
        words = np.bitwise_or.reduce(np.left_shift(np.uint64(1), y.astype(np.uint64)), axis=0)
        inverted = ~words
        ranks = np.log2((inverted & (~inverted + np.uint64(1))).astype(np.float64))
        ranks = np.where(inverted == 0, 64, ranks)
        out[s_index] = math.log2(THESIS_SCALE) + ranks.mean()
    return out


# ---------------------------------------------------------------- Theorem 4.3.1

def confidence_multiplier(alpha: float) -> float:
    """c with 1 - alpha = erf(c / sqrt 2)."""
    return NormalDist().inv_cdf(1.0 - alpha / 2.0)


def bitmaps_required(alpha: float, beta: float) -> int:
    """Theorem 4.3.1: the smallest k with Pr[|n-hat - n| <= beta n] >= 1 - alpha."""
    c = confidence_multiplier(alpha)
    need = (SIGMA_INFINITY * c / math.log2(1.0 + beta)) ** 2
    if beta < 1.0:
        need = max(need, (-SIGMA_INFINITY * c / math.log2(1.0 - beta)) ** 2)
    return math.ceil(need)


def error_bound(k: int, alpha: float) -> float:
    """The beta Theorem 4.3.1 guarantees for k bitmaps at error probability alpha."""
    half_width = SIGMA_INFINITY * confidence_multiplier(alpha) / math.sqrt(k)
    return max(1.0 - 2.0 ** -half_width, 2.0 ** half_width - 1.0)
