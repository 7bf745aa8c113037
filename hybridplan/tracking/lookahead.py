"""The adaptive look-ahead of the default tracker: speed regulated by the path's curvature and
by the distance left to the next stop, look-ahead distance scaled by the speed.

The idea is that of Regulated Pure Pursuit (Macenski et al., "Regulated Pure Pursuit for Robot
Path Tracking", Autonomous Robots 2023): pure pursuit cuts a turn by roughly
``l_d^2 kappa / 2``, so a look-ahead ``l_d`` that is long enough to be smooth on straight
pieces is too long in tight turns. Here the curvature is that of the *planned* path ahead of
the robot (known in advance, so the robot slows down before a turn, not in it):

* ``v = v_max * clip(R / regulation_radius, min_speed_fraction, 1)`` where ``R`` is the
  smallest radius of curvature of the path within the next ``max_distance`` metres;
* near the end of a gear segment (a cusp or the goal), ``v`` is also held below
  ``v_max * max(d_left / approach_distance, approach_min_fraction)``;
* the look-ahead distance is ``clip(|v| * lookahead_time, min_distance, max_distance)``;
  where the distance left to the stop is shorter, the look-ahead shrinks to it, down to
  ``stop_min_distance``, and the target lies on the path's continuation beyond the stop
  (:meth:`AdaptiveLookahead.stop_lookahead`), so the robot arrives on the path with the
  path's heading.

The lengths default to multiples of the robot's minimum turning radius ``rho = 1 / kappa_max``
(0.5 m for the paper's robot), so the behaviour scales with the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import TrackingError
from ..world.model import Robot

__all__ = ["AdaptiveLookahead", "ScaledLookahead", "TIGHT", "reference_curvature"]


@dataclass(frozen=True)
class AdaptiveLookahead:
    """Parameters of the adaptive look-ahead; lengths in turning radii ``rho = 1/kappa_max``.

    Attributes
    ----------
    lookahead_time : float
        Look-ahead distance per unit speed [s] (distance = ``|v| * lookahead_time``).
    min_distance, max_distance : float
        Bounds of the look-ahead distance [turning radii]; default 0.8 and 3 (0.4 m and
        1.5 m, the paper's 15 samples, for the paper's robot).
    regulation_radius : float
        Radius of curvature [turning radii] below which the speed is reduced in proportion.
    min_speed_fraction : float
        Lowest regulated speed, as a fraction of the gear's speed limit.
    approach_distance : float
        Distance [turning radii] before a cusp or the goal over which the speed is reduced.
    approach_min_fraction : float
        Lowest approach speed, as a fraction of the gear's speed limit.
    stop_min_distance : float
        Shortest look-ahead distance [turning radii] near a stop (default 0.3: 0.15 m for the
        paper's robot), at most ``min_distance``.
    """

    lookahead_time: float = 0.8
    min_distance: float = 0.8
    max_distance: float = 3.0
    regulation_radius: float = 2.0
    min_speed_fraction: float = 0.35
    approach_distance: float = 1.0
    approach_min_fraction: float = 0.1
    stop_min_distance: float = 0.3

    def __post_init__(self) -> None:
        keys = ("lookahead_time", "min_distance", "regulation_radius", "approach_distance")
        for k in (*keys, "stop_min_distance"):
            if not (getattr(self, k) > 0 and math.isfinite(getattr(self, k))):
                raise TrackingError(f"{k} must be a finite number > 0, got {getattr(self, k)}")
        if not self.max_distance >= self.min_distance:
            raise TrackingError(
                f"max_distance ({self.max_distance}) must be >= min_distance ({self.min_distance})"
            )
        if not self.stop_min_distance <= self.min_distance:
            raise TrackingError(
                f"stop_min_distance ({self.stop_min_distance}) must be <= min_distance"
                f" ({self.min_distance})"
            )
        for k in ("min_speed_fraction", "approach_min_fraction"):
            if not 0 < getattr(self, k) <= 1:
                raise TrackingError(f"{k} must be in (0, 1], got {getattr(self, k)}")

    def distances(self, robot: Robot) -> tuple[float, float]:
        """``(min, max)`` look-ahead distance [m] for ``robot``."""
        rho = 1.0 / robot.kappa_max
        return self.min_distance * rho, self.max_distance * rho

    def scaled(self, robot: Robot) -> ScaledLookahead:
        """The rule with its lengths in metres for ``robot`` (what the drive evaluates)."""
        rho = 1.0 / robot.kappa_max
        lo, hi = self.distances(robot)
        return ScaledLookahead(
            rule=self,
            d_min=lo,
            d_max=hi,
            stop_floor=self.stop_min_distance / robot.kappa_max,
            regulation_length=self.regulation_radius * rho,
            approach_length=self.approach_distance * rho,
        )

    def speed(self, v_limit: float, radius_ahead: float, dist_left: float, robot: Robot) -> float:
        """Regulated speed [m/s] (>= 0) from the gear's limit ``v_limit`` [m/s], the smallest
        radius of curvature ahead [m] and the distance left to the next stop [m]."""
        return self.scaled(robot).speed(v_limit, radius_ahead, dist_left)

    def distance(self, speed: float, robot: Robot) -> float:
        """Look-ahead distance [m] at speed ``speed`` [m/s]."""
        return self.scaled(robot).distance(speed)

    def stop_lookahead(self, speed: float, dist_left: float, robot: Robot) -> float:
        """Look-ahead distance [m] at speed ``speed`` [m/s] with ``dist_left`` [m] left to the
        next stop: :meth:`distance`, shortened to ``dist_left`` but not below
        ``stop_min_distance`` turning radii."""
        return self.scaled(robot).stop_lookahead(speed, dist_left)


@dataclass(frozen=True)
class ScaledLookahead:
    """An :class:`AdaptiveLookahead` for one robot, its lengths in metres
    (:meth:`AdaptiveLookahead.scaled`): ``d_min``, ``d_max`` bound the look-ahead distance,
    ``stop_floor`` is the shortest one near a stop, ``regulation_length`` and
    ``approach_length`` are the regulation radius and the approach distance [m]."""

    rule: AdaptiveLookahead
    d_min: float
    d_max: float
    stop_floor: float
    regulation_length: float
    approach_length: float

    def speed(self, v_limit: float, radius_ahead: float, dist_left: float) -> float:
        """See :meth:`AdaptiveLookahead.speed`."""
        rule = self.rule
        f_curv = min(1.0, max(radius_ahead / self.regulation_length, rule.min_speed_fraction))
        f_appr = min(1.0, max(dist_left / self.approach_length, rule.approach_min_fraction))
        return v_limit * min(1.0, f_curv, f_appr)

    def distance(self, speed: float) -> float:
        """See :meth:`AdaptiveLookahead.distance`."""
        return min(self.d_max, max(self.d_min, abs(speed) * self.rule.lookahead_time))

    def stop_lookahead(self, speed: float, dist_left: float) -> float:
        """See :meth:`AdaptiveLookahead.stop_lookahead`."""
        return max(self.stop_floor, min(self.distance(speed), dist_left))


#: The ``tight`` rule: look-ahead 0.5 s of speed within 0.2 to 0.8 turning radii (a quarter of
#: the default's range: pure pursuit cuts a turn by about ``l_d^2 kappa / 2``), speed down to
#: 15 % in turns, stops approached from 0.15 turning radii. Measured on 120 random aisle worlds
#: with elongated bodies (0.1 m margin): each of the 8 whose default drive touched a shelf was
#: driven clear with it (largest deviation under 2 cm against 0.08 to 0.27 m), in 5 to 17 %
#: less time.
TIGHT = AdaptiveLookahead(
    lookahead_time=0.5,
    min_distance=0.2,
    max_distance=0.8,
    min_speed_fraction=0.15,
    stop_min_distance=0.15,
)


def reference_curvature(ref: np.ndarray) -> np.ndarray:
    """Unsigned curvature [1/m] at each reference sample ``(K, 2)``: the turn between the two
    neighbouring chords over their mean length (a polyline corner gives its angle over the
    sample spacing, i.e. a large value; the end samples copy their neighbours)."""
    K = len(ref)
    out = np.zeros(K)
    if K < 3:
        return out
    a = ref[1:-1] - ref[:-2]
    b = ref[2:] - ref[1:-1]
    turn = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b)))
    ell = 0.5 * (np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        out[1:-1] = np.where(ell > 0, turn / ell, 0.0)
    out[0], out[-1] = out[1], out[-2]
    return out
