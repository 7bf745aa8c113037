"""Kinematic bicycle model of an Ackermann robot, reference point at the rear-axle centre.

``x' = v cos(yaw)``, ``y' = v sin(yaw)``, ``yaw' = v tan(delta) / L``. With the speed ``v`` and
the steering angle ``delta`` held over a step (zero-order hold) the robot drives an arc of
curvature ``tan(delta) / L``, which :func:`bicycle_step` integrates exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import TrackingError
from ..world.model import Robot

__all__ = ["BicycleModel", "bicycle_step", "bicycle_step_xy"]


#: What ``np.sinc`` puts in place of a zero argument (after scaling by pi).
_SINC_EPS = float(np.finfo(float).eps)


def bicycle_step(
    pose: np.ndarray, v: float, steer: float, dt: float, wheelbase: float
) -> np.ndarray:
    """Exact pose after ``dt`` at constant speed and steering angle.

    Parameters
    ----------
    pose : numpy.ndarray
        ``(x [m], y [m], yaw [rad])`` of the rear-axle centre.
    v : float
        Speed [m/s] (negative: reversing).
    steer : float
        Steering angle delta [rad], in (-pi/2, pi/2).
    dt : float
        Step [s].
    wheelbase : float
        L [m].

    Returns
    -------
    numpy.ndarray
        The new pose ``(3,)``; yaw is not wrapped.
    """
    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    return np.array(bicycle_step_xy(x, y, yaw, v, steer, dt, wheelbase))


def bicycle_step_xy(
    x: float, y: float, yaw: float, v: float, steer: float, dt: float, wheelbase: float
) -> tuple[float, float, float]:
    """:func:`bicycle_step` on floats: the pose ``(x [m], y [m], yaw [rad])`` after ``dt``
    [s] at speed ``v`` [m/s] and steering angle ``steer`` [rad], wheelbase [m]."""
    dist = v * dt
    dyaw = dist * math.tan(steer) / wheelbase
    # chord of the arc: length dist * sinc(dyaw / 2), direction yaw + dyaw / 2 (exact, and
    # well conditioned as dyaw -> 0); sinc evaluated as np.sinc does (its argument times pi,
    # zero replaced by eps, NumPy's sine) so that the floats are np.sinc's
    u = math.pi * (dyaw / (2.0 * math.pi))
    if u == 0:
        u = _SINC_EPS
    chord = dist * (float(np.sin(u)) / u)
    mid = yaw + 0.5 * dyaw
    return x + chord * math.cos(mid), y + chord * math.sin(mid), yaw + dyaw


@dataclass(frozen=True)
class BicycleModel:
    """Bicycle model with steering-angle and optional steering-rate saturation.

    Attributes
    ----------
    wheelbase : float
        L [m].
    max_steering : float
        Steering-angle limit [rad], in (0, pi/2).
    max_steering_rate : float or None
        Steering-rate limit [rad/s]; None: the steering angle can jump.
    """

    wheelbase: float
    max_steering: float
    max_steering_rate: float | None = None

    def __post_init__(self) -> None:
        if not self.wheelbase > 0:
            raise TrackingError(f"wheelbase must be > 0 [m], got {self.wheelbase}")
        if not 0 < self.max_steering < math.pi / 2:
            raise TrackingError(f"max_steering must be in (0, pi/2) rad, got {self.max_steering}")
        if self.max_steering_rate is not None and not self.max_steering_rate > 0:
            raise TrackingError(
                f"max_steering_rate must be > 0 [rad/s] or None, got {self.max_steering_rate}"
            )

    @classmethod
    def from_robot(cls, robot: Robot) -> BicycleModel:
        """The model of ``robot`` (wheelbase, steering and steering-rate limits)."""
        return cls(robot.wheelbase, robot.max_steering, robot.max_steering_rate)

    def saturate(self, steer_cmd: float, steer_prev: float, dt: float) -> float:
        """Steering angle [rad] actually applied: the command clipped to the angle limit and
        to ``steer_prev +- max_steering_rate * dt`` ([rad], [s])."""
        d = min(max(steer_cmd, -self.max_steering), self.max_steering)
        if self.max_steering_rate is not None:
            step = self.max_steering_rate * dt
            d = min(max(d, steer_prev - step), steer_prev + step)
        return d

    def step(self, pose: np.ndarray, v: float, steer: float, dt: float) -> np.ndarray:
        """Exact pose ``(3,)`` after ``dt`` [s] at speed ``v`` [m/s], steering ``steer`` [rad]."""
        return bicycle_step(pose, v, steer, dt, self.wheelbase)
