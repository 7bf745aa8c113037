"""hybridplan as an OMPL planner: :class:`HybridPlanner`, an ``ompl.base.Planner``.

An inner OMPL geometric planner finds a route within the termination condition; the route is
smoothed into the drivable path (:func:`~hybridplan.ompl.smoothing.smooth_path`, with its
fallback to planning between the same poses) and added to the problem definition as the
exact solution: a densely sampled ``PathGeometric`` whose headings are the path's (turned by
pi in reverse gear, so a cusp shows as the heading against the motion).
"""

from __future__ import annotations

import time
from typing import Any

from ompl import base as ob
from ompl import geometric as og

from ..errors import HybridPlanError, RoutingError
from ..options import Options
from ..result import Result
from .environment import Environment
from .smoothing import smooth_path, solution_path

__all__ = ["HybridPlanner", "inner_planner", "STATUS"]

#: The OMPL status of a hybridplan result that is not ``ok``.
STATUS = {
    "infeasible": ob.PlannerStatus.INFEASIBLE,
    "timeout": ob.PlannerStatus.TIMEOUT,
    "no_route": ob.PlannerStatus.ABORT,
    "error": ob.PlannerStatus.ABORT,
}


def _geometric_planners() -> dict[str, str]:
    """The names of OMPL's geometric planners, lower case to the class name."""
    return {
        n.lower(): n
        for n in dir(og)
        if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)
    }


def inner_planner(si, inner: Any):
    """An OMPL planner of ``si``: ``inner`` by class name (case-insensitive, e.g.
    ``"RRTConnect"``, ``"BITstar"``), a planner instance (used as it is), or a callable
    ``inner(si) -> planner``.

    Raises
    ------
    RoutingError
        For an unknown name (the message lists the valid ones) or a wrong type.
    """
    if isinstance(inner, ob.Planner):
        return inner
    if isinstance(inner, str):
        names = _geometric_planners()
        cls = names.get(inner.strip().lower())
        if cls is None:
            valid = ", ".join(sorted(names.values()))
            raise RoutingError(f"unknown OMPL geometric planner {inner!r}; valid: {valid}")
        return getattr(og, cls)(si)
    if callable(inner):
        made = inner(si)
        if isinstance(made, ob.Planner):
            return made
        raise RoutingError(
            f"the inner planner allocator returned {type(made).__name__}, not a planner"
        )
    raise RoutingError(
        "inner must be an OMPL planner's name, a planner or an allocator, "
        f"not {type(inner).__name__}"
    )


