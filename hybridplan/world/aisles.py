"""Warehouse worlds for elongated robots: aisles between shelves, shelf rows, parking bays.

:func:`aisle_world` returns a world description (a ``dict`` in the world-file format) with a
tugger- or forklift-like robot: a rectangular footprint longer than wide about the rear axle,
and aisles or bays a few decimetres wider than the body plus twice the margin, so that the
body fits where the disc circumscribing it does not. Start and goal carry a yaw and are
checked with the footprint at load. All lengths in metres, angles in radians (the robot's
steering limit in degrees, as in the world format).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import WorldError

__all__ = ["aisle_world", "AISLE_KINDS"]

#: The layouts of :func:`aisle_world`, chosen by ``seed % 3`` unless ``kind`` is given.
AISLE_KINDS = ("aisle", "shelves", "bay")
_MARGIN = 0.1


def _rect(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[round(x0, 3), round(y0, 3)], [round(x1, 3), round(y0, 3)],
            [round(x1, 3), round(y1, 3)], [round(x0, 3), round(y1, 3)]]  # fmt: skip


def _robot(rng: np.random.Generator) -> dict[str, Any]:
    length = float(rng.uniform(1.0, 1.8))
    width = float(rng.uniform(0.5, 0.8))
    rear = float(rng.uniform(0.1, 0.3))
    front = length - rear
    fp = [[-rear, -width / 2], [front, -width / 2], [front, width / 2], [-rear, width / 2]]
    return dict(
        footprint=[[round(x, 3), round(y, 3)] for x, y in fp],
        wheelbase=round(float(rng.uniform(0.55, 0.7)) * length, 3),
        max_steering_deg=round(float(rng.uniform(35.0, 45.0)), 1),
        max_speed=1.0,
    )


def _dims(robot: dict) -> tuple[float, float, float, float]:
    """Rear overhang, front reach, half-width and turning radius of the robot [m]."""
    fp = np.asarray(robot["footprint"])
    radius = robot["wheelbase"] / math.tan(math.radians(robot["max_steering_deg"]))
    return float(-fp[:, 0].min()), float(fp[:, 0].max()), float(fp[:, 1].max()), radius


def _aisle(rng, robot) -> dict[str, Any]:
    """One aisle between two shelf blocks, entered from an open area with a few boxes."""
    rear, front, half, turn = _dims(robot)
    width = 2 * (half + _MARGIN) + float(rng.uniform(0.2, 0.8))
    open_x = float(rng.uniform(4.0, 6.0)) + 2 * turn
    depth = float(rng.uniform(6.0, 10.0))
    height = float(rng.uniform(8.0, 11.0))
    y0 = float(rng.uniform(0.35, 0.65)) * height - width / 2
    X = open_x + depth + 1.0
    obstacles = [_rect(open_x, 0.0, X, y0), _rect(open_x, y0 + width, X, height)]
    for _ in range(int(rng.integers(0, 3))):
        cx, cy = rng.uniform(1.5, open_x - 1.5), rng.uniform(1.0, height - 1.0)
        if abs(cy - (y0 + width / 2)) < 2.0 or cx < 2.0 + front:
            continue
        s = float(rng.uniform(0.3, 0.7))
        obstacles.append(_rect(cx - s, cy - s, cx + s, cy + s))
    yaw_start = float(rng.choice([0.0, math.pi / 2, -math.pi / 2]))
    start = [rear + 1.0 + float(rng.uniform(0, 0.5)), float(rng.uniform(2.0, height - 2.0))]
    # the goal deep in the aisle, facing in (or out, to be reached backing in)
    yaw_goal = 0.0 if rng.random() < 0.6 else math.pi
    gx = open_x + depth - front - 0.5 if yaw_goal == 0.0 else open_x + depth - rear - 0.5
    goal = [gx, y0 + width / 2]
    return dict(bounds=[0.0, 0.0, X, height], obstacles=obstacles,
                start=[*start, yaw_start], goal=[*goal, yaw_goal])  # fmt: skip


def _shelves(rng, robot) -> dict[str, Any]:
    """Rows of shelves with aisles between them and cross aisles at both ends."""
    rear, front, half, turn = _dims(robot)
    width = 2 * (half + _MARGIN) + float(rng.uniform(0.2, 0.8))
    shelf = float(rng.uniform(0.8, 1.6))
    n_rows = int(rng.integers(3, 5))
    cross = 2 * turn + 2 * half + float(rng.uniform(1.0, 2.5))
    length = float(rng.uniform(6.0, 10.0))
    X = 2 * cross + length
    Y = n_rows * shelf + (n_rows + 1) * width
    obstacles = []
    for k in range(n_rows):
        y = width + k * (shelf + width)
        obstacles.append(_rect(cross, y, cross + length, y + shelf))
    aisle_y = [width / 2 + k * (shelf + width) for k in range(n_rows + 1)]
    i, j = rng.choice(n_rows + 1, size=2, replace=False)
    sx = cross + float(rng.uniform(0.3, 0.7)) * length
    gx = cross + float(rng.uniform(0.3, 0.7)) * length
    yaw_s = float(rng.choice([0.0, math.pi]))
    yaw_g = float(rng.choice([0.0, math.pi]))
    return dict(bounds=[0.0, 0.0, X, Y], obstacles=obstacles,
                start=[sx, aisle_y[i], yaw_s], goal=[gx, aisle_y[j], yaw_g])  # fmt: skip


def _bay(rng, robot) -> dict[str, Any]:
    """Parking bays along the bottom wall; the goal is backed into one (facing out)."""
    rear, front, half, turn = _dims(robot)
    width = 2 * (half + _MARGIN) + float(rng.uniform(0.2, 0.7))
    depth = rear + front + float(rng.uniform(0.3, 0.8))
    wall = 0.2
    n_bays = int(rng.integers(3, 6))
    lane = 2 * turn + 2 * half + float(rng.uniform(1.5, 3.0))
    x0 = float(rng.uniform(2.0, 4.0))
    X = x0 + n_bays * (width + wall) + wall + float(rng.uniform(2.0, 4.0))
    Y = depth + lane
    obstacles = []
    for k in range(n_bays + 1):
        x = x0 + k * (width + wall)
        obstacles.append(_rect(x, 0.0, x + wall, depth))
    b = int(rng.integers(0, n_bays))
    gx = x0 + wall + b * (width + wall) + width / 2
    goal = [gx, rear + _MARGIN + float(rng.uniform(0.1, 0.3)), math.pi / 2]
    side = rng.random() < 0.5
    sx = 1.0 + rear if side else X - 1.0 - rear
    start = [sx, depth + lane * float(rng.uniform(0.4, 0.6)), 0.0 if side else math.pi]
    return dict(bounds=[0.0, 0.0, X, Y], obstacles=obstacles, start=start, goal=goal)


def aisle_world(seed: int, kind: str | None = None, tries: int = 20) -> dict[str, Any]:
    """A random warehouse world for an elongated robot (see the module doc).

    Parameters
    ----------
    seed : int
        Seed of the world; the same seed gives the same world.
    kind : {"aisle", "shelves", "bay"} or None
        The layout; None: ``AISLE_KINDS[seed % 3]``.
    tries : int
        Draws of the same seed's generator until the start and goal pass the load checks.

    Returns
    -------
    dict
        A world description: bounds, obstacles, start and goal with a yaw, the robot (a
        rectangular footprint 1.0 to 1.8 m long and 0.5 to 0.8 m wide about the rear axle,
        wheelbase 55 to 70 % of the length, steering limit 35 to 45 deg), margin 0.1 m.

    Raises
    ------
    WorldError
        When ``kind`` is unknown or no draw gives valid poses.
    """
    from .model import world_from_dict

    kind = AISLE_KINDS[seed % len(AISLE_KINDS)] if kind is None else kind
    make = {"aisle": _aisle, "shelves": _shelves, "bay": _bay}.get(kind)
    if make is None:
        raise WorldError(f"aisle_world: kind {kind!r} is not one of {', '.join(AISLE_KINDS)}")
    rng = np.random.default_rng([19, seed])
    last = None
    for _ in range(tries):
        robot = _robot(rng)
        d = make(rng, robot)
        d["bounds"] = [round(float(v), 3) for v in d["bounds"]]
        d["start"] = [round(float(v), 3) for v in d["start"]]
        d["goal"] = [round(float(v), 3) for v in d["goal"]]
        d.update(name=f"{kind}-{seed}", robot=robot, safety_margin=_MARGIN)
        try:
            world_from_dict(d)
        except WorldError as e:
            last = e
            continue
        return d
    raise WorldError(f"aisle_world: no valid {kind} world for seed {seed} ({last})")
