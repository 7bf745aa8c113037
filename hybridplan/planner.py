"""Set up once per map, asked many times: :class:`Planner`.

As OMPL's ``SimpleSetup`` or a Nav2 planner plugin, a :class:`Planner` is configured once with
the map and the robot (a :class:`~hybridplan.world.model.World`, whose start and goal are only
defaults) and then asked for plans between any poses. What does not depend on the poses is
computed once and kept: the obstacle union and its index, the eroded free space, the convex
cells of every clearance asked for, and the FCL collision objects. Every kept value is exact:
a query gives the same :class:`~hybridplan.result.Result` as a fresh
:func:`hybridplan.solve` of the same world with those poses (timings aside).

:func:`hybridplan.solve` and :func:`hybridplan.smooth` are one-query conveniences on top of
this object.
"""

from __future__ import annotations

from collections.abc import Mapping
from os import PathLike
from typing import Any

from .errors import WorldError
from .options import Options
from .result import Result
from .world.model import Pose, World, load_world, parse_pose, validate_poses, world_from_dict

__all__ = ["Planner"]


class Planner:
    """A planner for one map and one robot, queried for many start and goal poses.

    Parameters
    ----------
    world : World, mapping or path
        The map, the robot, the margin and the smoother's weights: a
        :class:`~hybridplan.world.model.World`, a world description (the mapping a world file
        holds) or the path of a world file. Its start and goal are the defaults of
        :meth:`plan`.
    options : Options or dict, optional
        Default options of every query (:class:`~hybridplan.options.Options`).
    **kw
        Fields of :class:`~hybridplan.options.Options`, applied on top of ``options``.

    Raises
    ------
    OptionsError
        For an unknown or invalid option.
    WorldError
        For an invalid world description or file, or a ``world`` of another type.

    Examples
    --------
    >>> import hybridplan as hp
    >>> planner = hp.Planner(hp.load_world("worlds/sparse.yaml"), track=False)
    >>> first = planner.plan()                      # the world's own poses
    >>> again = planner.plan((1.0, 7.0, 0.0), (11.0, 0.8))  # another query, same cells
    """

    def __init__(
        self,
        world: World | Mapping | str | PathLike,
        options: Options | dict | None = None,
        **kw: Any,
    ):
        self._world = as_world(world)
        self._options = Options.build(options, **kw)

    @property
    def world(self) -> World:
        """The world the planner was built with."""
        return self._world

    @property
    def options(self) -> Options:
        """The default options of every query."""
        return self._options

    def query_world(self, start: Any = None, goal: Any = None) -> World:
        """The world of one query: this map with ``start`` and ``goal`` (validated).

        Parameters
        ----------
        start, goal : Pose, sequence of float or mapping, optional
            ``[x, y]`` (free heading), ``[x, y, yaw]`` [m, m, rad] or a mapping as in a world
            file (``{x, y, yaw}``, ``{x, y, yaw_deg}``, ``yaw: free``); None keeps the world's.

        Returns
        -------
        World
            Shares every pose-independent value with :attr:`world`.

        Raises
        ------
        WorldError
            When a pose is malformed, outside the bounds, inside an obstacle or closer than
            the required clearance (the message names the pose, its value and the distance).
        """
        base = self._world
        if start is None and goal is None:
            return base
        s = base.start if start is None else parse_pose("start", start, "query")
        g = base.goal if goal is None else parse_pose("goal", goal, "query")
        if base.grid is None:
            world = base.with_poses(s, g)
        else:  # the polygons a fresh load with these poses would have
            from .world.mapworld import map_world_for_poses

            world = map_world_for_poses(base, s, g)
        raw = {"start": s.to_list() if start is None else start}
        raw["goal"] = g.to_list() if goal is None else goal
        validate_poses(world, raw, "query")
        return world

    def _options_for(self, options: Options | dict | None, kw: dict) -> Options:
        """The options of one query: ``options`` (default: the planner's) with ``kw``."""
        return Options.build(self._options if options is None else options, **kw)

    def plan(
        self,
        start: Pose | Any = None,
        goal: Pose | Any = None,
        options: Options | dict | None = None,
        **kw: Any,
    ) -> Result:
        """Plan a smooth, safe, drivable path from ``start`` to ``goal``.

        Parameters
        ----------
        start, goal : Pose or sequence of float, optional
            ``[x, y]`` or ``[x, y, yaw]`` [m, m, rad]; None: the world's.
        options : Options or dict, optional
            The options of this query (default: the planner's).
        **kw
            Fields of :class:`~hybridplan.options.Options` on top of the planner's options.

        Returns
        -------
        Result
            As :func:`hybridplan.solve`.

        Raises
        ------
        WorldError
            For an invalid pose (see :meth:`query_world`).
        OptionsError
            For an unknown or invalid option.
        """
        from .pipeline.solve import run_solve

        return run_solve(self.query_world(start, goal), self._options_for(options, kw))

    def smooth(
        self,
        path: Any,
        start: Pose | Any = None,
        goal: Pose | Any = None,
        options: Options | dict | None = None,
        **kw: Any,
    ) -> Result:
        """Post-smooth a route of the caller's own (an OMPL ``PathGeometric`` or waypoints)
        inside this map's safe cells.

        Parameters
        ----------
        path : ompl.geometric.PathGeometric or array-like
            SE(2) or 2-D path, or ``(N, 2)`` / ``(N, 3)`` waypoints [m, rad].
        start, goal : Pose or sequence of float, optional
            The curve's end poses; None: the world's.
        options : Options or dict, optional
        **kw
            Fields of :class:`~hybridplan.options.Options`.

        Returns
        -------
        Result
            As :func:`hybridplan.smooth`.
        """
        from .pipeline.solve import run_smooth

        world = self.query_world(start, goal)
        return run_smooth(path, world, self._options_for(options, kw))


def as_world(world: World | Mapping | str | PathLike) -> World:
    """``world`` as a :class:`~hybridplan.world.model.World`: itself, built from a world
    description (:func:`~hybridplan.world.model.world_from_dict`) or loaded from a world file
    (:func:`~hybridplan.world.model.load_world`).

    Raises
    ------
    WorldError
        For an invalid description or file, or a value of another type.
    """
    if isinstance(world, World):
        return world
    if isinstance(world, Mapping):
        return world_from_dict(dict(world))
    if isinstance(world, (str, PathLike)):
        return load_world(world)
    raise WorldError(
        f"world: expected a World, a world description (mapping) or a world file path, "
        f"got {type(world).__name__}"
    )
