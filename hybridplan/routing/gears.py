"""A route the robot can drive, split into gear segments (forward / reverse runs).

OMPL plans in a curvature-aware space: Reeds-Shepp when the robot may reverse, Dubins when
it may not, with turning radius ``rho = RHO_FACTOR / kappa_max``. The factor leaves room for
the quadratic Bezier anchor that :mod:`hybridplan.smoothing.gears` fits to the route: a
uniform quadratic B-spline whose control points sit on an arc of radius ``rho`` at angle
steps ``theta`` peaks at curvature ``1 / (rho cos^2(theta / 2))``.

States are checked by FCL for a disc of the robot's circumradius at ``safety_margin +
buffer``: a point of the route then keeps ``world.clearance + buffer`` from every obstacle,
the clearance that the safe regions of the smoother require of the curve (the buffer holds
the anchor's small deviation from the route). OMPL checks its motions at discrete states
only, so the returned route is re-sampled every :data:`DENSE_STEP` metres along its curves
and measured exactly (shapely); cusps are located to 1e-9 of the motion by bisection.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import RoutingError
from ..world.model import Pose, World
from .collision import FootprintChecker, shared_checker
from .ompl_route import (
    _choose_yaw,
    ompl_call,
    ompl_log_level,
    set_start_goal,
    set_validity,
    state_space,
)

__all__ = ["GearSegment", "GearRoute", "plan_gear_route", "RHO_FACTOR", "DENSE_STEP"]

#: Turning radius of the route in units of the robot's minimum turning radius 1 / kappa_max.
RHO_FACTOR = 1.1
#: Spacing [m] of the dense re-sampling of the route's curves.
DENSE_STEP = 0.02


@dataclass(frozen=True, eq=False)
class GearSegment:
    """One run of the route driven in one direction.

    Attributes
    ----------
    states : numpy.ndarray
        ``(N, 2 <= N, 3)`` poses ``(x [m], y [m], yaw [rad])`` along the run, about
        :data:`DENSE_STEP` apart, first and last exactly at the run's ends (start, cusp or
        goal).
    direction : int
        +1 driven forward, -1 in reverse. The tangent of the run is ``direction`` times the
        heading ``(cos yaw, sin yaw)``.
    """

    states: np.ndarray
    direction: int

    @property
    def length(self) -> float:
        """Length [m] of the run's polyline."""
        return float(np.linalg.norm(np.diff(self.states[:, :2], axis=0), axis=1).sum())

    @property
    def start(self) -> Pose:
        """The pose the run starts from."""
        return Pose(*(float(v) for v in self.states[0]))

    @property
    def end(self) -> Pose:
        """The pose the run ends at."""
        return Pose(*(float(v) for v in self.states[-1]))


@dataclass(frozen=True, eq=False)
class GearRoute:
    """A curvature-bounded route split at its cusps.

    Attributes
    ----------
    segments : tuple of GearSegment
        The gear segments in order; consecutive ones share the cusp pose.
    waypoints : numpy.ndarray
        ``(K, 3)`` the simplified OMPL path's states.
    space : str
        ``"reedsshepp"`` or ``"dubins"``.
    rho : float
        Turning radius of the route [m].
    length : float
        Curve length of the route [m].
    min_clearance : float
        Smallest exact distance [m] of the dense route to obstacles and bounds.
    plan_time, simplify_time : float
        Wall-clock times [s] of OMPL's solve and simplification (of the attempt returned).
    total_time : float
        Wall-clock time [s] of :func:`plan_gear_route`, all attempts included.
    seed : int
        The seed of the attempt returned.
    buffer : float
        Extra clearance [m] beyond ``world.clearance`` the states were planned with.
    attempts : tuple of str
        What each attempt gave.
    planner : str
        ``"rrtconnect"``, or ``"prm-corridor"`` when planned in given cells.
    """

    segments: tuple[GearSegment, ...]
    waypoints: np.ndarray
    space: str
    rho: float
    length: float
    min_clearance: float
    plan_time: float
    simplify_time: float
    total_time: float
    seed: int
    buffer: float
    attempts: tuple[str, ...] = ()
    planner: str = "rrtconnect"

    @property
    def n_cusps(self) -> int:
        """Number of changes of direction."""
        return len(self.segments) - 1

    @property
    def directions(self) -> tuple[int, ...]:
        """Direction of each gear segment."""
        return tuple(s.direction for s in self.segments)

    @property
    def states(self) -> np.ndarray:
        """All dense poses ``(N, 3)``, each cusp once."""
        parts = [self.segments[0].states] + [s.states[1:] for s in self.segments[1:]]
        return np.vstack(parts)


