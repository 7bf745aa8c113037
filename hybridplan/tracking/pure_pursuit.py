"""Pure-pursuit tracking of a planned path by an Ackermann robot, forward and in reverse.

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

Two look-ahead rules: ``lookahead="paper"`` is RMTool's (a fixed number of reference samples,
or a fixed distance with ``lookahead_distance``); ``lookahead="adaptive"`` (the default)
regulates the speed by the curvature of the path ahead and by the distance to the next stop,
and scales the look-ahead distance with the speed (:mod:`hybridplan.tracking.lookahead`).

Gears: a path with reverse segments (``curve.directions``) is driven one gear segment at a
time. In reverse the look-ahead point lies behind the robot, the bearing is measured from the
direction of travel (the heading turned by pi) and the bicycle model is driven with a negative
speed, so the steering angle is ``-atan(2 L sin(alpha) / l_d)``. At each cusp the robot stops
(one control period at rest, longer while a steering-rate limit turns the wheels to the next
gear's first command) and switches gear; the stops count in the execution time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..curves import BezierCurve, GearPiece, Polyline, body_yaw, split_gears
from ..errors import TrackingError
from ..samples import peak_abs, peak_rate
from ..world.model import Robot
from .drive import CREEP_FRACTION, DriveSetup, DriveState, GearReference, drive_gear, stop_at_cusp
from .lookahead import TIGHT, AdaptiveLookahead
from .vehicle import BicycleModel

if TYPE_CHECKING:
    from ..timing import Trajectory

__all__ = [
    "Tracking",
    "track",
    "resample_by_arc_length",
    "start_pose",
    "path_heading",
    "body_heading",
    "CREEP_FRACTION",
]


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
        Signed speed [m/s] commanded from each time to the next (negative in reverse, 0 at the
        final sample and during the stops at cusps).
    steer : numpy.ndarray
        Steering angle [rad] applied from each time to the next (the last one repeated).
    reached_goal : bool
        The robot came within ``goal_tolerance`` of the path's end after progressing along it.
    timed_out : bool
        The run was stopped at the timeout (with the adaptive rule a run also ends, not
        timed out, when the robot reaches the goal's stop line farther than the tolerance
        from the goal: ``reached_goal`` false).
    reference : numpy.ndarray
        The reference samples ``(K, 2)`` [m] the controller pursued.
    wall_time : float
        Wall time of the simulation [s].
    stop_times : tuple of float
        Times [s] at which the robot stopped at a cusp to switch gear.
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
    stop_times: tuple[float, ...] = ()

    @property
    def execution_time(self) -> float:
        """Time at the last sample [s]."""
        return float(self.t[-1])

    @property
    def poses(self) -> np.ndarray:
        """``(N, 3)`` array of ``x, y, yaw``."""
        return np.column_stack([self.x, self.y, self.yaw])

    def to_dict(self) -> dict:
        """The summary that ``result.json`` keeps (the samples go to its companion file,
        :data:`ARRAYS`; ``docs/results.md``).

        Returns
        -------
        dict
            ``execution_time`` [s], ``samples`` (count), ``reached_goal``, ``timed_out``,
            ``peak_speed`` [m/s] (largest ``|v|``), ``peak_steering`` [rad] (largest
            ``|steer|``), ``peak_steering_rate`` [rad/s] (largest ``|d steer / dt|`` between
            samples), ``stop_times`` [s], ``reference_samples`` (count) and ``seconds``, the
            wall time of the simulation :attr:`wall_time` [s].
        """
        return {
            "execution_time": self.execution_time,
            "samples": len(self.t),
            "reached_goal": bool(self.reached_goal),
            "timed_out": bool(self.timed_out),
            "peak_speed": peak_abs(self.v),
            "peak_steering": peak_abs(self.steer),
            "peak_steering_rate": peak_rate(self.steer, self.t),
            "stop_times": list(self.stop_times),
            "reference_samples": len(self.reference),
            "seconds": self.wall_time,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """The samples :data:`ARRAYS` by name (what the companion file of ``result.json``
        holds): times [s], poses [m, m, rad], speed [m/s], steering [rad] and the reference
        ``(K, 2)`` [m]."""
        return {k: getattr(self, k) for k in ARRAYS}


#: The sampled arrays of a :class:`Tracking`, in the order of its fields.
ARRAYS = ("t", "x", "y", "yaw", "v", "steer", "reference")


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


def body_heading(curve: BezierCurve | Polyline, s: float) -> float:
    """Heading [rad] of the robot body at parameter ``s``: the tangent (:func:`path_heading`)
    turned by pi where the segment is driven in reverse (at a joint, the right-hand segment;
    at the end, the last one)."""
    i = min(int(math.floor(s)), curve.n_segments - 1) if s > 0 else 0
    return body_yaw(path_heading(curve, s), int(curve.directions[i]))


def start_pose(curve: BezierCurve | Polyline) -> np.ndarray:
    """``(x, y, yaw)`` at the start of ``curve`` [m, m, rad]: yaw along the initial tangent,
    turned by pi when the first segment is driven in reverse."""
    p0 = curve(0.0)
    return np.array([p0[0], p0[1], body_heading(curve, 0.0)])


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
    lookahead: str | AdaptiveLookahead = "adaptive",
) -> Tracking:
    """Drive ``curve`` with pure pursuit and the bicycle model, forward and in reverse.

    Parameters
    ----------
    curve : BezierCurve or Polyline
        The planned path; the robot starts at its start, heading along its initial tangent
        (turned by pi when the first segment is driven in reverse). Reverse segments
        (``curve.directions``) are driven backwards; the robot stops at every cusp.
    robot : Robot
        Wheelbase, ``max_speed`` (forward), ``reverse_speed_limit``, steering (and
        steering-rate) limits.
    trajectory : Trajectory, optional
        TOPPRA speed profile; needed when ``follow_speed_profile`` is set.
    dt : float
        Control and sampling period T [s]; the reference is sampled every ``max_speed * dt`` m.
    lookahead_steps : int
        "paper" rule: look-ahead in reference samples (paper: 15, i.e. 1.5 m at 1 m/s and
        T = 0.1 s).
    lookahead_distance : float, optional
        If given [m], a fixed look-ahead distance (with either rule): the first reference
        sample, forward of the nearest one, at least this far from the robot; the speed is
        then not regulated.
    follow_speed_profile : bool
        Command the speed of ``trajectory`` (time-indexed within each gear segment: the mean
        profile speed over each step) instead of the gear's speed limit. After a segment's
        profile ends, and until its end is reached, the robot creeps at
        ``CREEP_FRACTION * max_speed``. With the adaptive rule the regulated speed caps it.
    goal_tolerance : float
        Distance [m] to the path's end at which the run stops, once the nearest reference
        sample lies within the final look-ahead of the end. A cusp counts as reached within
        the same distance or once the robot has passed it along the path.
    timeout : float, optional
        Simulated time limit [s]; default 3 x nominal duration + 10 s (nominal: the profile's
        duration, or the sum of length / speed limit over the gear segments; with the
        adaptive rule divided by its ``min_speed_fraction``).
    lookahead : {"adaptive", "tight", "paper"} or AdaptiveLookahead
        "adaptive" (default): speed regulated by the path's curvature ahead and the distance
        to the next stop, look-ahead distance scaled by the speed
        (:class:`~hybridplan.tracking.lookahead.AdaptiveLookahead` with its defaults, or the
        one given). "paper": RMTool's rule, ``lookahead_steps`` samples at constant speed.

    Returns
    -------
    Tracking

    Raises
    ------
    TrackingError
        On invalid parameters, a missing trajectory when it is needed, or reverse segments
        for a robot that may not reverse.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> res = hp.solve(world, route="graph", track=False)
    >>> trajectory = hp.time_parameterize(res.curve, world.robot)
    >>> drive = hp.track(res.curve, world.robot, trajectory)
    >>> drive.reached_goal, round(drive.execution_time, 1)
    (True, 13.7)
    """
    adaptive = _check_args(dt, lookahead_steps, lookahead_distance, goal_tolerance, lookahead)
    if follow_speed_profile and trajectory is None:
        raise TrackingError("follow_speed_profile=True needs the trajectory (time_parameterize)")
    pieces = split_gears(curve)
    if not robot.reverse and any(pc.reverse for pc in pieces):
        raise TrackingError("the path has reverse segments but the robot may not reverse")
    if lookahead_distance is not None:
        adaptive = None
    t_wall = time.perf_counter()
    spacing = robot.max_speed * dt
    gears = _gear_references(pieces, robot, spacing, trajectory if follow_speed_profile else None)
    profile, t_end = _profile_and_time_limit(
        trajectory if follow_speed_profile else None, gears, spacing, adaptive, timeout
    )
    setup = DriveSetup(
        robot=robot,
        model=BicycleModel.from_robot(robot),
        dt=dt,
        spacing=spacing,
        n_ahead=int(lookahead_steps),
        fixed_distance=lookahead_distance,
        adaptive=adaptive,
        goal_tolerance=goal_tolerance,
        n_max=int(math.ceil(t_end / dt - 1e-9)),
        profile=profile,
    )
    pose = start_pose(curve)
    state = DriveState(pose=pose, poses=[pose])
    reached = False
    for k, g in enumerate(gears):
        if k:
            stop_at_cusp(setup, state, g)
        reached = drive_gear(setup, state, g)
        if not reached:
            break
    timed_out = not reached and state.step >= setup.n_max
    return _tracking(state, reached, timed_out, np.vstack([g.ref for g in gears]), dt, t_wall)


def _profile_and_time_limit(
    trajectory: Trajectory | None,
    gears: list[GearReference],
    spacing: float,
    adaptive: AdaptiveLookahead | None,
    timeout: float | None,
) -> tuple[tuple[np.ndarray, np.ndarray] | None, float]:
    """The followed profile ``(t, cumulative |v| distance)`` (or None) and the simulated time
    limit [s] (see :func:`track`)."""
    profile = None
    if trajectory is not None:
        prof_t = np.asarray(trajectory.t, dtype=float)
        speed = np.abs(np.asarray(trajectory.v, dtype=float))
        prof_s = np.concatenate(
            [[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(prof_t))]
        )
        profile = (prof_t, prof_s)
        nominal = float(trajectory.duration)
    else:
        nominal = sum(float((len(g.ref) - 1) * spacing) / g.v_limit for g in gears)
    if adaptive is not None:
        nominal /= adaptive.min_speed_fraction
    t_end = 3.0 * nominal + 10.0 if timeout is None else float(timeout)
    if not t_end > 0:
        raise TrackingError(f"timeout must be > 0 [s], got {timeout}")
    return profile, t_end


def _check_args(dt, lookahead_steps, lookahead_distance, goal_tolerance, lookahead):
    """Validate :func:`track`'s parameters; the adaptive rule or None ("paper")."""
    if not (dt > 0 and math.isfinite(dt)):
        raise TrackingError(f"dt must be a positive number of seconds, got {dt}")
    if int(lookahead_steps) < 1:
        raise TrackingError(f"lookahead_steps must be >= 1, got {lookahead_steps}")
    if lookahead_distance is not None and not lookahead_distance > 0:
        raise TrackingError(f"lookahead_distance must be > 0 [m], got {lookahead_distance}")
    if not goal_tolerance > 0:
        raise TrackingError(f"goal_tolerance must be > 0 [m], got {goal_tolerance}")
    if isinstance(lookahead, AdaptiveLookahead):
        return lookahead
    if lookahead == "adaptive":
        return AdaptiveLookahead()
    if lookahead == "tight":
        return TIGHT
    if lookahead == "paper":
        return None
    raise TrackingError(
        f"lookahead must be 'adaptive', 'tight', 'paper' or an AdaptiveLookahead, got {lookahead!r}"
    )


