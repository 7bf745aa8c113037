"""Gear segments of a path: the maximal runs driven in one direction, as curves of their own.

A :class:`~hybridplan.curves.BezierCurve` or :class:`~hybridplan.curves.Polyline` carries one
direction (+1 forward, -1 reverse) per segment or edge. Timing and driving handle each run on
its own: the robot stops at every cusp (a change of direction) and switches gear. The robot's
heading is the path tangent times the direction, i.e. the tangent turned by pi in reverse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .curves import BezierCurve, Polyline, gear_runs

__all__ = ["GearPiece", "split_gears", "body_yaw"]


@dataclass(frozen=True, eq=False)
class GearPiece:
    """One gear segment of a path.

    Attributes
    ----------
    curve : BezierCurve or Polyline
        The run's segments (or edges) as a curve of their own, all directions +1: it is
        parametrised in the direction of travel of the original curve (tangent along it).
    first : int
        Index of its first segment in the original curve: original parameter = ``first + s``.
    direction : int
        +1 forward, -1 reverse.
    """

    curve: BezierCurve | Polyline
    first: int
    direction: int

    @property
    def reverse(self) -> bool:
        """True when the run is driven backwards."""
        return self.direction < 0


def split_gears(curve: BezierCurve | Polyline) -> list[GearPiece]:
    """The gear segments of ``curve`` in order (one piece when it never changes direction).

    A forward-only curve gives one piece holding ``curve`` itself.
    """
    runs = gear_runs(curve.directions)
    if len(runs) == 1 and runs[0][2] > 0:
        return [GearPiece(curve, 0, 1)]
    out = []
    for a, b, d in runs:
        if isinstance(curve, BezierCurve):
            sub: BezierCurve | Polyline = BezierCurve(curve.control_points[a:b])
        else:
            sub = Polyline(curve.points[a : b + 1])
        out.append(GearPiece(sub, a, d))
    return out


def body_yaw(tangent_yaw: float, direction: int) -> float:
    """Heading [rad] of the robot body on a segment of ``direction`` whose path tangent (in the
    direction of the curve's parameter) has angle ``tangent_yaw`` [rad]."""
    return tangent_yaw if direction > 0 else tangent_yaw + math.pi