def _disc_world(world: World, buffer: float) -> World:
    """``world`` with the robot replaced by the disc of its circumradius, margin + buffer."""
    robot = dataclasses.replace(world.robot, footprint=None, radius=world.robot.circumradius)
    return dataclasses.replace(world, robot=robot, safety_margin=world.safety_margin + buffer)


def _disc_checker(world: World, inflate: float) -> FootprintChecker:
    """The checker of ``world``'s robot as the disc of its circumradius at ``inflate`` [m]
    (what ``FootprintChecker(_disc_world(world, buffer), inflate)`` checks), built once per
    map."""
    key = ("disc-checker", float(inflate))
    return world.memo(key, lambda: FootprintChecker(_disc_world(world, 0.0), inflate=inflate))


class _Sampler:
    """Poses along the OMPL motion between two states (``interpolate`` of the space)."""

    def __init__(self, sp, a, b):
        self.sp, self.a, self.b = sp, a, b
        self.out = sp.allocState()

    def __call__(self, t: float) -> tuple[float, float, float]:
        self.sp.interpolate(self.a, self.b, float(t), self.out)
        return self.out.getX(), self.out.getY(), self.out.getYaw()


def _motion_sign(p: tuple, q: tuple) -> int:
    """+1 when the step from pose ``p`` to ``q`` goes along p's heading, else -1."""
    d = (q[0] - p[0]) * math.cos(p[2]) + (q[1] - p[1]) * math.sin(p[2])
    return 1 if d >= 0 else -1


def _cusp(f: _Sampler, lo: float, hi: float, sign_lo: int, length: float) -> float:
    """Parameter of the change of direction in ``[lo, hi]`` (bisection on the motion sign)."""
    eta = 1e-7 / max(length, 1e-9)
    for _ in range(60):
        if hi - lo < 1e-10:
            break
        mid = 0.5 * (lo + hi)
        if _motion_sign(f(mid), f(mid + eta)) == sign_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _dense(sp, states: list, step: float) -> tuple[list, list]:
    """Dense poses along the motions between ``states`` and the direction of every step;
    cusps inside a motion are inserted exactly.

    The direction of motion is taken at every sample from a displacement of 1e-7 of the
    motion (forward; backward at the motion's end); a step whose two ends disagree holds a
    cusp, located by bisection. Where the steps before and after a sample go the same way as
    its own step, no cusp is near it and its direction is that step's (a chord of a curve of
    turning radius rho turns from the tangent by at most step / (2 rho), far below a right
    angle): the 1e-7 displacement is sampled only next to a change of direction."""
    poses = [(states[0].getX(), states[0].getY(), states[0].getYaw())]
    signs: list[int] = []
    for a, b in zip(states[:-1], states[1:], strict=True):
        length = float(sp.distance(a, b))
        if length <= 1e-12:
            continue
        f = _Sampler(sp, a, b)
        eta = 1e-7 / length
        ts = np.linspace(0.0, 1.0, max(2, math.ceil(length / step) + 1))
        seg = [f(t) for t in ts]
        chord = [_motion_sign(p, q) for p, q in zip(seg[:-1], seg[1:], strict=True)]
        last = len(chord) - 1
        local = [
            c
            if (j == 0 or chord[j - 1] == c) and (j == last or chord[j + 1] == c)
            else _motion_sign(seg[j], f(ts[j] + eta))
            for j, c in enumerate(chord)
        ]
        local.append(_motion_sign(f(1.0 - eta), seg[-1]))
        for j in range(len(ts) - 1):
            if local[j] != local[j + 1]:
                tc = _cusp(f, ts[j], ts[j + 1], local[j], length)
                if ts[j] < tc < ts[j + 1]:
                    poses.append(f(tc))
                    signs.append(local[j])
                signs.append(local[j + 1])
            else:
                signs.append(local[j])
            poses.append(seg[j + 1])
    return poses, signs