class HybridPlanner(ob.Planner):
    """An OMPL planner whose solution is hybridplan's smooth, verified, drivable path.

    Parameters
    ----------
    si : ompl.base.SpaceInformation
        Usually ``environment.si`` (SE(2), Reeds-Shepp or Dubins).
    environment : Environment
        The map; its :class:`hybridplan.Planner` keeps the cells for every solve.
    inner : str, ompl.base.Planner or callable
        The route planner (see :func:`inner_planner`); default RRTConnect.
    name : str
        The planner's name in OMPL's output.

    Notes
    -----
    Set its parameters as those of OMPL's planners: ``setInner``, ``setLambda``,
    ``setMethod``, ``setTrack``, ``setSimplify``, ``setSpacing``, ``setDeadline``,
    ``setOption`` (any field of :class:`~hybridplan.options.Options`) and their getters
    (``params()`` is not bound in OMPL's Python bindings). The inner planner and OMPL's
    simplifier receive the termination condition; the smoothing that follows is bounded by
    the ``deadline`` option [s]. After ``solve``, :attr:`result` is the full
    :class:`~hybridplan.result.Result` (None when no route was found), :attr:`route` the
    inner planner's route and :attr:`timings` the seconds of each part.
    """

    def __init__(
        self, si, environment: Environment, inner: Any = "RRTConnect", name: str = "HybridPlanner"
    ):
        super().__init__(si, name)
        if not isinstance(environment, Environment):
            raise HybridPlanError(
                f"environment must be an Environment, not {type(environment).__name__}"
            )
        self._env = environment
        self._inner_spec = inner
        inner_planner(si, inner) if isinstance(inner, str) else None  # an unknown name fails now
        self._overrides: dict[str, Any] = {}
        self._spacing = 0.05
        self._simplify = True
        self._clear_state()

    def _clear_state(self) -> None:
        self.result: Result | None = None
        self.route = None
        self.error: Exception | None = None
        self.timings: dict[str, float] = {}
        self._inner = None
        self._inner_pdef = None

    # ------------------------------------------------------------------ parameters

    def setInner(self, inner: Any) -> None:  # noqa: N802 (OMPL's naming)
        """The route planner: a name, a planner or an allocator (:func:`inner_planner`)."""
        if isinstance(inner, str):
            inner_planner(self.getSpaceInformation(), inner)
        self._inner_spec = inner
        self._inner = None

    def getInner(self) -> Any:  # noqa: N802
        return self._inner_spec

    def setOption(self, name: str, value: Any) -> None:  # noqa: N802
        """Any field of :class:`~hybridplan.options.Options` (validated now)."""
        over = {**self._overrides, name: value}
        Options.build(self._env.planner.options, **over)
        self._overrides = over

    def getOption(self, name: str) -> Any:  # noqa: N802
        return getattr(self.options(), "lam" if name == "lambda" else name)

    def options(self) -> Options:
        """The options of the next solve."""
        return Options.build(self._env.planner.options, **self._overrides)

    def setLambda(self, lam: float) -> None:  # noqa: N802
        """Weight lambda of the PWB objective (None: the world's)."""
        self.setOption("lam", lam)

    def getLambda(self) -> float | None:  # noqa: N802
        return self.getOption("lam")

    def setMethod(self, method: str) -> None:  # noqa: N802
        """``pwb`` (curvature-bounded Bezier) or ``pwl`` and the NL variants."""
        self.setOption("method", method)

    def getMethod(self) -> str:  # noqa: N802
        return self.getOption("method")

    def setTrack(self, track: bool) -> None:  # noqa: N802
        """Whether to time the path and drive it with pure pursuit (``metrics`` of tracking)."""
        self.setOption("track", track)

    def getTrack(self) -> bool:  # noqa: N802
        return self.getOption("track")

    def setDeadline(self, seconds: float) -> None:  # noqa: N802
        """Time limit [s] of hybridplan's own stages after the inner planner."""
        self.setOption("deadline", seconds)

    def getDeadline(self) -> float:  # noqa: N802
        return self.getOption("deadline")

    def setSpacing(self, spacing: float) -> None:  # noqa: N802
        """Distance [m] between the solution path's states."""
        if not (isinstance(spacing, (int, float)) and 0 < spacing < float("inf")):
            raise HybridPlanError(f"spacing must be a finite number > 0 [m] (got {spacing!r})")
        self._spacing = float(spacing)

    def getSpacing(self) -> float:  # noqa: N802
        return self._spacing

    def setSimplify(self, simplify: bool) -> None:  # noqa: N802
        """Whether OMPL's path simplifier shortens the inner route (within the termination
        condition) before it is smoothed."""
        self._simplify = bool(simplify)

    def getSimplify(self) -> bool:  # noqa: N802
        return self._simplify

    # ------------------------------------------------------------------ OMPL's interface

    def clear(self) -> None:
        super().clear()
        if self._inner is not None:
            self._inner.clear()
        self._clear_state()

    def solve(self, ptc) -> ob.PlannerStatus:
        try:
            return self._solve(ptc)
        except Exception as e:  # noqa: BLE001 (an exception must not cross into OMPL)
            self.error = e
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def _solve(self, ptc) -> ob.PlannerStatus:
        self.result, self.route, self.error, self.timings = None, None, None, {}
        pdef = self.getProblemDefinition()
        si = self.getSpaceInformation()
        start = ob.PlannerInputStates(self).nextStart()
        goal = pdef.getGoal()
        if start is None or not hasattr(goal, "getState"):
            self.error = RoutingError("HybridPlanner needs one start state and a goal state")
            return ob.PlannerStatus(
                ob.PlannerStatus.INVALID_START
                if start is None
                else ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE
            )
        inner_pdef = ob.ProblemDefinition(si)
        inner_pdef.setStartAndGoalStates(start, goal.getState(), goal.getThreshold())
        if pdef.hasOptimizationObjective():
            inner_pdef.setOptimizationObjective(pdef.getOptimizationObjective())
        fresh = self._inner is None
        if fresh:
            self._inner = inner_planner(si, self._inner_spec)
        else:
            self._inner.clear()
        self._inner.setProblemDefinition(inner_pdef)
        if fresh:  # OMPL warns when a planner is set up twice
            self._inner.setup()
        self._inner_pdef = inner_pdef  # the inner planner refers to it
        t0 = time.perf_counter()
        status = self._inner.solve(ptc)
        self.timings["inner"] = time.perf_counter() - t0
        if not inner_pdef.hasSolution():
            return status
        route = inner_pdef.getSolutionPath()
        if not inner_pdef.hasExactSolution():
            pdef.addSolutionPath(route, True, inner_pdef.getSolutionDifference(), self.getName())
            return ob.PlannerStatus(True, True)
        self.route = og.PathGeometric(route)
        if self._simplify:
            t0 = time.perf_counter()
            og.PathSimplifier(si).simplify(self.route, ptc)
            self.timings["simplify"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = smooth_path(self._env, self.route, options=self.options())
        self.timings["smooth"] = time.perf_counter() - t0
        self.result = res
        if not res.ok:
            return ob.PlannerStatus(STATUS.get(res.status, ob.PlannerStatus.ABORT))
        path = solution_path(self._env, res, si, self._spacing)
        pdef.addSolutionPath(path, False, -1.0, self.getName())
        return ob.PlannerStatus(True, False)
