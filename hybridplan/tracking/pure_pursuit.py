"""Pure-pursuit tracking of a planned path by an Ackermann robot, as in the paper's evaluation.

The paper drives its paths with the pure-pursuit controller of RMTool (``rmt_pure_pursuit.m``):
the reference is the path re-sampled every ``T`` seconds at the robot's speed (every
``v T`` metres), the look-ahead point is the reference sample ``lookahead_steps`` samples after
the one nearest to the robot, and the steering angle is ``atan(2 L sin(alpha) / l_d)``
(``alpha``: bearing of the look-ahead point from the heading, ``l_d``: its distance), clipped
to the steering limit; the robot model is stepped every ``T``. Differences from RMTool, on
purpose: the nearest sample is searched (Euclidean distance) only forward of the previous one,
in a window, so progress is monotone and a path that passes near itself cannot make the robot
jump ahead or back (RMTool searches all samples with the L1 distance); the bicycle model is
integrated exactly rather than by an Euler step; the run ends at the goal or at a timeout
(RMTool stops after as many steps as reference samples).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..curves import BezierCurve, Polyline
from ..errors import TrackingError
from ..world.model import Robot
from .vehicle import BicycleModel

if TYPE_CHECKING:
    from ..timing import Trajectory

__all__ = ["Tracking", "track", "resample_by_arc_length", "start_pose", "path_heading"]

#: Speed used after the end of a followed speed profile, while the goal is not reached yet,
#: as a fraction of ``robot.max_speed``.
CREEP_FRACTION = 0.1


@dataclass(frozen=True, eq=False)
class Tracking:
    """A simulated run, one sample per control period.

    Attributes
    ----------
    t : numpy.ndarray
        Times [s], ``0, dt, 2 dt, ...``.
    x, y, yaw : numpy.ndarray
        Rear-axle pose [m], [m], [rad] (yaw unwrapped) at each time.
    v : numpy.ndarray
        Speed [m/s] commanded from each time to the next (0 at the final sample).
    steer : numpy.ndarray
        Steering angle [rad] applied from each time to the next (the last one repeated).
    reached_goal : bool
        The robot came within ``goal_tolerance`` of the path's end after progressing along it.
    timed_out : bool
        The run was stopped at the timeout.
    reference : numpy.ndarray
        The reference samples ``(K, 2)`` [m] the controller pursued.
    wall_time : float
        Wall time of the simulation [s].
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    steer: np.ndarray
    reached_goal: bool
    timed_out: bool
    reference: np.ndarray
    wall_time: float = 0.0

    @property
    def execution_time(self) -> float:
        """Time at the last sample [s]."""
        return float(self.t[-1])

    @property
    def poses(self) -> np.ndarray:
        """``(N, 3)`` array of ``x, y, yaw``."""
        return np.column_stack([self.x, self.y, self.yaw])

    def to_dict(self) -> dict[str, list[float]]:
        """``{"t", "x", "y", "yaw", "v", "steer"}`` as lists (JSON-ready)."""
        return {k: getattr(self, k).tolist() for k in ("t", "x", "y", "yaw", "v", "steer")}


def _arc_table(curve: BezierCurve | Polyline) -> tuple[np.ndarray, np.ndarray]:
    """Curve parameters and arc lengths [m] of a dense sampling (polyline: its vertices)."""
    if isinstance(curve, Polyline):
        s = np.arange(len(curve.points), dtype=float)
        pts = curve.points
    else:
        s = curve.sample_params(64)
        pts = curve(s)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return s, arc


def resample_by_arc_length(curve: BezierCurve | Polyline, spacing: float) -> np.ndarray:
    """Points ``(K, 2)`` [m] every ``spacing`` metres along ``curve``, both ends included.

    Arc length comes from a dense polygonal approximation (64 chords per Bezier segment;
    exact for a polyline); the last gap may be shorter than ``spacing``.
    """
    if not spacing > 0:
        raise TrackingError(f"reference spacing must be > 0 [m], got {spacing}")
    s, arc = _arc_table(curve)
    total = float(arc[-1])
    if total <= 0:
        raise TrackingError("the path has zero length")
    a = np.arange(0.0, total, spacing)
    if total - a[-1] > 1e-9 * max(total, 1.0):
        a = np.append(a, total)
    else:
        a[-1] = total
    keep = np.concatenate([[True], np.diff(arc) > 0])
    return curve(np.interp(a, arc[keep], s[keep]))