def _split(poses: list, signs: list) -> tuple[GearSegment, ...]:
    """Gear segments: maximal runs of equal direction, sharing their end poses."""
    P = np.asarray(poses, dtype=float)
    d = np.asarray(signs, dtype=int)
    keep = np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1) > 1e-12
    segs = []
    first = 0
    for k in range(1, len(d) + 1):
        if k == len(d) or d[k] != d[first]:
            idx = [first] + [j + 1 for j in range(first, k) if keep[j]]
            if len(idx) >= 2:
                if segs and segs[-1].direction == int(d[first]):  # a vanishing run between
                    prev = segs.pop()
                    idx = idx[1:]
                    st = np.vstack([prev.states, P[idx]])
                    segs.append(GearSegment(st, int(d[first])))
                else:
                    segs.append(GearSegment(P[idx], int(d[first])))
            first = k
    return tuple(segs)


def _solve_once(world, checker, start, goal, space, rho, time_limit, seed, level, until=None):
    """One OMPL solve + simplification; returns ``(waypoints, poses, signs, length, plan
    time, simplify time)`` or None. Every OMPL object dies on return. With ``until`` (a
    ``time.perf_counter()`` deadline) the simplification stops there (OMPL's same
    simplification, whose result is the converged one when the time suffices)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(level)
    sp = state_space(ob, space, rho, world.bounds)
    ss = og.SimpleSetup(sp)
    si = ss.getSpaceInformation()
    set_validity(ss, ob, world, checker, space)
    set_start_goal(ss, sp, start, goal)
    ss.setPlanner(og.RRTConnect(si))
    t0 = time.perf_counter()
    ss.setup()
    ss.solve(time_limit)
    plan_time = time.perf_counter() - t0
    if not ss.haveExactSolutionPath():
        return None
    t0 = time.perf_counter()
    ss.simplifySolution(0.0 if until is None else max(until - t0, 1e-3))  # 0: to convergence
    simplify_time = time.perf_counter() - t0
    path = ss.getSolutionPath()
    states = list(path.getStates())
    waypoints = np.array([(s.getX(), s.getY(), s.getYaw()) for s in states])
    poses, signs = _dense(sp, states, DENSE_STEP)
    return waypoints, poses, signs, float(path.length()), plan_time, simplify_time


def _solve_in_cells(world, checker, corridor, rho, time_limit, seed, verbose):
    """:func:`_solve_once` with OMPL's PRM sampling the ``corridor`` cells (Reeds-Shepp
    space): the same tuple, or None when it finds no route."""
    from ompl import base as ob

    from .guided import plan_guided_route

    try:
        r = plan_guided_route(
            world, corridor, time_limit=time_limit, seed=seed, space="reedsshepp",
            verbose=verbose, rho=rho, checker=checker, shortcut=True,
        )  # fmt: skip
    except RoutingError:
        return None
    sp = state_space(ob, "reedsshepp", rho, world.bounds)
    states = []
    for x, y, yaw in r.waypoints.tolist():
        st = sp.allocState()
        st.setX(x)
        st.setY(y)
        st.setYaw(yaw)
        states.append(st)
    poses, signs = _dense(sp, states, DENSE_STEP)
    return r.waypoints, poses, signs, r.length, r.plan_time, r.simplify_time


def _body_world(world: World, buffer: float) -> World:
    """``world`` with its footprint polygon kept and the margin grown by ``buffer``."""
    return dataclasses.replace(world, safety_margin=world.safety_margin + buffer)


class _NearEndsRelaxed:
    """Validity of the footprint at ``margin + buffer``, relaxed to ``margin`` within
    ``radius`` [m] of the start and the goal (a pose with less room than the buffer then
    costs the buffer only near it, not along the whole route)."""

    def __init__(self, strict: FootprintChecker, plain: FootprintChecker, ends, radius: float):
        self.strict, self.plain = strict, plain
        self.inflate = plain.inflate
        self.ends = [(float(x), float(y)) for x, y in ends]
        self.r2 = float(radius) ** 2

    def is_valid(self, x: float, y: float, yaw: float = 0.0) -> bool:
        """Valid at the margin, and at margin + buffer away from the ends."""
        if not self.plain.is_valid(x, y, yaw):
            return False
        if any((x - ex) ** 2 + (y - ey) ** 2 <= self.r2 for ex, ey in self.ends):
            return True
        return self.strict.is_valid(x, y, yaw)

    def distance(self, x: float, y: float, yaw: float = 0.0) -> float:
        """The footprint's clearance [m] at the pose."""
        return self.plain.distance(x, y, yaw)


