"""A map and a robot as OMPL sees them: :class:`Environment`.

The environment holds one :class:`hybridplan.Planner` (the cells of each clearance are built
once per map) and one ``ompl.base.SpaceInformation`` whose validity checker is hybridplan's
FCL footprint check at the safety margin, with the motion resolution that keeps at least half
the margin between checked states (the same set-up as :func:`hybridplan.plan_route`).
"""

from __future__ import annotations

import atexit
import math
import weakref
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import WorldError
from ..options import Options
from ..planner import Planner
from ..routing.collision import FootprintChecker
from ..routing.ompl_route import SPACES, set_si_validity, state_space
from ..world.model import World, world_from_dict

__all__ = ["Environment"]

#: Environments alive: their OMPL objects are dropped at exit, before nanobind's leak check.
_ALIVE: weakref.WeakSet = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for env in list(_ALIVE):
        env.close()


class Environment:
    """Obstacles, bounds, robot and margin of one map, for planning in OMPL.

    Parameters
    ----------
    world : World, dict, str or pathlib.Path
        A world, a world description (``start`` and ``goal`` optional) or the path of a world
        YAML file (likewise). Without poses the environment chooses placeholder ones; they
        are never planned for.
    space : {"se2", "reedsshepp", "dubins"}
        The OMPL state space: SE(2) with straight motions, or Reeds-Shepp / Dubins curves of
        the robot's turning radius ``1 / kappa_max`` [m].
    options : Options or dict, optional
        Default options of the kept :class:`hybridplan.Planner`.
    **kw
        Fields of :class:`~hybridplan.options.Options`.

    Raises
    ------
    WorldError
        For an invalid world, or one without room for the robot.
    RoutingError
        For an unknown state space.

    Examples
    --------
    >>> from hybridplan.ompl import Environment
    >>> env = Environment("worlds/sparse.yaml", space="reedsshepp")
    >>> si = env.si                       # plan in OMPL with hybridplan's checker
    >>> env.is_valid(1.0, 1.0, 0.0)
    True
    """

    def __init__(
        self,
        world: World | dict | str | Path,
        space: str = "se2",
        options: Options | dict | None = None,
        **kw: Any,
    ):
        from ..routing.ompl_route import _normalise_name

        self._space = _normalise_name(space, SPACES, "state space")
        self._world = _as_world(world)
        self._planner = Planner(self._world, options, **kw)
        self._checker = FootprintChecker(self._world, inflate=self._world.safety_margin)
        self._si = None
        self._validity = None
        _ALIVE.add(self)

    @property
    def world(self) -> World:
        """The world (its start and goal are placeholders when none were given)."""
        return self._world

    @property
    def space(self) -> str:
        """The state space's name, one of ``se2``, ``reedsshepp``, ``dubins``."""
        return self._space

    @property
    def planner(self) -> Planner:
        """The :class:`hybridplan.Planner` of this map, kept for every query."""
        return self._planner

    @property
    def checker(self) -> FootprintChecker:
        """The FCL footprint checker at the safety margin (what the validity checker calls)."""
        return self._checker

    @property
    def turning_radius(self) -> float:
        """The robot's minimum turning radius ``1 / kappa_max`` [m]."""
        return 1.0 / self._world.robot.kappa_max

    @property
    def si(self):
        """The ``ompl.base.SpaceInformation`` (built on first use, then kept): the state
        space bounded by the world's bounds, validity by :attr:`checker`, set up."""
        if self._si is None:
            from ompl import base as ob

            sp = state_space(ob, self._space, self.turning_radius, self._world.bounds)
            si = ob.SpaceInformation(sp)
            self._validity = set_si_validity(si, ob, self._world, self._checker, self._space)
            si.setup()
            self._si = si
        return self._si

    @property
    def checks(self) -> int:
        """Number of validity checks OMPL made through :attr:`si` so far."""
        return 0 if self._validity is None else self._validity.calls

    def is_valid(self, x: float, y: float, yaw: float = 0.0) -> bool:
        """Whether the footprint at the pose (x [m], y [m], yaw [rad]) keeps the margin."""
        return bool(self._checker.is_valid(x, y, yaw))

    def state(self, x: float, y: float, yaw: float = 0.0):
        """A state of :attr:`si`'s space at the pose, yaw wrapped into [-pi, pi)."""
        st = self.si.allocState()
        st.setX(float(x))
        st.setY(float(y))
        w = math.remainder(float(yaw), 2.0 * math.pi)
        st.setYaw(-math.pi if w >= math.pi else w)
        return st

    def close(self) -> None:
        """Drop the OMPL objects (built again on next use of :attr:`si`)."""
        self._si = None
        self._validity = None


def _as_world(world: World | dict | str | Path) -> World:
    """A world from a world, a description or a YAML path (:func:`hybridplan.planner.as_world`,
    its checks and messages); placeholder poses when a description has none."""
    from ..planner import as_world

    if isinstance(world, (str, Path)):
        data, source = _read_description(Path(world)), str(world)
    elif isinstance(world, dict):
        data, source = world, "<dict>"
    else:
        data = None
    if data is None or ("start" in data and "goal" in data):
        return as_world(world)
    return world_from_dict({**data, **_placeholder_poses(data, source)}, source)


def _read_description(path: Path) -> dict | None:
    """The mapping of a readable YAML world file, else None (then :func:`load_world` says why)."""
    from ..world.yamlsafe import load_strict

    try:
        data = load_strict(path.read_text(encoding="utf-8"))
    except Exception:  # noqa: BLE001 (load_world reports the problem precisely)
        return None
    return data if isinstance(data, dict) else None


def _placeholder_poses(data: dict, source: str) -> dict:
    """Two free positions of the described map (for a world built without poses): a point
    inside the largest free region and that region's vertex farthest from it, both at least
    ``safety_margin + circumradius + 0.05`` [m] from obstacles and bounds."""
    import shapely
    from shapely.geometry import Polygon, box

    from ..world.model import _Ctx, _robot

    desc = dict(data)
    if "map" in desc:
        from ..world.mapworld import map_bounds_and_obstacles

        _, desc = map_bounds_and_obstacles(desc, source)
    if "bounds" not in desc:
        raise WorldError(f"{source}: key 'bounds' is missing (required: bounds)")
    robot = _robot(_Ctx(source), desc.get("robot"))
    need = float(desc.get("safety_margin", 0.2)) + robot.circumradius
    r = need + 0.05
    polys = [Polygon(np.asarray(p, dtype=float)) for p in desc.get("obstacles") or []]
    free = box(*desc["bounds"]).buffer(-r)
    if polys and not free.is_empty:
        free = free.difference(shapely.union_all(polys).buffer(r))
    parts = [g for g in getattr(free, "geoms", [free]) if not g.is_empty]
    if not parts:
        raise WorldError(
            f"{source}: the map has no free place for the robot (clearance {need:.3f} m)"
        )
    part = max(parts, key=lambda g: g.area)
    a = np.asarray(part.representative_point().coords[0])
    corners = np.asarray(part.exterior.coords)
    b = corners[int(np.argmax(np.hypot(*(corners - a).T)))]
    return {"start": [float(a[0]), float(a[1])], "goal": [float(b[0]), float(b[1])]}