def path_heading(curve: BezierCurve | Polyline, s: float) -> float:
    """Tangent angle [rad] of ``curve`` at parameter ``s``, in the direction of travel.

    Where the derivative (nearly) vanishes, as at a zero-length Bezier leg, the direction of
    a short chord into the path is used (the limit direction), then of the nearest distinct
    sample.
    """
    scale = max(curve.length / max(curve.n_segments, 1), 1e-300)
    d = curve(s, 1)
    if np.linalg.norm(d) > 1e-7 * scale:
        return math.atan2(d[1], d[0])
    h = 1e-4
    a, b = (s, s + h) if s + h <= curve.s_max else (s - h, s)
    d = curve(b) - curve(a)
    if np.linalg.norm(d) <= 1e-12 * scale:
        pts = curve.sample(8)
        p = curve(s)
        far = np.flatnonzero(np.linalg.norm(pts - p, axis=1) > 1e-12 * scale)
        if len(far) == 0:
            raise TrackingError("the path has zero length")
        d = pts[far[0]] - p if s < 0.5 * curve.s_max else p - pts[far[-1]]
    return math.atan2(d[1], d[0])


def start_pose(curve: BezierCurve | Polyline) -> np.ndarray:
    """``(x, y, yaw)`` at the start of ``curve``, yaw along its initial tangent [m, m, rad]."""
    p0 = curve(0.0)
    return np.array([p0[0], p0[1], path_heading(curve, 0.0)])


