"""A second OMPL attempt guided by the cell decomposition: OMPL's PRM sampling the corridor.

When the planner of :func:`~hybridplan.routing.ompl_route.plan_route` finds no route although
the decomposition connects start and goal (a long slalom: RRTConnect's uniform samples rarely
fall where the next gate is passed), :func:`plan_guided_route` runs OMPL's PRM with a valid-state
sampler that draws from a *corridor*: a sequence of convex cells (the graph route's). Each batch
of samples takes the corridor's cells in a fresh random order (every cell once per pass:
stratified, so no cell waits for its turn as with independent draws), a point uniformly inside
the cell (a triangle of its fan by area, then uniformly in it) and a heading along the corridor
there (the direction from the previous cell's centre to the next one's) with a normal spread of
:data:`YAW_SPREAD`; a share :data:`UNIFORM_SHARE` of the samples is uniform over the bounds, so
the roadmap is not confined to the corridor. Every sample is checked with the FCL footprint
checker at ``world.safety_margin``, as OMPL's own states are.

In SE(2) a motion is a straight segment with the yaw interpolated, so every point of the
footprint stays within the circumradius of the segment: a segment at least ``world.clearance``
from every obstacle and inside the bounds eroded by it is valid (one indexed shapely query
instead of a state check every few centimetres). For a disc robot that is also necessary, so
the test is exact (and continuous, where OMPL's discrete check samples the motion); for a
footprint robot a segment that fails it is handed to OMPL's discrete check. Reeds-Shepp motions
are checked by OMPL's discrete check.

Reproducible: PRM checks for a solution in a second thread while the roadmap grows, so the
roadmap it answers from would depend on thread timing. Here the roadmap grows in the calling
thread (``growRoadmap``) until the components of its accepted motions (tracked here, as PRM
adds an edge exactly when a motion is valid) join the start and the goal; only then is PRM's
``solve`` called, with the sampler switched off, to extract the path from that roadmap. The
same world, corridor and seed give the same route.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from ..errors import RoutingError
from ..world.model import World
from .collision import FootprintChecker, shared_checker
from .corridor_draws import UNIFORM_SHARE, YAW_SPREAD, Components, CorridorDraws
from .ompl_route import (
    NoRouteInTime,
    Route,
    _choose_yaw,
    _step_length,
    check_states,
    ompl_call,
    ompl_log_level,
    path_to_array,
    set_start_goal,
    set_validity,
    state_space,
)

__all__ = ["plan_guided_route", "GUIDED_SHARE", "UNIFORM_SHARE", "YAW_SPREAD"]

#: Share of the route's time limit given to the guided attempt when the planner returns at its
#: first solution (RRTConnect): the plain attempt keeps the rest.
GUIDED_SHARE = 0.5
#: Nearest roadmap neighbours PRM tries to connect to each new milestone (PRM's default).
NEIGHBOURS = 10
#: Rounds of OMPL's vertex reduction at most.
_REDUCE_ROUNDS = 8


def _classes(ob):
    """The sampler and motion-validator subclasses of OMPL's (``ob`` is ``ompl.base``)."""

    class CorridorSampler(ob.ValidStateSampler):
        def __init__(self, si, draws: CorridorDraws, validity, stats: dict):
            super().__init__(si)
            self.setName("corridor")
            self._draws, self._valid, self._stats = draws, validity, stats
            self._buf: list[list[float]] = []
            self.enabled = True

        def sample(self, state) -> bool:
            if not self.enabled:
                return False
            for _ in range(100):
                if not self._buf:
                    self._buf = self._draws.batch()
                    self._buf.reverse()
                x, y, yaw = self._buf.pop()
                self._stats["samples"] += 1
                state.setX(x)
                state.setY(y)
                state.setYaw(yaw)
                if self._valid.isValid(state):
                    return True
            return False

        def sampleNear(self, state, near, distance) -> bool:  # noqa: N802 (OMPL's name)
            return False  # PRM's roadmap growth uses sample() only

    class TrackedMotions(ob.MotionValidator):
        """Straight SE(2) motions by the clearance of their segment (see the module notes),
        others by OMPL's discrete check; every valid motion joins its states' components."""

        def __init__(self, si, world: World, discrete, segment_test: bool, comps, stats):
            super().__init__(si)
            self._discrete, self._comps, self._stats = discrete, comps, stats
            self._segment = segment_test
            self._exact = world.robot.footprint is None
            self._tree = world.obstacle_tree if world.obstacles else None
            r = world.clearance
            self._below = float(np.nextafter(r, -np.inf))
            import shapely

            self._line, self._point = shapely.linestrings, shapely.points
            x0, y0, x1, y1 = world.bounds
            self._box = (x0 + r, y0 + r, x1 - r, y1 - r)

        def _clear(self, ax, ay, bx, by) -> bool:
            x0, y0, x1, y1 = self._box
            if not (min(ax, bx) >= x0 and max(ax, bx) <= x1):
                return False
            if not (min(ay, by) >= y0 and max(ay, by) <= y1):
                return False
            if self._tree is None:
                return True
            # a zero-length segment is its point (GEOS's within-distance test finds nothing
            # near a zero-length line)
            seg = self._line([[ax, ay], [bx, by]]) if (ax, ay) != (bx, by) else self._point(ax, ay)
            return len(self._tree.query(seg, predicate="dwithin", distance=self._below)) == 0

        def checkMotion(self, a, b) -> bool:  # noqa: N802 (OMPL's name)
            self._stats["motions"] += 1
            ax, ay, bx, by = a.getX(), a.getY(), b.getX(), b.getY()
            ok = False
            if self._segment:
                ok = self._clear(ax, ay, bx, by)
                if not ok and not self._exact:
                    ok = self._discrete.checkMotion(a, b)
            else:
                ok = self._discrete.checkMotion(a, b)
            if ok:
                self._comps.union((ax, ay), (bx, by))
            return ok

    return CorridorSampler, TrackedMotions


