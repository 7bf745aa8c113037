"""The robot's body in the safe regions: footprint supports over a cone of headings.

A pose ``(x, theta)`` puts the footprint ``F`` (a convex polygon about the reference point)
at ``x + R(theta) F``. For a unit normal ``n`` pointing into free space from a half-plane
boundary ``n . y >= c``, the body keeps ``margin`` from it when

    n . x >= c + margin + s(n),     s(n) = max over theta in the cone of h_{R(theta) F}(-n),

``h`` the support function. The maximum over the cone ``[phi - alpha, phi + alpha]`` is exact
and in closed form per vertex ``f``: ``-n . R(theta) f = |f| cos(theta + angle(f) - angle(-n))``
peaks at 1 when ``angle(-n) - angle(f)`` lies in the cone, else at the nearer end. The legs of
a quadratic Bezier segment kept inside the cone (two linear rows per leg: the cone is convex
for ``alpha < pi / 2``) keep its tangent ``2 ((1 - t) a + t b)``, hence every heading of the
forward-driven segment, inside it. So every pose of a segment whose control points lie in a
region shrunk by ``s`` keeps the footprint ``margin`` from every boundary of that region's
rows: the guarantee is exact, not sampled.

The decomposition for a footprint robot is of the free space eroded by
``margin + inscribed``, ``inscribed`` the distance from the reference point to the
footprint's boundary: every pose whose body keeps the margin has its reference point at least
that far from every obstacle (the disc of that radius about the reference point lies in the
body), so that erosion drops no pose that fits, while the half-width would (a body backed up
to a wall has its reference point only the rear overhang from it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Body",
    "body_of",
    "cone_support",
    "inscribed_radius",
    "cone_normals",
    "CONE_MIN",
    "CONE_PAD",
    "CONE_MAX",
]

#: Smallest half-angle of a heading cone [rad].
CONE_MIN = math.radians(2.0)
#: Half-angle added to half the turn between two pieces [rad], so that cones overlap.
CONE_PAD = math.radians(3.0)
#: Largest half-angle [rad]: a wider cone (a sharp turn) uses the disc instead.
CONE_MAX = math.radians(50.0)
#: Wider half-angles tried first [rad] (room for the curve to sway), where the region still
#: holds its piece of route.
CONE_TRIES = tuple(math.radians(a) for a in (25.0, 15.0, 8.0))


@dataclass(frozen=True)
class Body:
    """A footprint and the margin its regions keep.

    Attributes
    ----------
    footprint : numpy.ndarray
        ``(K, 2)`` convex polygon [m] about the reference point (which lies inside it).
    margin : float
        The safety margin [m] the body keeps.
    inscribed : float
        Distance [m] from the reference point to the footprint's boundary.
    circumradius : float
        Largest distance [m] of a footprint vertex from the reference point.
    """

    footprint: np.ndarray
    margin: float
    inscribed: float
    circumradius: float

    @property
    def point_clearance(self) -> float:
        """Clearance [m] of the reference point that every fitting pose keeps."""
        return self.margin + self.inscribed


def inscribed_radius(footprint: np.ndarray) -> float:
    """Distance [m] from the origin to the boundary of the convex polygon ``footprint``, or 0
    when the origin is not strictly inside it."""
    F = np.asarray(footprint, dtype=float)
    E = np.roll(F, -1, axis=0) - F
    L = np.linalg.norm(E, axis=1)
    cross = (E[:, 0] * -F[:, 1] - E[:, 1] * -F[:, 0]) / L  # origin's side of each edge
    if np.all(cross > 0) or np.all(cross < 0):
        return float(np.min(np.abs(cross)))
    return 0.0


def body_of(world) -> Body | None:
    """The world's robot as a :class:`Body`, or None for a round robot or a footprint whose
    reference point is not strictly inside it (the disc is used then)."""
    F = world.robot.footprint
    if F is None:
        return None
    r_in = inscribed_radius(F)
    if r_in <= 0:
        return None
    F = np.asarray(F, dtype=float)
    return Body(F, float(world.safety_margin), r_in, float(np.linalg.norm(F, axis=1).max()))


def _in_arc(angle: np.ndarray, lo: float, width: float) -> np.ndarray:
    return np.remainder(angle - lo, 2 * math.pi) <= width


def cone_support(footprint: np.ndarray, u: np.ndarray, phi: float, alpha: float) -> np.ndarray:
    """``max over theta in [phi - alpha, phi + alpha] of h_{R(theta) F}(u)`` for each row of
    ``u`` ``(N, 2)`` (unit or not) [m]; exact (per vertex, in closed form)."""
    F = np.asarray(footprint, dtype=float)
    u = np.atleast_2d(np.asarray(u, dtype=float))
    r = np.linalg.norm(F, axis=1)  # (K,)
    af = np.arctan2(F[:, 1], F[:, 0])
    au = np.arctan2(u[:, 1], u[:, 0])
    nu = np.linalg.norm(u, axis=1)
    best = np.full(len(u), -np.inf)
    for k in range(len(F)):
        # u . R(theta) f = |u| |f| cos(au - af - theta): peak where theta = au - af
        peak = _in_arc(au - af[k], phi - alpha, 2 * alpha)
        ends = np.maximum(np.cos(au - af[k] - (phi - alpha)), np.cos(au - af[k] - (phi + alpha)))
        val = nu * r[k] * np.where(peak, 1.0, ends)
        best = np.maximum(best, val)
    return best


def cone_normals(phi: float, alpha: float) -> np.ndarray:
    """``(2, 2)`` rows ``m`` with ``m . d >= 0`` for both iff ``d`` lies in the cone of
    directions ``[phi - alpha, phi + alpha]`` (``alpha < pi / 2``)."""
    lo, hi = phi - alpha, phi + alpha
    return np.array([[-math.sin(lo), math.cos(lo)], [math.sin(hi), -math.cos(hi)]])


def piece_cones(pieces: list[np.ndarray]) -> list[tuple[float, float] | None]:
    """The narrowest heading cone ``(phi, alpha)`` per straight piece ``(2, 2)`` of a route,
    or None where it would be wider than :data:`CONE_MAX` (the disc is kept there): centred
    on the piece's direction, half-angle half the larger turn to a neighbour plus
    :data:`CONE_PAD`, at least :data:`CONE_MIN` (consecutive cones then overlap)."""
    phis = [math.atan2(*(p[1] - p[0])[::-1]) for p in pieces]
    out: list[tuple[float, float] | None] = []
    for k, phi in enumerate(phis):
        turn = 0.0
        for j in (k - 1, k + 1):
            if 0 <= j < len(phis):
                turn = max(turn, abs(math.remainder(phis[j] - phi, 2 * math.pi)))
        alpha = max(CONE_MIN, 0.5 * turn + CONE_PAD)
        out.append((phi, alpha) if alpha <= CONE_MAX else None)
    return out


def cone_tries(cone: tuple[float, float] | None) -> list[tuple[float, float]]:
    """Cones to try for a piece, widest first: :data:`CONE_TRIES` wider than the narrowest
    ``cone``, then ``cone``; ``[(0, pi)]`` (every heading: the disc) for None."""
    if cone is None:
        return [(0.0, math.pi)]
    phi, alpha = cone
    return [(phi, a) for a in CONE_TRIES if a > alpha] + [cone]


def footprint_mode(world, method: str, paper: bool = False) -> Body | None:
    """The body when the PWB smoother runs with footprint-true regions: a footprint robot
    (reference point inside it), a PWB method and the eroded cells, in the planner's
    footprint pass (``world.body_corridor``); else None (the disc)."""
    if paper or not method.startswith("pwb") or not world.body_corridor:
        return None
    return body_of(world)


def cells_clearance(world, method: str, paper: bool = False) -> float:
    """Clearance [m] the decomposition erodes by: ``margin + inscribed`` in footprint mode
    (:func:`footprint_mode`), else ``world.clearance`` (the disc)."""
    body = footprint_mode(world, method, paper)
    return world.clearance if body is None else body.point_clearance


def shifted_corridor(corridor, delta: float):
    """``corridor`` with every row moved inward by ``delta`` [m] (no edge released): a cell of
    the free space eroded by ``r`` becomes a part of the free space eroded by ``r + delta``."""
    from .corridor import Corridor

    b = tuple(np.asarray(bi) - delta for bi in corridor.b_in)
    no_cones = (None,) * len(corridor.cells)  # no cone rows; feasibility decided by the LP first
    return Corridor(corridor.cells, corridor.H, b, b, corridor.portals, corridor.guide, no_cones)