def _body_end_poses(world: World, buf: float, tried: list):
    """As :func:`_end_poses` for the footprint: the poses need only the margin; when one has
    less room than ``margin + buf``, the buffer is relaxed near the start and the goal only."""
    sx, sy, gx, gy = world.start.x, world.start.y, world.goal.x, world.goal.y
    toward = math.atan2(gy - sy, gx - sx)
    plain = shared_checker(world, world.safety_margin)
    start = (sx, sy, _choose_yaw(plain, sx, sy, world.start.yaw, toward, "start"))
    goal = (gx, gy, _choose_yaw(plain, gx, gy, world.goal.yaw, toward, "goal"))
    dw = _body_world(world, buf)
    strict = shared_checker(world, dw.safety_margin)  # the same robot: only the margin grows
    if buf <= 0 or (strict.is_valid(*start) and strict.is_valid(*goal)):
        return buf, dw, strict, start, goal
    radius = world.robot.circumradius + 1.0 / world.robot.kappa_max
    tried.append(f"buffer {buf:g} m relaxed within {radius:.2f} m of the start and the goal")
    return buf, dw, _NearEndsRelaxed(strict, plain, (start[:2], goal[:2]), radius), start, goal


def _end_poses(world: World, buf: float, tried: list, body: bool = False):
    """The planning world, its checker and the start and goal poses; without the buffer
    when a pose has less room than it (noted in ``tried``)."""
    if body:
        return _body_end_poses(world, buf, tried)
    sx, sy, gx, gy = world.start.x, world.start.y, world.goal.x, world.goal.y
    toward = math.atan2(gy - sy, gx - sx)
    while True:
        dw = _disc_world(world, buf)
        checker = _disc_checker(world, dw.safety_margin)
        try:
            start = (sx, sy, _choose_yaw(checker, sx, sy, world.start.yaw, toward, "start"))
            goal = (gx, gy, _choose_yaw(checker, gx, gy, world.goal.yaw, toward, "goal"))
        except RoutingError as e:
            if buf <= 0:
                raise
            tried.append(f"buffer {buf:g} m: {e}")
            buf = 0.0
            continue
        return buf, dw, checker, start, goal


def _dense_clearance(world: World, P: np.ndarray, body: bool) -> tuple[float, float]:
    """Smallest exact clearance [m] of the dense poses ``P`` (the reference point's, or the
    footprint polygon's at each pose with ``body``, by shapely) and the clearance required."""
    if not body:
        from ..evaluation.verify import min_obstacle_distance

        # world.distance_to_obstacles(P[:, :2]).min(), the same value, fewer queries
        return min_obstacle_distance(world, P[:, :2]), world.clearance
    from ..evaluation.footprint import smallest_clearance

    return smallest_clearance(world, P)[0], world.safety_margin  # footprint_clearances' min


def _checked_route(world: World, out: tuple, body: bool, space: str, rho: float, seed: int, buf):
    """The route of one OMPL solve's output, split at its cusps, or None when its dense
    poses come closer than required (``world.clearance``, or the margin with the body);
    with what it gave, in words."""
    waypoints, poses, signs, length, t_plan, t_simp = out
    dmin, need = _dense_clearance(world, np.asarray(poses), body)
    if dmin < need - 1e-9:
        why = f"the dense route comes to {dmin:.4f} m of an obstacle (required {need:.4f} m)"
        return None, why
    segments = _split(poses, signs)
    route = GearRoute(
        segments=segments,
        waypoints=waypoints,
        space=space,
        rho=rho,
        length=length,
        min_clearance=dmin,
        plan_time=t_plan,
        simplify_time=t_simp,
        total_time=0.0,
        seed=seed,
        buffer=buf,
    )
    return route, f"route with {len(segments) - 1} cusps"