def plan_guided_route(
    world: World,
    corridor: Sequence[np.ndarray],
    time_limit: float = 1.0,
    seed: int = 0,
    space: str = "se2",
    simplify: bool = True,
    verbose: bool = False,
    leads: tuple[np.ndarray, np.ndarray] | None = None,
    rho: float | None = None,
    checker: FootprintChecker | None = None,
    shortcut: bool = False,
) -> Route:
    """Plan a route with OMPL's PRM sampling the cells of ``corridor`` (see the module notes).

    Parameters
    ----------
    world : World
        Its start and goal are the route's ends; states keep the footprint at least
        ``world.safety_margin`` [m] from obstacles and bounds, as with :func:`plan_route`.
    corridor : sequence of (K, 2) arrays
        Convex cells [m] (vertices in order) from start to goal, e.g. the graph route's cells
        of the decomposition eroded by ``world.clearance``.
    time_limit : float
        Planning time limit [s] (roadmap growth; extraction and simplification after it).
    seed : int
        Seed of OMPL's generator (``seed + 1``, as in :func:`plan_route`) and of the corridor
        sampler's.
    space : {"se2", "reedsshepp"}
        The state space (PRM's roadmap is undirected: the asymmetric Dubins space is refused).
    simplify : bool
        Apply OMPL's vertex reduction (shortcuts between states of the path) in rounds
        until one removes nothing (at most 8).
    verbose : bool
        Let OMPL log at Info level.
    leads : pair of (2,) arrays, optional
        Points [m] to plan between instead of the start and the goal (e.g. one turning radius
        ahead of the start and behind the goal), with the poses' yaws, when both keep the
        margin; the route then runs start, leads' route, goal.
    rho : float, optional
        Turning radius [m] of the Reeds-Shepp space (default ``1 / robot.kappa_max``).
    checker : FootprintChecker, optional
        The states' validity (default the footprint at ``world.safety_margin``).
    shortcut : bool
        After the vertex reduction, OMPL's whole simplification (``simplifyMax``: shortcuts,
        B-spline smoothing), which removes needless cusps of a Reeds-Shepp route (measured on
        the bundled warehouse map's gear routes: 2 to 3 cusps instead of 4 to 5, 34 m instead
        of 38 m); it grows quadratically with the states.

    Returns
    -------
    Route
        From the world's start to its goal. ``planner`` is ``"prm-corridor"``; ``checks``
        counts the footprint checks of samples and states (motions checked by their segment
        are not counted).

    Raises
    ------
    RoutingError
        For the Dubins space, an empty corridor, a start or goal pose too close to an
        obstacle, or when no route is found within ``time_limit``.
    """
    if space not in ("se2", "reedsshepp"):
        raise RoutingError(
            f"the guided route needs a state space with symmetric motions (se2 or reedsshepp), "
            f"got {space!r}"
        )
    if not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit) and time_limit > 0):
        raise RoutingError(f"time_limit must be finite and > 0 [s] (got {time_limit!r})")
    if checker is None:
        checker = shared_checker(world, world.safety_margin)
    start, goal, led = _ends(world, checker, leads)
    draws = CorridorDraws(corridor, world.bounds, np.random.default_rng(seed))
    level = ompl_log_level(verbose)
    with ompl_call("PRM (corridor-guided)"):
        out = _solve(
            world, checker, draws, start, goal, space, float(time_limit), seed, simplify, level,
            rho, shortcut,
        )  # fmt: skip
    if out is None:
        raise NoRouteInTime(
            f"OMPL PRM sampling the {len(corridor)} corridor cells found no route in "
            f"{float(time_limit):g} s (space {space})"
        )
    states, length, plan_time, simplify_time, checks, waypoints = out
    check_states(checker, states, "the corridor-guided OMPL PRM", space)
    if led:  # the straight lead pieces keep the clearance (see lead_points)
        ends = []
        for pose, planned in ((world.start, start), (world.goal, goal)):
            ends.append((pose.x, pose.y, planned[2] if pose.yaw is None else pose.yaw))
        states = np.vstack([ends[0], states, ends[1]])
    return Route(
        points=states[:, :2],
        states=states,
        planner="prm-corridor",
        space=space,
        plan_time=plan_time,
        length=length,
        simplify_time=simplify_time,
        checks=checks,
        seed=int(seed),
        waypoints=None if space == "se2" else waypoints,
    )