def _gear_references(
    pieces: list[GearPiece], robot: Robot, spacing: float, trajectory: Trajectory | None
) -> list[GearReference]:
    """Reference samples, speed limit and profile time window of each gear segment."""
    cusps = list(trajectory.cusp_times) if trajectory is not None else []
    if trajectory is not None and len(cusps) != len(pieces) - 1:
        raise TrackingError(
            f"the trajectory has {len(cusps)} cusps, the path {len(pieces) - 1}: not its timing"
        )
    if trajectory is not None:
        bounds = [0.0, *cusps, float(trajectory.t[-1])]
    else:
        bounds = [0.0] + [math.inf] * len(pieces)
    out = []
    for k, pc in enumerate(pieces):
        out.append(
            GearReference(
                ref=resample_by_arc_length(pc.curve, spacing),
                direction=pc.direction,
                v_limit=robot.max_speed if pc.direction > 0 else robot.reverse_speed_limit,
                last=k == len(pieces) - 1,
                window=(bounds[k], bounds[k + 1]),
                end_tangent=_end_tangent(pc.curve),
                end_curvature=_end_curvature(pc.curve, robot),
            )
        )
    return out


def _end_tangent(curve: BezierCurve | Polyline) -> np.ndarray:
    """Unit tangent at the end of ``curve``, in the direction of its parameter."""
    th = path_heading(curve, curve.s_max)
    return np.array([math.cos(th), math.sin(th)])


def _end_curvature(curve: BezierCurve | Polyline, robot: Robot) -> float:
    """Signed curvature [1/m] at the end of ``curve`` (a polyline's last edge: 0), clipped to
    the robot's limit (a zero-length end leg gives no finite value: 0)."""
    if not isinstance(curve, BezierCurve):
        return 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        k = float(curve.curvature(np.array([curve.s_max]))[0])
    if not math.isfinite(k):
        return 0.0
    return min(max(k, -robot.kappa_max), robot.kappa_max)


def _tracking(
    state: DriveState, reached: bool, timed_out: bool, ref: np.ndarray, dt: float, t_wall
) -> Tracking:
    P = np.array(state.poses)
    vs = [*state.vs, 0.0]
    steers = [*state.steers, state.steers[-1] if state.steers else 0.0]
    return Tracking(
        t=np.arange(len(P)) * dt,
        x=P[:, 0],
        y=P[:, 1],
        yaw=P[:, 2],
        v=np.array(vs),
        steer=np.array(steers),
        reached_goal=reached,
        timed_out=timed_out,
        reference=ref,
        wall_time=time.perf_counter() - t_wall,
        stop_times=tuple(state.stop_times),
    )