def plan_gear_route(
    world: World,
    time_limit: float = 1.0,
    seed: int = 0,
    reverse: bool | None = None,
    buffer: float = 0.02,
    attempts: int = 3,
    verbose: bool = False,
    body: bool = False,
    candidates: int = 1,
    until: float | None = None,
    corridor: list | None = None,
) -> GearRoute:
    """Plan a route of bounded curvature (RRTConnect, simplified) and split it at its cusps.

    Parameters
    ----------
    world : World
        The problem; a start (goal) without yaw gets the direction towards the goal (from
        the start), or the nearest valid heading.
    time_limit : float
        OMPL's planning time limit per attempt [s].
    seed : int
        Seed of the first attempt (attempt ``k`` uses ``seed + k``).
    reverse : bool, optional
        Whether the robot may reverse (Reeds-Shepp) or not (Dubins). Default: the robot's
        ``reverse`` attribute, True when it has none.
    buffer : float
        Extra clearance [m] of the planned states beyond ``world.clearance``. When the start
        or goal pose has less room, the attempt is repeated without it.
    attempts : int
        Planning attempts (seeds) before giving up; an attempt whose dense route comes
        closer than ``world.clearance`` to an obstacle is discarded.
    verbose : bool
        Let OMPL log at Info level.
    body : bool
        Check the states with the robot's footprint polygon at the margin + ``buffer`` (and
        the dense route with the footprint, exactly) instead of the disc of its circumradius
        at ``world.clearance + buffer``. The robot must have a footprint.
    candidates : int
        Routes to plan (seeds in turn); the one with the fewest cusps, then the shortest, is
        returned. 1: the first route found.
    until : float, optional
        A deadline (a ``time.perf_counter()`` value): no attempt plans, and no simplification
        runs, past it.
    corridor : list of (K, 2) arrays, optional
        Convex cells [m] to plan in (Reeds-Shepp only): OMPL's PRM sampling them
        (:func:`~hybridplan.routing.guided.plan_guided_route`) instead of RRTConnect across
        the bounds, for the maze of a map, where RRTConnect finds no route in its time.

    Returns
    -------
    GearRoute

    Raises
    ------
    RoutingError
        When no attempt gives a route whose dense samples keep ``world.clearance`` (the
        message lists what each attempt gave), or for invalid arguments.
    """
    t_all = time.perf_counter()
    if not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit) and time_limit > 0):
        raise RoutingError(f"time_limit must be a finite number > 0 [s] (got {time_limit!r})")
    if not (math.isfinite(buffer) and buffer >= 0):
        raise RoutingError(f"buffer must be a finite number >= 0 [m] (got {buffer!r})")
    if reverse is None:
        reverse = bool(getattr(world.robot, "reverse", True))
    space = "reedsshepp" if reverse else "dubins"
    rho = RHO_FACTOR / world.robot.kappa_max
    in_cells = corridor is not None and space == "reedsshepp"
    level = ompl_log_level(verbose)
    tried: list[str] = []
    found: list[GearRoute] = []
    buf = buffer
    for k in range(max(1, int(attempts)) + max(1, int(candidates)) - 1):
        limit = float(time_limit)
        if until is not None:  # never plan past the caller's deadline
            limit = min(limit, until - time.perf_counter())
            if limit <= 0:
                tried.append("the deadline ran out")
                break
        buf, dw, checker, start, goal = _end_poses(world, buf, tried, body)
        if in_cells:
            out = _solve_in_cells(dw, checker, corridor, rho, limit, seed + k, verbose)
        else:
            with ompl_call(f"RRTConnect ({space})"):
                out = _solve_once(
                    dw, checker, start, goal, space, rho, limit, seed + k, level, until
                )
        if out is None:
            tried.append(f"seed {seed + k}: no route in {limit:g} s")
            if body and buf > 0:  # the buffer may be what closes a passage: plan without it
                buf = 0.0
                tried.append("the next attempts without the buffer")
            if not found and k + 1 >= attempts:  # extra seeds choose among routes only
                break
            continue
        route, why = _checked_route(world, out, body, space, rho, seed + k, buf)
        tried.append(f"seed {seed + k}: {why}")
        if route is None:
            continue
        if in_cells:
            route = dataclasses.replace(route, planner="prm-corridor")
        found.append(dataclasses.replace(route, total_time=time.perf_counter() - t_all))
        if len(found) >= candidates:
            break
    if found:  # the fewest cusps, then the shortest
        best = min(found, key=lambda r: (r.n_cusps, r.length))
        return dataclasses.replace(
            best, total_time=time.perf_counter() - t_all, attempts=tuple(tried)
        )
    raise RoutingError(
        f"no drivable {space} route (turning radius {rho:.3f} m) from ({world.start.x:.3f}, "
        f"{world.start.y:.3f}) to ({world.goal.x:.3f}, {world.goal.y:.3f}): " + "; ".join(tried)
    )
