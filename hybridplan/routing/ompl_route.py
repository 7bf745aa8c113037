"""A coarse, collision-free route from start to goal with OMPL (sampling-based planning).

The robot's real footprint is checked with :class:`~hybridplan.routing.collision.FootprintChecker`
(python-fcl) at ``world.safety_margin``. OMPL is imported only when a route is planned, and
every OMPL object lives inside one function call, so that none is alive at interpreter exit
(nanobind would print "leaked" warnings then).
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import HybridPlanError, RoutingError
from ..world.model import World
from .collision import FootprintChecker, shared_checker

__all__ = ["Route", "NoRouteInTime", "plan_route", "path_to_array", "PLANNERS", "SPACES"]

#: Planner names accepted by :func:`plan_route` and the OMPL classes they select.
PLANNERS = {
    "rrtconnect": "RRTConnect",
    "rrtstar": "RRTstar",
    "bitstar": "BITstar",
    "prmstar": "PRMstar",
}
#: State spaces accepted by :func:`plan_route`.
SPACES = ("se2", "reedsshepp", "dubins")
#: Planners that optimise path length and use the whole time limit.
OPTIMISING = frozenset({"rrtstar", "bitstar", "prmstar"})
#: Planners that handle a state space with asymmetric distance (Dubins: no reversing).
#: RRTstar warns that it needs a symmetric space, and PRMstar's undirected roadmap returned
#: Dubins routes with invalid states.
ASYMMETRIC_OK = frozenset({"rrtconnect"})

_MAX_SEED = 2**31 - 2
_MAX_ROUTE_STATES = 5000


@dataclass(frozen=True)
class Route:
    """A collision-free route found by OMPL.

    Attributes
    ----------
    points : numpy.ndarray
        ``(N, 2)`` positions of the reference point [m], start first, goal last.
    states : numpy.ndarray
        ``(N, 3)`` poses ``(x [m], y [m], yaw [rad])``.
    planner : str
        Planner name, as in :data:`PLANNERS` (lower case).
    space : str
        State space, one of :data:`SPACES`.
    plan_time : float
        Wall-clock time of ``solve`` [s] (setup included, simplification excluded).
    length : float
        Route length [m]: the polyline length of ``points`` in SE(2), the curve length of
        the Reeds-Shepp or Dubins path otherwise.
    simplify_time : float
        Wall-clock time of OMPL's path simplification [s] (0 when not simplified).
    checks : int
        Number of state validity checks (FCL footprint queries) made while planning and
        simplifying.
    seed : int
        The seed given to :func:`plan_route`.
    waypoints : numpy.ndarray or None
        ``(K, 3)`` the planner's own states, before the curves between them were sampled
        (Reeds-Shepp routes of :func:`~hybridplan.routing.guided.plan_guided_route`); None
        otherwise.
    """

    points: np.ndarray
    states: np.ndarray
    planner: str
    space: str
    plan_time: float
    length: float
    simplify_time: float = 0.0
    checks: int = 0
    seed: int = 0
    waypoints: np.ndarray | None = None

    def __post_init__(self) -> None:
        pts = np.array(self.points, dtype=float)
        sts = np.array(self.states, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise RoutingError(f"route points must be an (N >= 2, 2) array; got shape {pts.shape}")
        if sts.shape != (len(pts), 3):
            raise RoutingError(
                f"route states must be an ({len(pts)}, 3) array matching points; got {sts.shape}"
            )
        if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(sts))):
            raise RoutingError("route points and states must be finite")
        pts.setflags(write=False)
        sts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "states", sts)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description."""
        return {
            "planner": self.planner,
            "space": self.space,
            "plan_time": self.plan_time,
            "simplify_time": self.simplify_time,
            "length": self.length,
            "checks": self.checks,
            "seed": self.seed,
            "states": self.states.tolist(),
        }


# --------------------------------------------------------------------------- helpers


class NoRouteInTime(RoutingError):
    """OMPL ran for its whole time limit and found no route (the planning itself was set up:
    start, goal and options were valid)."""


def _wrap_yaw(yaw: float) -> float:
    """``yaw`` [rad] wrapped into [-pi, pi), the range OMPL's SO(2) accepts."""
    w = math.remainder(float(yaw), 2.0 * math.pi)
    return -math.pi if w >= math.pi else w