def _ends(world: World, checker: FootprintChecker, leads):
    """The poses ``(x, y, yaw)`` to plan between: the lead points' when both keep the margin,
    else the start's and the goal's; and whether the leads are used."""
    sx, sy, gx, gy = world.start.x, world.start.y, world.goal.x, world.goal.y
    toward = math.atan2(gy - sy, gx - sx)
    if leads is not None:
        (ax, ay), (bx, by) = (tuple(map(float, p)) for p in leads)
        moved = (ax, ay) != (sx, sy) or (bx, by) != (gx, gy)
        try:
            a = (ax, ay, _choose_yaw(checker, ax, ay, world.start.yaw, toward, "lead-out"))
            b = (bx, by, _choose_yaw(checker, bx, by, world.goal.yaw, toward, "lead-in"))
            if moved:
                return a, b, True
        except RoutingError:
            pass
    start = (sx, sy, _choose_yaw(checker, sx, sy, world.start.yaw, toward, "start"))
    goal = (gx, gy, _choose_yaw(checker, gx, gy, world.goal.yaw, toward, "goal"))
    return start, goal, False


def _solve(
    world, checker, draws, start, goal, space, time_limit, seed, simplify, level, rho=None,
    shortcut=False,
):  # fmt: skip
    """Grow PRM's roadmap until it joins start and goal, then extract and simplify the path;
    ``None`` when the time runs out first. Every OMPL object is local to this call."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(level)
    rho = 1.0 / world.robot.kappa_max if rho is None else float(rho)
    sp = state_space(ob, space, rho, world.bounds)
    ss = og.SimpleSetup(sp)
    si = ss.getSpaceInformation()
    validity = set_validity(ss, ob, world, checker, space)
    Sampler, Motions = _classes(ob)
    stats = {"samples": 0, "motions": 0}
    comps = Components()
    motions = Motions(si, world, si.getMotionValidator(), space == "se2", comps, stats)
    si.setMotionValidator(motions)
    samplers = []

    def allocate(si_):
        s = Sampler(si_, draws, validity, stats)
        samplers.append(s)  # OMPL holds it by reference: keep it alive here
        return s

    si.setValidStateSamplerAllocator(allocate)
    set_start_goal(ss, sp, start, goal)
    prm = og.PRM(si)
    prm.setMaxNearestNeighbors(NEIGHBOURS)
    ss.setPlanner(prm)
    t0 = time.perf_counter()
    ss.setup()
    # PRM adds the start and the goal to the roadmap in its first solve: one that ends at once
    ss.solve(ob.plannerAlwaysTerminatingCondition())
    a, b = (start[0], start[1]), (goal[0], goal[1])
    comps.find(a), comps.find(b)
    t_end = t0 + time_limit
    if not comps.joined(a, b):
        prm.growRoadmapPtc(
            ob.PlannerTerminationCondition(
                lambda: comps.joined(a, b) or time.perf_counter() > t_end
            )
        )
    if not comps.joined(a, b):
        return None
    for s in samplers:
        s.enabled = False
    # the roadmap joins them: PRM's solution thread finds the path at its first look
    ss.solve(
        ob.plannerOrTerminationCondition(
            ob.exactSolnPlannerTerminationCondition(ss.getProblemDefinition()),
            ob.timedPlannerTerminationCondition(max(1.0, time_limit)),
        )
    )
    plan_time = time.perf_counter() - t0
    if not ss.haveExactSolutionPath():
        return None
    simplify_time = 0.0
    path = ss.getSolutionPath()
    if simplify:
        # vertex reduction only, in rounds until one removes nothing: OMPL's full
        # simplification took 3 s on the 230 states of a 100-gate slalom's route and 207 s
        # on 750 (quadratic), and it is random, so bounding it by time would not reproduce
        t1 = time.perf_counter()
        simplifier = ss.getPathSimplifier()
        for _ in range(_REDUCE_ROUNDS):
            if not simplifier.reduceVertices(path):
                break
        if shortcut:  # then OMPL's whole simplification (shortcuts remove needless cusps)
            simplifier.simplifyMax(path)
        simplify_time = time.perf_counter() - t1
    waypoints = path_to_array(path)
    if space == "se2":
        states = waypoints
        length = float(np.sum(np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1)))
    else:
        length = float(path.length())
        step = _step_length(world, space)
        count = int(min(5000, max(path.getStateCount(), math.ceil(length / step) + 1)))
        path.interpolate(count)
        states = path_to_array(path)
    return states, length, plan_time, simplify_time, validity.calls, waypoints
