"""Post-smoothing of an OMPL plan that respects it: :func:`smooth_path`, :func:`smooth_solution`.

The plan's own states give the end poses (with their yaws) and its cells; when those cells
admit no drivable path (a pose the route leaves against its heading, a hairpin the curvature
limit cannot follow there), the same poses are planned for by the map's
:class:`hybridplan.Planner` (whose gear route handles them), and the result says so in its
``warnings``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..options import Options
from ..result import Result
from ..routing.ompl_route import path_to_array, sampled_states
from .environment import Environment

__all__ = ["smooth_path", "smooth_solution", "plan_states", "solution_path"]


def plan_states(environment: Environment, path: Any) -> np.ndarray:
    """The states of a plan as ``(N, 2)`` or ``(N, 3)`` poses [m, m, rad]: an OMPL path of
    the environment's space (Reeds-Shepp and Dubins curves sampled so that the polyline
    follows them; the caller's path is not changed), or waypoints as they are."""
    if hasattr(path, "getStates") and environment.space != "se2":
        from ompl import geometric as og

        return sampled_states(og.PathGeometric(path), environment.world, environment.space)
    return path_to_array(path)


def smooth_path(
    environment: Environment,
    path: Any,
    start: Any = None,
    goal: Any = None,
    options: Options | dict | None = None,
    **kw: Any,
) -> Result:
    """Smooth a plan into a drivable path between its own end poses.

    Parameters
    ----------
    environment : Environment
        The map; its :class:`hybridplan.Planner` keeps the cells between calls.
    path : ompl.geometric.PathGeometric or array-like
        The plan: an OMPL path of the environment's space, or ``(N, 2)`` / ``(N, 3)``
        waypoints [m, m, rad].
    start, goal : Pose or sequence of float, optional
        The curve's end poses; default: the plan's first and last states, with their yaws
        when the plan has them.
    options : Options or dict, optional
        Options of this query (default: the environment's).
    **kw
        Fields of :class:`~hybridplan.options.Options`.

    Returns
    -------
    Result
        ``ok`` with the path smoothed in the plan's cells; else, when those admit no
        drivable path, the plan of :meth:`hybridplan.Planner.plan` between the same poses
        (its ``warnings`` say why); when neither gives one, the smoothing's result with both
        reasons in its ``message``.

    Raises
    ------
    WorldError
        When an end pose is outside the map or too close to an obstacle.
    RoutingError
        For a malformed plan.
    """
    states = plan_states(environment, path)
    start = _end(states[0]) if start is None else start
    goal = _end(states[-1]) if goal is None else goal
    planner = environment.planner
    res = planner.smooth(states, start, goal, options, **kw)
    if res.ok:
        return res
    why = f"{res.status}: {res.message}"
    again = planner.plan(start, goal, options, **kw)
    if again.ok:
        note = (
            f"plan fallback: the plan's own cells admit no drivable path ({why}); the path "
            "was planned between the plan's start and goal poses instead"
        )
        return replace(again, warnings=[*again.warnings, note])
    msg = (
        f"{res.message}; planning between the same poses gave no drivable path either "
        f"({again.status}: {again.message})"
    )
    return replace(res, message=msg, warnings=[*res.warnings, f"plan fallback: {again.status}"])


def _end(state: np.ndarray) -> list[float]:
    """An end pose of the plan: ``[x, y, yaw]`` or ``[x, y]``."""
    return [float(v) for v in state]


def solution_path(environment: Environment, result: Result, si=None, spacing: float = 0.05):
    """``result``'s curve as a ``PathGeometric`` of ``si`` (default: the environment's),
    states ``spacing`` [m] apart with the path's headings (turned by pi in reverse gear)."""
    from ..interop.ompl_path import to_ompl

    return to_ompl(result, environment.si if si is None else si, spacing=spacing)


def smooth_solution(
    ss,
    environment: Environment,
    spacing: float = 0.05,
    options: Options | dict | None = None,
    **kw: Any,
) -> Result:
    """Replace the solution path of a solved ``og.SimpleSetup`` by the smoothed one.

    As ``ss.simplifySolution()`` does with OMPL's simplifier: afterwards
    ``ss.getSolutionPath()`` is the drivable path, sampled every ``spacing`` [m] with its
    headings. The solution is left as it was when no drivable path results.

    Parameters
    ----------
    ss : ompl.geometric.SimpleSetup
        Solved, in the environment's state space.
    environment : Environment
    spacing : float
        Distance [m] between the new path's states.
    options : Options or dict, optional
    **kw
        Fields of :class:`~hybridplan.options.Options`.

    Returns
    -------
    Result
        As :func:`smooth_path` (start and goal with yaws from the solution path).

    Raises
    ------
    RoutingError
        When ``ss`` has no solution path.

    Examples
    --------
    >>> from ompl import geometric as og
    >>> from hybridplan.ompl import Environment, smooth_solution
    >>> env = Environment("worlds/sparse.yaml", track=False)
    >>> ss = og.SimpleSetup(env.si)
    >>> ss.setStartAndGoalStates(env.state(0.8, 0.8, 0.55), env.state(11.2, 7.2, 0.55))
    >>> ss.setPlanner(og.RRTConnect(env.si))
    >>> if ss.solve(1.0):
    ...     res = smooth_solution(ss, env)     # the solution path is now the smooth one
    """
    from ..errors import RoutingError

    if not ss.haveSolutionPath():
        raise RoutingError("the SimpleSetup has no solution path to smooth (call solve first)")
    exact = ss.haveExactSolutionPath()
    res = smooth_path(environment, ss.getSolutionPath(), options=options, **kw)
    if res.ok:
        path = solution_path(environment, res, ss.getSpaceInformation(), spacing)
        pdef = ss.getProblemDefinition()
        pdef.clearSolutionPaths()
        pdef.addSolutionPath(path, not exact, -1.0, "hybridplan")
    return res
