"""The clearance of the start and the goal at load: the body where it is known, else a disc.

A round robot (a ``radius``, or neither radius nor footprint) keeps ``safety_margin + radius``
with its centre, as always. A robot with a ``footprint`` at a pose with a yaw keeps
``safety_margin`` with its footprint polygon placed at that pose; without a yaw its heading is
unknown, so the disc of its circumradius about the reference point is used, and a refusal
says that a yaw lets the footprint be used.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon, box

__all__ = ["footprint_at", "footprint_distance", "check_pose_clearance"]


def footprint_at(footprint: np.ndarray, x: float, y: float, yaw: float) -> Polygon:
    """The footprint ``(K, 2)`` [m] placed at the pose (x [m], y [m], yaw [rad])."""
    F = np.asarray(footprint, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    return Polygon(F @ R.T + np.array([x, y]))


def footprint_distance(world, x: float, y: float, yaw: float) -> float:
    """Signed distance [m] of the footprint at the pose to the obstacles and the bounds
    (negative when it overlaps an obstacle or leaves the bounds)."""
    body = footprint_at(world.robot.footprint, x, y, yaw)
    bnd = box(*world.bounds)
    d = float(shapely.distance(body, bnd.exterior))
    if not bnd.contains(body):
        return -max(d, 1e-12)
    if world.obstacles:
        region = world.obstacle_region
        if region.intersects(body):
            return -max(float(region.intersection(body).area) ** 0.5, 1e-12)
        d = min(d, float(region.distance(body)))
    return d


def check_pose_clearance(world, key: str, raw: Any, fail) -> None:
    """Refuse the pose ``key`` ("start" or "goal") of ``world`` when the robot there comes
    closer than the margin to an obstacle or the boundary.

    Parameters
    ----------
    world : World
    key : {"start", "goal"}
    raw : object
        The value as given (named in the message).
    fail : callable
        ``fail(key, value, problem) -> WorldError`` naming the file.

    Raises
    ------
    WorldError
        With the distance, the margin and (footprint without a yaw) the hint to give a yaw.
    """
    pose = getattr(world, key)
    fp = world.robot.footprint
    if fp is not None and pose.yaw is not None:
        d = footprint_distance(world, pose.x, pose.y, pose.yaw)
        if d < world.safety_margin - 1e-9:
            raise fail(
                key,
                raw,
                f"the footprint at this pose {_how_far(d)}, closer than safety_margin = "
                f"{world.safety_margin:.3f} m",
            )
        return
    r = world.clearance
    d = float(world.distance_to_obstacles(pose.xy[None])[0])
    if d < r - 1e-9:
        hint = ""
        if fp is not None:
            hint = (
                "; without a yaw the heading is unknown and the disc about the reference point "
                "is used: give [x, y, yaw] to have the footprint checked instead"
            )
        raise fail(
            key,
            raw,
            f"{_how_far(d)}, closer than safety_margin + robot size = {r:.3f} m{hint}",
        )


def _how_far(d: float) -> str:
    """``d`` [m] (a distance, 0 or below where the robot meets an obstacle) in words: how far
    from the obstacles a pose is (small values in scientific notation, not 0.000), or that it
    touches or overlaps them."""
    if d >= 0.001:
        return f"is {d:.3f} m from an obstacle or the boundary"
    if d > 0.0:
        return f"is {d:.1e} m from an obstacle or the boundary"
    return "touches or overlaps an obstacle, or leaves the bounds"