def track(
    curve: BezierCurve | Polyline,
    robot: Robot,
    trajectory: Trajectory | None = None,
    dt: float = 0.1,
    lookahead_steps: int = 15,
    lookahead_distance: float | None = None,
    follow_speed_profile: bool = False,
    goal_tolerance: float = 0.05,
    timeout: float | None = None,
) -> Tracking:
    """Drive ``curve`` with pure pursuit and the bicycle model (the paper's RMTool setting).

    Parameters
    ----------
    curve : BezierCurve or Polyline
        The planned path; the robot starts at its start, along its initial tangent.
    robot : Robot
        Wheelbase, ``max_speed``, steering (and steering-rate) limits.
    trajectory : Trajectory, optional
        TOPPRA speed profile; needed when ``follow_speed_profile`` is set.
    dt : float
        Control and sampling period T [s]; the reference is sampled every ``max_speed * dt`` m.
    lookahead_steps : int
        Look-ahead in reference samples (paper: 15, i.e. 1.5 m at 1 m/s and T = 0.1 s).
    lookahead_distance : float, optional
        If given [m], use the classical distance look-ahead instead: the first reference
        sample, forward of the nearest one, at least this far from the robot.
    follow_speed_profile : bool
        Command the speed of ``trajectory`` (time-indexed: the mean profile speed over each
        step) instead of the constant ``max_speed``. After the profile ends, and until the
        goal is reached, the robot creeps at ``CREEP_FRACTION * max_speed``.
    goal_tolerance : float
        Distance [m] to the path's end at which the run stops, once the nearest reference
        sample lies within the final look-ahead of the end.
    timeout : float, optional
        Simulated time limit [s]; default 3 x nominal duration + 10 s (nominal: the profile's
        duration, or length / max_speed).

    Returns
    -------
    Tracking

    Raises
    ------
    TrackingError
        On invalid parameters, or a missing trajectory when it is needed.
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise TrackingError(f"dt must be a positive number of seconds, got {dt}")
    if int(lookahead_steps) < 1:
        raise TrackingError(f"lookahead_steps must be >= 1, got {lookahead_steps}")
    if lookahead_distance is not None and not lookahead_distance > 0:
        raise TrackingError(f"lookahead_distance must be > 0 [m], got {lookahead_distance}")
    if not goal_tolerance > 0:
        raise TrackingError(f"goal_tolerance must be > 0 [m], got {goal_tolerance}")
    if follow_speed_profile and trajectory is None:
        raise TrackingError("follow_speed_profile=True needs the trajectory (time_parameterize)")
    t_wall = time.perf_counter()
    model = BicycleModel.from_robot(robot)
    L = robot.wheelbase
    spacing = robot.max_speed * dt
    ref = resample_by_arc_length(curve, spacing)
    K = len(ref)
    goal = ref[-1]
    n_ahead = int(lookahead_steps)
    ld_nominal = lookahead_distance if lookahead_distance is not None else n_ahead * spacing
    window = int(math.ceil(ld_nominal / spacing)) + 10
    near_end = max(0, K - 1 - int(math.ceil(ld_nominal / spacing)))

    if follow_speed_profile and trajectory is not None:
        prof_t = np.asarray(trajectory.t, dtype=float)
        prof_s = np.concatenate(
            [[0.0], np.cumsum(0.5 * (trajectory.v[1:] + trajectory.v[:-1]) * np.diff(prof_t))]
        )
        nominal = float(trajectory.duration)
    else:
        nominal = float((K - 1) * spacing) / robot.max_speed
    t_end = 3.0 * nominal + 10.0 if timeout is None else float(timeout)
    if not t_end > 0:
        raise TrackingError(f"timeout must be > 0 [s], got {timeout}")
    n_max = int(math.ceil(t_end / dt - 1e-9))

    pose = start_pose(curve)
    poses = [pose]
    vs: list[float] = []
    steers: list[float] = []
    idx = 0
    steer = 0.0
    reached = False
    for i in range(n_max):
        t = i * dt
        # nearest reference sample, forward of the previous one
        hi = min(K, idx + window + 1)
        d2 = np.sum((ref[idx:hi] - pose[:2]) ** 2, axis=1)
        idx = idx + int(np.argmin(d2))
        if idx >= near_end and math.hypot(*(pose[:2] - goal)) < goal_tolerance:
            reached = True
            break
        if lookahead_distance is None:
            j = min(idx + n_ahead, K - 1)
        else:
            dist = np.linalg.norm(ref[idx:] - pose[:2], axis=1)
            far = np.flatnonzero(dist >= lookahead_distance)
            j = idx + int(far[0]) if len(far) else K - 1
        dx, dy = ref[j] - pose[:2]
        ld = math.hypot(dx, dy)
        if ld > 1e-9:
            alpha = math.atan2(dy, dx) - pose[2]
            cmd = math.atan(2.0 * L * math.sin(alpha) / ld)
        else:
            cmd = 0.0
        steer = model.saturate(cmd, steer, dt)
        if follow_speed_profile:
            s0, s1 = np.interp([t, t + dt], prof_t, prof_s)
            v = (s1 - s0) / dt
            if t + dt > prof_t[-1]:
                v = max(v, CREEP_FRACTION * robot.max_speed)
        else:
            v = robot.max_speed
        vs.append(float(v))
        steers.append(steer)
        pose = model.step(pose, v, steer, dt)
        poses.append(pose)
    if not reached:  # the last step may have ended at the goal
        idx += int(np.argmin(np.sum((ref[idx : min(K, idx + window + 1)] - pose[:2]) ** 2, 1)))
        reached = idx >= near_end and math.hypot(*(pose[:2] - goal)) < goal_tolerance
    P = np.array(poses)
    vs.append(0.0)
    steers.append(steers[-1] if steers else 0.0)
    return Tracking(
        t=np.arange(len(P)) * dt,
        x=P[:, 0],
        y=P[:, 1],
        yaw=P[:, 2],
        v=np.array(vs),
        steer=np.array(steers),
        reached_goal=reached,
        timed_out=not reached,
        reference=ref,
        wall_time=time.perf_counter() - t_wall,
    )
