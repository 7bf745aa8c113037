"""Which route a query needs, decided from the poses before any route is planned.

A pose whose heading faces a wall cannot be left (or reached) by a forward path within the
curvature limit: the plain attempts, which smooth a route in its cells with the poses' headings
fixed, fail there one after another (measured on random-heading worlds: every query with such a
pose ended on the gear route, after three failed attempts that took most of its time). The test
here drives the constant-curvature arcs that a car can follow from the start (forward) and into
the goal (arriving forward, so backwards from it), from full left to full right steering; when
none of them runs free for ``BOXED_IN`` turning radii, the pose is *boxed in* and the query goes
to the gear route first. Measured on 120 random-heading worlds (arcs tried up to 3 turning
radii): each of the 33 queries with a pose whose best arc was blocked within 2.6 turning radii
ended on the gear route; a plain path was found only where an arc ran free for the whole
3 radii, and once (a crowded random world) at 2.5. Two radii keep a margin on both sides; the
plain attempts still follow when the gear route fails.

The arcs are sampled (points at most ``ARC_STEP`` turning radii apart) and each sample's
clearance is exact, so "blocked" is never a guess; an arc that slips between samples past an
obstacle only makes the test say "free", which leaves the plain attempts first, as before.

A pose whose arcs run free may still face away from where its route goes.
:func:`route_connections` asks for a forward connection between each pose and a route (the
pipeline asks it of the graph route over the cells before any other route is planned, then of
the first route): the shortest forward path of turning radius ``CONNECT_RADIUS`` times the
robot's (a Dubins curve, OMPL's ``DubinsStateSpace``) from the start to a point of the route
``CONNECT_AT`` such radii along it, heading along the route (and from such a point before the
goal into the goal), free when every sample keeps the clearance. When no such connection is
free to the graph route, the query goes to the gear route before any plain attempt; when only
the first route has none, the graph route's cells are smoothed first. Measured on
random-heading worlds (seeds 0 to 79, the plain attempts run on every query to know the
answer): 40 queries
had a plain path, 40 did not; with the robot's own radius the test found 25 of the 40 and
never a plain one; with 1.25 times it 33 of 40, never a plain one; 1.5 times 37 of 40 but 2
plain ones; twice 38 but 10 plain ones. (The plain attempts bound the curvature by
restricting the control points, which is conservative: a connection at exactly the robot's
radius overstates what they can follow.) The arcs' test alone found 15 of the 40. On seeds
80 to 199 the factor 1.25 found 57 of 75 and sent 1 of 45 plain queries to gears.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..options import Options
from ..world.model import Pose, World

__all__ = [
    "RouteDecision",
    "decide_route",
    "route_connections",
    "free_arc_length",
    "ARCS",
    "ARC_STEP",
    "BOXED_IN",
    "CONNECT_RADIUS",
    "CONNECT_AT",
]

#: Number of constant-curvature arcs tried per pose, from full left to full right steering.
ARCS = 9
#: Largest distance between samples along an arc, in turning radii.
ARC_STEP = 0.04
#: Free arc length, in turning radii, below which a pose is boxed in.
BOXED_IN = 2.0
#: Turning radius of the connections between a pose and its route, in the robot's turning radii.
CONNECT_RADIUS = 1.25
#: Where along the route a connection may join it, in connection radii from the pose.
CONNECT_AT = (1.0, 2.0, 3.0, 4.5, 6.0)
#: Samples of a connection checked at once (the first blocked chunk ends the check).
CONNECT_CHUNK = 24


@dataclass(frozen=True)
class RouteDecision:
    """What a query needs, decided before routing.

    Attributes
    ----------
    gears : bool
        Plan the gear route first (a pose is boxed in).
    reason : str
        Why, naming the pose and the longest free arc (empty when nothing was decided).
    free_arcs : dict
        Longest free arc [m] from the start and into the goal (poses with a yaw).
    seconds : float
        Wall time of the decision [s].
    """

    gears: bool
    reason: str
    free_arcs: dict
    seconds: float


def free_arc_length(world: World, pose: Pose, sign: float, length: float) -> float:
    """The longest constant-curvature arc [m], up to ``length``, that the robot's reference
    point can follow from ``pose`` keeping ``world.clearance`` from obstacles and bounds.

    Parameters
    ----------
    world : World
    pose : Pose
        With a yaw [rad].
    sign : {1.0, -1.0}
        Forward (leaving the start) or backward (the way into the goal, driven in reverse).
    length : float
        The longest arc tried [m].

    Returns
    -------
    float
        The free length [m] of the best arc: up to the first sample that comes closer than
        the clearance, or ``length``.
    """
    k = world.robot.kappa_max
    rho = 1.0 / k
    n = max(2, int(math.ceil(length / (ARC_STEP * rho))))
    s = np.linspace(0.0, length, n + 1)
    c = np.linspace(-k, k, ARCS)[:, None]
    yaw = pose.yaw
    th = yaw + c * s
    straight = np.abs(c) < 1e-12
    safe_c = np.where(straight, 1.0, c)
    dx = np.where(straight, s * math.cos(yaw), (np.sin(th) - math.sin(yaw)) / safe_c)
    dy = np.where(straight, s * math.sin(yaw), (math.cos(yaw) - np.cos(th)) / safe_c)
    xy = np.stack([pose.x + sign * dx, pose.y + sign * dy], axis=-1).reshape(-1, 2)
    blocked = _closer(world, xy, world.clearance - 1e-9).reshape(ARCS, -1)
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), n + 1)
    free = np.where(first > n, length, s[np.minimum(first, n)])
    return float(free.max())


def _closer(world: World, xy: np.ndarray, distance: float) -> np.ndarray:
    """Whether each point ``(N, 2)`` [m] is closer than ``distance`` to an obstacle or to the
    bounds (an indexed within-distance query: no distance is computed where a box settles
    it)."""
    import shapely

    xmin, ymin, xmax, ymax = world.bounds
    x, y = xy[:, 0], xy[:, 1]
    side = np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y))
    out = side < distance
    rest = np.flatnonzero(~out)
    if len(rest):
        out[rest] = world.obstacle_closer(shapely.points(xy[rest]), distance)
    return out


def decide_route(world: World, options: Options) -> RouteDecision:
    """Whether the query goes to the gear route first (see the module's description).

    Only PWB with the curvature limit has a gear route; other options decide nothing.

    Parameters
    ----------
    world : World
    options : Options

    Returns
    -------
    RouteDecision
    """
    t = time.perf_counter()
    if not (options.curvature_limit and options.method == "pwb"):
        return RouteDecision(False, "", {}, time.perf_counter() - t)
    need = BOXED_IN / world.robot.kappa_max
    free, boxed = {}, []
    for key, pose, sign in (("start", world.start, 1.0), ("goal", world.goal, -1.0)):
        if pose.yaw is None:
            continue
        free[key] = free_arc_length(world, pose, sign, need)
        if free[key] < need:
            boxed.append(key)
    reason = ""
    if boxed:
        which = " and the ".join(
            f"{k} ({'leaving' if k == 'start' else 'arriving'} forward: the longest free "
            f"arc is {free[k]:.2f} m)"
            for k in boxed
        )
        reason = (
            f"the {which} is boxed in: no arc within the curvature limit runs free for "
            f"{BOXED_IN:g} turning radii ({need:.2f} m), so the gear route is planned first"
        )
    return RouteDecision(bool(boxed), reason, free, time.perf_counter() - t)


def _polyline_poses(points: np.ndarray):
    """A function of ``d`` [m] giving the pose ``d`` along the polyline ``points`` (heading
    along its segment there, ``d`` clipped to the length), and the polyline's length."""
    seg = np.diff(points, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    keep = lengths > 1e-12
    seg, lengths, starts = seg[keep], lengths[keep], points[:-1][keep]
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    total = float(cum[-1])

    def at(d: float) -> tuple[float, float, float]:
        d = min(d, total)
        i = int(min(np.searchsorted(cum, d, side="right") - 1, len(lengths) - 1))
        p = starts[i] + seg[i] * (d - cum[i]) / lengths[i]
        return float(p[0]), float(p[1]), math.atan2(seg[i, 1], seg[i, 0])

    return at, total


def _connection_free(world: World, space, states, a: tuple, b: tuple, step: float) -> bool:
    """Whether the forward Dubins curve from pose ``a`` to pose ``b`` keeps the clearance at
    samples at most ``step`` [m] apart (``states``: three states of ``space`` to work in)."""
    s0, s1, s = states
    for st, (x, y, yaw) in ((s0, a), (s1, b)):
        st.setX(x)
        st.setY(y)
        st.setYaw(yaw)
    n = max(2, int(math.ceil(space.distance(s0, s1) / step)))
    for lo in range(0, n + 1, CONNECT_CHUNK):  # a blocked curve is mostly blocked early
        ts = range(lo, min(n, lo + CONNECT_CHUNK - 1) + 1)
        xy = np.empty((len(ts), 2))
        for j, i in enumerate(ts):
            space.interpolate(s0, s1, i / n, s)
            xy[j] = s.getX(), s.getY()
        if _closer(world, xy, world.clearance - 1e-9).any():
            return False
    return True


def route_connections(world: World, points: np.ndarray, options: Options) -> RouteDecision:
    """Whether the query goes to the gear route before its plain attempts, by the forward
    connections between each pose and the first route ``points`` (see the module's
    description).

    Parameters
    ----------
    world : World
    points : numpy.ndarray
        ``(N, 2)`` route polyline [m] from the start to the goal.
    options : Options

    Returns
    -------
    RouteDecision
        ``gears`` when a pose with a yaw has no free connection; ``free_arcs`` holds, per
        pose, the route distance [m] of the first free connection (``inf`` when none).
    """
    t = time.perf_counter()
    pts = np.asarray(points, dtype=float)[:, :2]
    if not (options.curvature_limit and options.method == "pwb") or len(pts) < 2:
        return RouteDecision(False, "", {}, time.perf_counter() - t)
    from ompl import base as ob

    rho = CONNECT_RADIUS / world.robot.kappa_max
    space = ob.DubinsStateSpace(rho)
    states = (space.allocState(), space.allocState(), space.allocState())
    joined, blocked = {}, []
    for key, pose, line in (("start", world.start, pts), ("goal", world.goal, pts[::-1])):
        if pose.yaw is None:
            continue
        joined[key] = math.inf
        along, total = _polyline_poses(line)
        for k in CONNECT_AT:
            x, y, yaw = along(k * rho)
            if key == "start":
                a, b = (pose.x, pose.y, pose.yaw), (x, y, yaw)
            else:  # from the route point, heading to the goal, into the goal
                a, b = (x, y, yaw + math.pi), (pose.x, pose.y, pose.yaw)
            if _connection_free(world, space, states, a, b, ARC_STEP * rho):
                joined[key] = min(k * rho, total)
                break
            if k * rho >= total:
                break
        if not math.isfinite(joined[key]):
            blocked.append(key)
    reason = ""
    if blocked:
        which = " and the ".join(blocked)
        verb = "have" if len(blocked) > 1 else "has"
        reason = (
            f"the {which} {verb} no forward connection to its route within "
            f"{CONNECT_AT[-1] * rho:.2f} m (turning radius {rho:.2f} m, "
            f"{CONNECT_RADIUS:g} times the robot's), so the gear route is planned first"
        )
    return RouteDecision(bool(blocked), reason, joined, time.perf_counter() - t)
