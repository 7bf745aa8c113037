"""Why there is no path: the bottleneck that the margin closes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DecompositionError
from ..world.model import World
from .decomposition import decompose

__all__ = ["BlockingGap", "blocking_gap", "blocking_place"]


@dataclass(frozen=True)
class BlockingGap:
    """Where the passage from start to goal is narrowest.

    Attributes
    ----------
    text : str
        The explanation (what :func:`blocking_place` returns).
    point : tuple of float or None
        ``(x, y)`` [m] of the narrowest place, None when there is no such place (empty or
        disconnected free space).
    width : float or None
        Width of the gap there [m] (twice the room to the nearest obstacle or bound).
    required : float
        The width a path needs, ``2 (safety_margin + robot size)`` [m].
    """

    text: str
    point: tuple[float, float] | None = None
    width: float | None = None
    required: float = 0.0


def blocking_place(world: World) -> str:
    """The bottleneck between start and goal: the widest possible passage (a maximin path over
    the exact free space's cells, by the room on their shared edges) and where it is narrowest.
    The text of :func:`blocking_gap`.
    """
    return blocking_gap(world).text


def blocking_gap(world: World) -> BlockingGap:
    """:func:`blocking_place` with the place: the point [m] and width [m] of the narrowest gap
    of the widest passage from start to goal (None where there is none)."""
    from ..routing.graph import cell_components

    r = world.clearance
    req = 2 * r

    def gap(text: str, p=None, room=None) -> BlockingGap:
        pt = None if p is None else (float(p[0]), float(p[1]))
        return BlockingGap(text, pt, None if room is None else 2 * float(room), req)

    try:
        dec0 = decompose(world, "triangular", 0.0)
    except DecompositionError:
        return gap("the free space is empty")
    s, g = dec0.locate(world.start.xy), dec0.locate(world.goal.xy)
    if s is None or g is None:
        return gap("start or goal is not in free space")
    comp = cell_components(dec0)
    if comp[s] != comp[g]:
        return gap("start and goal lie in disconnected parts of the free space (no gap at all)")
    t = np.linspace(0.0, 1.0, 21)[:, None]
    edges = []
    for i, j in dec0.adjacency:
        e = dec0.shared_edge(i, j)
        pts = e[0] + t * (e[1] - e[0])
        d = world.distance_to_obstacles(pts)
        k = int(np.argmax(d))
        edges.append((float(d[k]), i, j, pts[k]))
    edges.sort(key=lambda x: -x[0])
    parent = list(range(len(dec0.cells)))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for room, i, j, p in edges:  # Kruskal on descending room: the last edge joining s and g
        parent[find(i)] = find(j)
        if find(s) == find(g):
            if room >= r:
                return gap(
                    f"the widest passage from start to goal, near ({p[0]:.2f}, {p[1]:.2f}) m,"
                    f" is about {2 * room:.2f} m wide, barely wider than 2 x (safety_margin"
                    f" + robot size) = {2 * r:.2f} m: the conservative erosion (obstacle "
                    f"corners grown by a 12-gon, up to 3.5 % more than the margin) closes it",
                    p,
                    room,
                )
            return gap(
                f"the widest passage from start to goal narrows near ({p[0]:.2f}, {p[1]:.2f}) m "
                f"to a gap of about {2 * room:.2f} m, narrower than 2 x (safety_margin + "
                f"robot size) = {2 * r:.2f} m",
                p,
                room,
            )
    return gap("no passage found")
