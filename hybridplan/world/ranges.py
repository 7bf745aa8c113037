"""Plausible ranges of every number of a world (and of the solve options), checked at load.

One table, :data:`RANGES`, maps a key (as it is spelled in a world file, or ``options.<name>``
for an option of :func:`hybridplan.solve`) to a :class:`Range`. A value outside its range is
refused with a :class:`~hybridplan.errors.WorldError` naming the key, the value and the range.
Ranges marked ``judgement`` are not physical limits but what a real robot in a real world can
have (a 1 km wheelbase is not a robot); they keep the solvers away from numbers that make them
hang or return noise. To add a key, add one entry to the table.

:func:`check_conflicts` then compares values that only make sense together: a robot whose
turning circle does not fit in the world, or a margin that leaves no free space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import HybridPlanError, WorldError

__all__ = ["Range", "RANGES", "MAX_YAW", "check_range", "check_conflicts", "ranges_table"]

#: Largest accepted magnitude of a start or goal heading [rad]; a larger one is most likely
#: given in degrees.
MAX_YAW = 2.0 * math.pi


@dataclass(frozen=True)
class Range:
    """A closed or half-open interval of plausible values of one key.

    Attributes
    ----------
    low, high : float
        Bounds, in the key's unit.
    unit : str
        Unit of the key, as written in the world file ("m", "deg", "m/s", "" for none).
    low_open, high_open : bool
        Exclude the bound itself (e.g. a wheelbase must be > 0).
    judgement : bool
        True when the range is a judgement of what is plausible, False for a hard limit
        (e.g. a steering angle below 90 degrees, a non-negative margin).
    """

    low: float
    high: float
    unit: str = ""
    low_open: bool = False
    high_open: bool = False
    judgement: bool = True

    def contains(self, x: float) -> bool:
        """Whether ``x`` lies in the range."""
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    def describe(self) -> str:
        """The range as text, e.g. ``(0, 20] m``."""
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open else "]"
        unit = f" {self.unit}" if self.unit else ""
        return f"{lo}{_fmt(self.low)}, {_fmt(self.high)}{hi}{unit}"


def _fmt(x: float) -> str:
    """A number as the user would write it: ``25``, ``0.01``, ``1e+308``."""
    return f"{x:.12g}"


#: Coordinates [m] of bounds, obstacle vertices, start and goal: at most 100 km from the origin.
_COORD = Range(-1e5, 1e5, "m")
#: Start and goal headings: one turn either way, wrapped to [-pi, pi] at load.
_YAW = Range(-MAX_YAW, MAX_YAW, "rad", judgement=False)
_YAW_DEG = Range(-360.0, 360.0, "deg", judgement=False)

#: The table of ranges. Keys are spelled as in a world file (``robot.wheelbase``); ``*`` stands
#: for any index. Options of :func:`hybridplan.solve` are under ``options.``.
RANGES: dict[str, Range] = {
    # geometry of the world
    "bounds[*]": _COORD,
    "world_size": Range(0.01, 1e4, "m"),  # width and height of the bounds
    "obstacles[*][*][*]": _COORD,
    "start[*]": _COORD,
    "goal[*]": _COORD,
    "start[2]": _YAW,  # [x, y, yaw]
    "goal[2]": _YAW,
    "start.x": _COORD,  # {x: .., y: .., yaw: ..} or {x: .., y: .., yaw_deg: ..}
    "start.y": _COORD,
    "start.yaw": _YAW,
    "start.yaw_deg": _YAW_DEG,
    "goal.x": _COORD,
    "goal.y": _COORD,
    "goal.yaw": _YAW,
    "goal.yaw_deg": _YAW_DEG,
    "safety_margin": Range(0.0, 100.0, "m"),
    # the robot
    "robot.radius": Range(0.0, 50.0, "m"),
    "robot.footprint[*][*]": Range(-50.0, 50.0, "m"),
    "robot.wheelbase": Range(0.01, 20.0, "m"),
    "robot.max_speed": Range(0.0, 100.0, "m/s", low_open=True),
    "robot.max_steering_deg": Range(0.0, 90.0, "deg", True, True, judgement=False),
    "robot.max_accel": Range(0.0, 100.0, "m/s^2", low_open=True),
    "robot.max_lat_accel": Range(0.0, 100.0, "m/s^2", low_open=True),
    "robot.max_steering_rate_deg": Range(0.0, 3600.0, "deg/s", low_open=True),
    "robot.max_reverse_speed": Range(0.0, 100.0, "m/s", low_open=True),
    # the smoother
    "smoother.lambda": Range(0.0, 1e4),
    "smoother.smoothness": Range(0.0, 1e4),
    # options of hybridplan.solve (checked by the options, not by the world)
    "options.time_limit": Range(0.0, 3600.0, "s", low_open=True),
    "options.seed": Range(0, 2**31 - 2, judgement=False),
    "options.lookahead_distance": Range(0.0, 100.0, "m", low_open=True),
    "options.lambda": Range(0.0, 1e4),
    "options.deadline": Range(0.0, 3600.0, "s", low_open=True),
}


def _table_key(key: str) -> str:
    """``obstacles[3][1][0]`` -> ``obstacles[*][*][*]``; other keys unchanged."""
    out, depth = [], 0
    for part in key.split("["):
        if depth and part.endswith("]"):
            out.append("*]")
        else:
            out.append(part)
        depth += 1
    return "[".join(out)


def check_range(
    source: str,
    key: str,
    x: float,
    *,
    table_key: str | None = None,
    error: type[HybridPlanError] = WorldError,
) -> float:
    """Refuse ``x`` when it lies outside the plausible range of ``key``.

    Parameters
    ----------
    source : str
        File (or "<dict>") named in the error message.
    key : str
        The key as the user wrote it (``robot.wheelbase``, ``obstacles[2][0][1]``).
    x : float
        The value, finite, in the key's unit.
    table_key : str, optional
        Entry of :data:`RANGES` to use (default: ``key`` itself, else ``key`` with its indices
        replaced by ``*``).
    error : type, optional
        The exception raised (default :class:`~hybridplan.errors.WorldError`; the options of a
        solve may raise their own).

    Returns
    -------
    float
        ``x`` itself.

    Raises
    ------
    WorldError
        When ``x`` is outside the range (or ``error``); the message names the key, the value
        and the range.
    """
    rng = RANGES.get(table_key or key) or RANGES.get(_table_key(key))
    if rng is None or rng.contains(x):
        return x
    kind = "plausible range" if rng.judgement else "range"
    hint = " (an angle in radians: was it given in degrees?)" if rng.unit == "rad" else ""
    raise error(f"{source}: key '{key}': {_fmt(x)} is outside the {kind} {rng.describe()}{hint}")


def check_conflicts(
    source: str,
    bounds: tuple[float, float, float, float],
    clearance: float,
    turning_radius: float,
) -> None:
    """Refuse values that are plausible one by one but cannot work together.

    Parameters
    ----------
    source : str
        File (or "<dict>") named in the error message.
    bounds : tuple of float
        ``(xmin, ymin, xmax, ymax)`` [m].
    clearance : float
        ``safety_margin`` + robot circumradius [m] that every path point keeps.
    turning_radius : float
        The robot's smallest turning radius ``wheelbase / tan(max_steering)`` [m].

    Raises
    ------
    WorldError
        When the margin leaves no free space inside the bounds, or the turning radius is
        larger than the world's diagonal (the robot could not turn anywhere in it).
    """
    w, h = bounds[2] - bounds[0], bounds[3] - bounds[1]
    if 2.0 * clearance >= min(w, h):
        raise WorldError(
            f"{source}: keys 'safety_margin' and 'robot': the path must keep "
            f"safety_margin + robot size = {clearance:g} m from the boundary, which leaves no "
            f"free space in a {w:g} m x {h:g} m world (width and height must exceed "
            f"{2 * clearance:g} m)"
        )
    diag = math.hypot(w, h)
    if turning_radius > diag:
        raise WorldError(
            f"{source}: keys 'robot.wheelbase' and 'robot.max_steering_deg': the robot's "
            f"smallest turning radius is {turning_radius:.4g} m (wheelbase / tan(max steering)), "
            f"larger than the world's diagonal of {diag:.4g} m: it cannot turn within the world"
        )


def ranges_table() -> str:
    """The table of ranges as Markdown rows (for the README)."""
    rows = ["| key | range | kind |", "|---|---|---|"]
    for k, r in RANGES.items():
        rows.append(f"| `{k}` | {r.describe()} | {'judgement' if r.judgement else 'limit'} |")
    return "\n".join(rows)