def _choose_yaw(
    checker: FootprintChecker, x: float, y: float, given: float | None, toward: float, name: str
) -> float:
    """The pose's yaw if given, else ``toward``, else the valid yaw closest to ``toward``."""
    if given is not None:
        yaw = _wrap_yaw(given)
        if not checker.is_valid(x, y, yaw):
            d = checker.distance(x, y, yaw)
            raise RoutingError(
                f"the {name} pose ({x:.3f}, {y:.3f}, yaw {yaw:.3f} rad) has footprint clearance "
                f"{d:.3f} m, less than safety_margin = {checker.inflate:.3f} m"
            )
        return yaw
    # Free heading: the direction of travel, or the nearest valid one (a long footprint may
    # not fit pointing that way next to a wall).
    for k in range(33):
        yaw = _wrap_yaw(toward + (k + 1) // 2 * (1 if k % 2 else -1) * math.pi / 16)
        if checker.is_valid(x, y, yaw):
            return yaw
    d = max(checker.distance(x, y, k * math.pi / 16) for k in range(32))
    raise RoutingError(
        f"the {name} position ({x:.3f}, {y:.3f}) has no heading with footprint clearance "
        f">= safety_margin = {checker.inflate:.3f} m (best clearance {d:.3f} m)"
    )


def _step_length(world: World, space: str) -> float:
    """Longest motion step [m of the space metric] between two checked states.

    Between two states ``s`` apart, any footprint point moves by at most ``f * s`` (``f`` =
    max(1, 2 R) in SE(2), whose metric is |dxy| + 0.5 |dyaw|; 1 + R kappa along Reeds-Shepp
    or Dubins curves), so a state in between is within ``f * s / 2`` of a checked one. With
    ``s = margin / f`` the motion keeps at least half the safety margin.
    """
    R = world.robot.circumradius
    f = max(1.0, 2.0 * R) if space == "se2" else 1.0 + R * world.robot.kappa_max
    margin = world.safety_margin if world.safety_margin > 0 else 0.05 * max(R, 0.1)
    return margin / f


def _normalise_name(value: Any, valid: tuple[str, ...], what: str) -> str:
    if not isinstance(value, str) or value.strip().lower() not in valid:
        raise RoutingError(f"unknown {what} {value!r}; valid: {', '.join(valid)}")
    return value.strip().lower()


def state_space(ob, space: str, rho: float, bounds):
    """The OMPL state space ``space`` (``se2``, ``reedsshepp`` or ``dubins`` with turning
    radius ``rho`` [m]) bounded by ``bounds = (xmin, ymin, xmax, ymax)`` [m]."""
    if space == "se2":
        sp = ob.SE2StateSpace()
    elif space == "reedsshepp":
        sp = ob.ReedsSheppStateSpace(rho)
    else:
        sp = ob.DubinsStateSpace(rho)
    xmin, ymin, xmax, ymax = bounds
    b = ob.RealVectorBounds(2)
    b.setLow(0, xmin)
    b.setHigh(0, xmax)
    b.setLow(1, ymin)
    b.setHigh(1, ymax)
    sp.setBounds(b)
    return sp


@contextlib.contextmanager
def ompl_call(what: str):
    """Run OMPL inside: its log level is restored afterwards, and an OMPL or nanobind error
    is re-raised as :class:`~hybridplan.errors.RoutingError` naming ``what`` (the library's
    own errors pass through)."""
    from ompl import util as ou

    previous = ou.getLogLevel()
    try:
        yield
    except HybridPlanError:
        raise
    except Exception as e:  # OMPL/nanobind errors must not leak as their own types
        raise RoutingError(f"OMPL {what} failed: {e}") from e
    finally:
        ou.setLogLevel(previous)


def ompl_log_level(verbose: bool):
    """OMPL's log level for a planning call (Info when ``verbose``, else Warn); raises
    RoutingError when OMPL does not import."""
    try:
        from ompl import util as ou
    except ImportError as e:
        raise RoutingError(f"OMPL is not installed or fails to import: {e}") from e
    return ou.LogLevel.LOG_INFO if verbose else ou.LogLevel.LOG_WARN


def set_validity(ss, ob, world: World, checker: FootprintChecker, space: str):
    """Give the ``SimpleSetup`` ``ss`` the footprint checker as its state validity checker,
    with the motion resolution of :func:`_step_length`; returns the checker object (its
    ``calls`` count the queries)."""
    return set_si_validity(ss.getSpaceInformation(), ob, world, checker, space)


def set_si_validity(si, ob, world: World, checker: FootprintChecker, space: str):
    """:func:`set_validity` on the ``SpaceInformation`` ``si`` itself (its state space already
    bounded); returns the checker object."""
    validity = _checker_class(ob)(si, checker)
    si.setStateValidityChecker(validity)
    extent = si.getStateSpace().getMaximumExtent()
    si.setStateValidityCheckingResolution(min(0.01, _step_length(world, space) / extent))
    if getattr(checker, "disc", False):  # a polygon footprint keeps OMPL's validator
        validity.motions = _motion_validator_class(ob, space == "se2")(si, validity)
        si.setMotionValidator(validity.motions)
    return validity


def sampled_states(path, world: World, space: str) -> np.ndarray:
    """The ``(N, 3)`` states of the OMPL ``path`` in ``space``: its waypoints in SE(2) (straight
    motions), else its Reeds-Shepp or Dubins curves sampled at the motion-check step of
    :func:`_step_length` so that the polyline follows them (``path`` is interpolated in place)."""
    if space == "se2":
        return path_to_array(path)
    length = float(path.length())
    step = _step_length(world, space)
    count = int(min(_MAX_ROUTE_STATES, max(path.getStateCount(), math.ceil(length / step) + 1)))
    path.interpolate(count)
    return path_to_array(path)


def check_states(checker: FootprintChecker, states: np.ndarray, what: str, space: str) -> None:
    """Raise RoutingError when a returned state ``(x, y, yaw)`` is not valid for ``checker``
    (OMPL validated them already: a failure is a planner/space mismatch)."""
    for i, (x, y, yaw) in enumerate(np.asarray(states).tolist()):
        if not checker.is_valid(x, y, yaw):
            raise RoutingError(
                f"{what} returned a route whose state {i} ({x:.3f}, {y:.3f}, {yaw:.3f}) "
                f"violates the safety margin (space {space})"
            )


def set_start_goal(ss, sp, start: tuple, goal: tuple) -> None:
    """Give the OMPL ``SimpleSetup`` ``ss`` (state space ``sp``, SE(2)-like) the start and
    goal poses ``(x [m], y [m], yaw [rad])``."""
    s0, s1 = sp.allocState(), sp.allocState()
    for st, (x, y, yaw) in ((s0, start), (s1, goal)):
        st.setX(x)
        st.setY(y)
        st.setYaw(yaw)
    ss.setStartAndGoalStates(s0, s1)


#: Answers one validity checker (states) or motion validator (motions) keeps, then it starts
#: again: a state or motion asked again gets the answer it got (OMPL's simplification
#: re-checks about one in eight of a footprint robot's states, measured on 6 aisle worlds,
#: and one in seven of a route's motions, on 30 random-heading worlds).
KEPT_ANSWERS = 200_000


class _Answers:
    """The answers of one exact test by key (a state's or a motion's coordinates), at most
    :data:`KEPT_ANSWERS` of them."""

    def __init__(self, test):
        self._test = test
        self._kept: dict[tuple, bool] = {}

    def __call__(self, key: tuple, *args) -> bool:
        """The answer for ``key``: kept, or ``test(*args)`` (``test(*key)`` without ``args``)."""
        known = self._kept.get(key)
        if known is None:
            if len(self._kept) >= KEPT_ANSWERS:
                self._kept.clear()
            known = self._kept[key] = self._test(*(args or key))
        return known


def _checker_class(ob):
    """An ``ob.StateValidityChecker`` subclass calling the FCL footprint checker.

    A lock serialises the calls: PRMstar runs a second, solution-checking thread that may add
    goal milestones (and check them), while every query of one :class:`FootprintChecker`
    moves its FCL objects in place. (Measured: all calls came from one thread; the
    uncontended lock costs ~0.1 us per call.)
    """

    class FootprintValidity(ob.StateValidityChecker):
        def __init__(self, si, checker: FootprintChecker):
            super().__init__(si)
            self.checker = checker
            self._lock = threading.Lock()
            self.calls = 0
            self.motions = None
            self._answers = _Answers(checker.is_valid)

        def isValid(self, state) -> bool:  # noqa: N802 (OMPL's name)
            with self._lock:
                return self.unlocked(state)

        def unlocked(self, state) -> bool:
            """:meth:`isValid` for a caller that holds ``lock``."""
            self.calls += 1
            return self._answers((state.getX(), state.getY(), state.getYaw()))

        @property
        def lock(self) -> threading.Lock:
            """The lock serialising the FCL queries."""
            return self._lock

    return FootprintValidity


def _motion_validator_class(ob, straight: bool):
    """An ``ob.MotionValidator`` with the answers of OMPL's discrete one, cheaper.

    For a disc robot (measured: with a polygon footprint, whose states near obstacles are
    mostly left to the exact test, the Python loop cost more than OMPL's own, 283 against
    226 ms median on whole solves of 8 aisle worlds).

    OMPL's ``DiscreteMotionValidator`` checks the end state and the states at ``i / n`` of
    the way (``n`` the space's ``validSegmentCount``), each through the Python validity
    checker. This one checks the same states and returns the same answer, but settles in
    Python, without a call from OMPL per state, every state whose position lies where the
    validity bounds hold at every yaw (:meth:`FootprintChecker.surely_valid`); the other
    states are checked exactly, the end state first, as OMPL does. A motion asked again
    between the same two states (about one in seven of a route's, measured on 30
    random-heading worlds: the simplification re-checks them) gets the answer it got.

    ``straight`` (SE(2)): x and y are interpolated linearly, so the positions are computed
    here (:meth:`FootprintChecker.unsettled`) and OMPL interpolates only the states left.
    Otherwise (Reeds-Shepp, Dubins: the motion is a curve whose length is the space's
    distance, travelled uniformly in ``t``) the states ``i / n`` are ``distance / n`` of
    travel apart: from each state interpolated, the states within the radius that the
    bounds settle about it (:meth:`FootprintChecker.settled_radius`) are skipped.
    """

    class BoundsMotionValidator(ob.MotionValidator):
        def __init__(self, si, validity):
            super().__init__(si)
            self._space = si.getStateSpace()
            self._validity = validity
            self._checker = validity.checker
            self._test = self._space.allocState()
            self._check = self._straight if straight else self._curved
            self._answers = _Answers(self._motion)

        def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
            key = (s1.getX(), s1.getY(), s1.getYaw(), s2.getX(), s2.getY(), s2.getYaw())
            return self._answers(key, s1, s2)

        def _motion(self, s1, s2) -> bool:
            with self._validity.lock:  # the bounds move FCL objects too
                exact = self._validity.unlocked
                if not (self._checker.surely_valid(s2.getX(), s2.getY()) or exact(s2)):
                    return False
                n = self._space.validSegmentCount(s1, s2)
                return n < 2 or self._check(s1, s2, n, exact)

        def _straight(self, s1, s2, n: int, exact) -> bool:
            test = self._test
            for i in self._checker.unsettled(s1.getX(), s1.getY(), s2.getX(), s2.getY(), n):
                self._space.interpolate(s1, s2, i / n, test)
                if not exact(test):
                    return False
            return True

        def _curved(self, s1, s2, n: int, exact) -> bool:
            test, radius = self._test, self._checker.settled_radius
            step = self._space.distance(s1, s2) / n  # travel between consecutive states [m]
            i = 1
            while i < n:
                self._space.interpolate(s1, s2, i / n, test)
                r = radius(test.getX(), test.getY())
                if r > 0:
                    i += 1 + int(r / step)
                elif not exact(test):
                    return False
                else:
                    i += 1
            return True

    return BoundsMotionValidator


def _solve(
    world: World,
    checker: FootprintChecker,
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    planner: str,
    space: str,
    time_limit: float,
    seed: int,
    simplify: bool,
    level: Any,
) -> tuple[np.ndarray, float, float, float, int] | None:
    """Seed OMPL and run it, logging at ``level``; every OMPL object is local and dies on return.

    Returns ``None`` when no exact solution was found, else a tuple ``(states, length,
    plan_time, simplify_time, checks)``. No exception holding these frames is raised for the
    no-solution case, so no OMPL object outlives the call.
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    xmin, ymin, xmax, ymax = world.bounds
    rho = 1.0 / world.robot.kappa_max  # turning radius L / tan(delta_max) [m]
    # OMPL logs an error when re-seeding once sampling has started, although re-seeding works
    # (its seed generator is reset, and the generators are created in the same order): seed
    # silently, then log at the chosen level. OMPL refuses seed 0, hence seed + 1.
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(level)
    sp = state_space(ob, space, rho, (xmin, ymin, xmax, ymax))
    ss = og.SimpleSetup(sp)
    si = ss.getSpaceInformation()
    validity = set_validity(ss, ob, world, checker, space)
    set_start_goal(ss, sp, start, goal)
    if planner in OPTIMISING:
        ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(getattr(og, PLANNERS[planner])(si))
    t0 = time.perf_counter()
    ss.setup()
    ss.solve(time_limit)
    plan_time = time.perf_counter() - t0
    if not ss.haveExactSolutionPath():
        return None
    simplify_time = 0.0
    if simplify:
        t0 = time.perf_counter()
        # no time limit: simplify to convergence, deterministic. (Vertex reduction alone was
        # 5 to 19 ms faster per bundled world and left the PWB paths unchanged, but the PWL
        # baseline, which keeps to the route's cells, came out longer: office 21.41 m instead
        # of 18.17 m, narrow_passage 20.18 m instead of 19.56 m; so the full simplification.)
        ss.simplifySolution()
        simplify_time = time.perf_counter() - t0
    path = ss.getSolutionPath()
    # Curves between the states (Reeds-Shepp, Dubins): sampled so that the polyline follows them.
    length = None if space == "se2" else float(path.length())
    states = sampled_states(path, world, space)
    if length is None:
        length = float(np.sum(np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1)))
    return states, length, plan_time, simplify_time, validity.calls


# --------------------------------------------------------------------------- public API


def plan_route(
    world: World,
    planner: str = "rrtconnect",
    time_limit: float = 1.0,
    seed: int = 0,
    space: str = "se2",
    simplify: bool = True,
    verbose: bool = False,
) -> Route:
    """Plan a collision-free route for the robot's footprint from start to goal with OMPL.

    Parameters
    ----------
    world : World
        Bounds (the planning space's bounds), obstacles, robot, start and goal. Every state
        keeps the footprint at least ``world.safety_margin`` [m] from obstacles and bounds;
        motions are checked at a resolution that keeps at least half of it in between.
    planner : {"rrtconnect", "rrtstar", "bitstar", "prmstar"}
        Case-insensitive. RRTConnect returns at its first solution; the others minimise path
        length and use the whole ``time_limit``.
    time_limit : float
        Planning time limit [s].
    seed : int
        Seed in [0, 2**31 - 2] of OMPL's random generator (OMPL receives ``seed + 1``, as it
        refuses 0). The same seed and world give the same route for RRTConnect; the
        optimising planners' result also depends on how many iterations fit in the time.
    space : {"se2", "reedsshepp", "dubins"}
        SE(2) with straight motions, or Reeds-Shepp / Dubins curves of turning radius
        ``robot.wheelbase / tan(robot.max_steering)`` [m].
    simplify : bool
        Apply OMPL's path simplification (shortcutting and smoothing, run to convergence).
    verbose : bool
        Let OMPL log at Info level (default: warnings and errors only).

    Returns
    -------
    Route
        For SE(2), the planner's waypoints (motions between them are straight in x, y and
        linear in yaw); for Reeds-Shepp and Dubins, the curves sampled at the motion-check
        step ``margin / (1 + R kappa_max)`` [m] (R the circumradius), so that the polyline
        of ``points`` follows the curves.

    Raises
    ------
    RoutingError
        For an unknown planner or space, a bad time limit or seed, a start or goal pose
        whose footprint is too close to an obstacle, or when OMPL finds no exact route
        within the time limit.

    Notes
    -----
    Not thread-safe: OMPL's random seed and log level are process-wide. The log level in
    force before the call is restored after it.

    Examples
    --------
    >>> import hybridplan as hp
    >>> route = hp.plan_route(hp.load_world("worlds/sparse.yaml"), seed=1)
    >>> route.points.shape[1], route.length > 12.0
    (2, True)
    """
    planner = _normalise_name(planner, tuple(PLANNERS), "planner")
    space = _normalise_name(space, SPACES, "state space")
    if space == "dubins" and planner not in ASYMMETRIC_OK:
        raise RoutingError(
            f"planner {planner!r} needs a state space with symmetric distance; with the "
            f"'dubins' space use: {', '.join(sorted(ASYMMETRIC_OK))}"
        )
    if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)):
        raise RoutingError(f"time_limit must be a number of seconds > 0 (got {time_limit!r})")
    if not math.isfinite(time_limit) or time_limit <= 0:
        raise RoutingError(f"time_limit must be finite and > 0 [s] (got {time_limit!r})")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise RoutingError(f"seed must be an integer in [0, {_MAX_SEED}] (got {seed!r})")
    seed = int(seed)
    if not 0 <= seed <= _MAX_SEED:
        raise RoutingError(f"seed must be an integer in [0, {_MAX_SEED}] (got {seed})")

    checker = shared_checker(world, world.safety_margin)
    sx, sy, gx, gy = world.start.x, world.start.y, world.goal.x, world.goal.y
    toward = math.atan2(gy - sy, gx - sx)
    start = (sx, sy, _choose_yaw(checker, sx, sy, world.start.yaw, toward, "start"))
    goal = (gx, gy, _choose_yaw(checker, gx, gy, world.goal.yaw, toward, "goal"))

    level = ompl_log_level(verbose)
    with ompl_call(PLANNERS[planner]):
        result = _solve(
            world, checker, start, goal, planner, space, float(time_limit), seed, simplify, level
        )
    if result is None:
        raise NoRouteInTime(
            f"OMPL {PLANNERS[planner]} found no route in {float(time_limit):g} s "
            f"(space {space}, from ({sx:.3f}, {sy:.3f}) to ({gx:.3f}, {gy:.3f}))"
        )
    states, length, plan_time, simplify_time, checks = result
    check_states(checker, states, f"OMPL {PLANNERS[planner]}", space)
    return Route(
        points=states[:, :2],
        states=states,
        planner=planner,
        space=space,
        plan_time=plan_time,
        length=length,
        simplify_time=simplify_time,
        checks=checks,
        seed=seed,
    )


def path_to_array(path: Any) -> np.ndarray:
    """States of an OMPL path, or an array of points or poses, as a validated NumPy array.

    Parameters
    ----------
    path : ompl.geometric.PathGeometric or array_like
        A ``PathGeometric`` whose states are SE(2)-like (``getX``, ``getY``, ``getYaw``:
        SE(2), Reeds-Shepp, Dubins) or 2-D ``RealVector``; or an ``(N, 2)`` / ``(N, 3)``
        array-like of positions [m] or poses ``(x [m], y [m], yaw [rad])``.

    Returns
    -------
    numpy.ndarray
        ``(N, 3)`` for SE(2)-like states and 3-column input, ``(N, 2)`` for RealVector
        states and 2-column input (a copy, float64).

    Raises
    ------
    RoutingError
        For an unsupported state type, a RealVector path that is not 2-D, a wrong shape,
        an empty path, or NaN / infinite values.

    Notes
    -----
    The nanobind bindings expose neither a RealVector state's dimension nor the path's space
    information, and ``state[i]`` is not bounds-checked. Only indices 0 and 1 are read; a
    path of more dimensions is detected when its length differs from that of its x, y
    polyline, and refused.
    """
    if hasattr(path, "getStates") and hasattr(path, "getStateCount"):
        states = list(path.getStates())
        if not states:
            raise RoutingError("the OMPL path has no states")
        first = states[0]
        if all(hasattr(first, a) for a in ("getX", "getY", "getYaw")):
            arr = np.array([(s.getX(), s.getY(), s.getYaw()) for s in states], dtype=float)
        elif type(first).__name__ == "RealVectorStateType":
            arr = np.array([(s[0], s[1]) for s in states], dtype=float)
            xy_length = float(np.sum(np.linalg.norm(np.diff(arr, axis=0), axis=1)))
            if np.all(np.isfinite(arr)) and not math.isclose(
                xy_length, float(path.length()), rel_tol=1e-9, abs_tol=1e-9
            ):
                raise RoutingError(
                    "the OMPL path's RealVector states are not 2-D (its length "
                    f"{path.length():.6g} differs from that of its x, y polyline {xy_length:.6g})"
                )
        else:
            raise RoutingError(
                f"unsupported OMPL state type {type(first).__name__}; supported: SE2, "
                "ReedsShepp and Dubins states (getX/getY/getYaw) and 2-D RealVector states"
            )
    else:
        try:
            arr = np.array(path, dtype=float)
        except (TypeError, ValueError) as e:
            raise RoutingError(
                f"expected an OMPL PathGeometric or an (N, 2) / (N, 3) array of numbers, "
                f"got {type(path).__name__}: {e}"
            ) from e
        if arr.ndim != 2 or arr.shape[1] not in (2, 3):
            raise RoutingError(f"expected an (N, 2) or (N, 3) array; got shape {arr.shape}")
        if len(arr) == 0:
            raise RoutingError("the path has no points")
    if not np.all(np.isfinite(arr)):
        raise RoutingError("the path contains NaN or infinite values")
    return arr
