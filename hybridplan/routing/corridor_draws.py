"""Samples drawn from a corridor of convex cells, and the components of a roadmap: the pure
NumPy / Python parts of the corridor-guided OMPL attempt (:mod:`hybridplan.routing.guided`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..errors import RoutingError

__all__ = ["CorridorDraws", "Components", "UNIFORM_SHARE", "YAW_SPREAD"]

#: Share of the guided samples drawn uniformly over the bounds instead of from the corridor.
UNIFORM_SHARE = 0.1
#: Standard deviation [rad] of a corridor sample's heading about the corridor's direction.
YAW_SPREAD = 0.3
#: Samples drawn per batch.
_BATCH = 4096


class CorridorDraws:
    """Draws batches of ``(x, y, yaw)`` samples from a corridor of convex cells."""

    def __init__(self, polygons: Sequence[np.ndarray], bounds, rng: np.random.Generator):
        tris, owner = [], []
        for k, v in enumerate(polygons):
            v = np.asarray(v, dtype=float)
            for i in range(1, len(v) - 1):
                tris.append((v[0], v[i], v[i + 1]))
                owner.append(k)
        if not tris:
            raise RoutingError("the guided route needs a corridor of at least one cell")
        T = np.array(tris)
        self.origin, self.e1, self.e2 = T[:, 0], T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
        self.owner = np.array(owner)
        area = 0.5 * np.abs(self.e1[:, 0] * self.e2[:, 1] - self.e1[:, 1] * self.e2[:, 0])
        self.cum = np.cumsum(area)
        base = np.concatenate([[0.0], self.cum])
        n = len(polygons)
        self.first = np.searchsorted(self.owner, np.arange(n))  # owner is sorted
        self.end = np.searchsorted(self.owner, np.arange(n), side="right")
        self.lo, self.hi = base[self.first], base[self.end]
        cen = np.array([np.asarray(v, dtype=float).mean(axis=0) for v in polygons])
        ahead = np.vstack([cen[1:], cen[-1:]])
        behind = np.vstack([cen[:1], cen[:-1]])
        d = ahead - behind
        self.yaw = np.arctan2(d[:, 1], d[:, 0])
        self.n = n
        self.bounds = bounds
        self.rng = rng

    def batch(self, m: int = _BATCH) -> list[list[float]]:
        """``m`` samples ``[x, y, yaw]`` [m, m, rad], yaw in [-pi, pi)."""
        rng = self.rng
        passes = -(-m // self.n)
        cells = np.concatenate([rng.permutation(self.n) for _ in range(passes)])[:m]
        # a triangle of the cell by area, then a point uniformly inside it
        t = np.searchsorted(self.cum, self.lo[cells] + rng.random(m) * (self.hi - self.lo)[cells])
        t = np.clip(t, self.first[cells], self.end[cells] - 1)
        u, v = rng.random(m), rng.random(m)
        flip = u + v > 1.0
        u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
        P = self.origin[t] + u[:, None] * self.e1[t] + v[:, None] * self.e2[t]
        yaw = self.yaw[cells] + rng.normal(scale=YAW_SPREAD, size=m)
        uniform = rng.random(m) < UNIFORM_SHARE
        x0, y0, x1, y1 = self.bounds
        P[uniform] = rng.uniform([x0, y0], [x1, y1], (int(uniform.sum()), 2))
        yaw[uniform] = rng.uniform(-math.pi, math.pi, int(uniform.sum()))
        yaw = np.remainder(yaw + math.pi, 2.0 * math.pi) - math.pi
        return np.column_stack([P, yaw]).tolist()


class Components:
    """Union-find over states keyed by their ``(x, y)`` [m]: the roadmap's components."""

    def __init__(self):
        self.parent: dict[tuple[float, float], tuple[float, float]] = {}

    def find(self, k):
        p = self.parent.setdefault(k, k)
        while p != k:
            self.parent[k] = self.parent.setdefault(p, p)
            k, p = p, self.parent[p]
        return k

    def union(self, a, b) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[ra] = rb

    def joined(self, a, b) -> bool:
        return a in self.parent and b in self.parent and self.find(a) == self.find(b)
