"""The pure-pursuit loop of :func:`~hybridplan.tracking.pure_pursuit.track`, one gear segment
at a time, and the stop at a cusp between two of them.

With the adaptive rule a gear segment ends on its stop line (the line through its end point
normal to the path): the distance left is measured along the path, the last step's speed is
cut so that the robot lands on the line, the look-ahead shrinks with the distance left
(:meth:`~hybridplan.tracking.lookahead.AdaptiveLookahead.stop_lookahead`) and its target lies
on the path's continuation beyond the end (the arc of the end curvature), so the robot arrives
on the path with the path's heading instead of turning toward the end point. The goal is
reached when the robot is on its stop line within the goal tolerance; a robot on the line
farther off has missed it, and the run ends there (it does not circle back). The paper's rule
and a fixed look-ahead distance keep their end test (within the tolerance, or past a cusp).

The loop runs on Python floats: the pose, the reference samples as lists, the searches of
:mod:`hybridplan.tracking.scan`, the curvature ahead and the chord norms tabled once per gear
segment. Every step computes the floats the former NumPy loop computed (it is kept as the
reference in ``tests/drive_reference.py``), at about a quarter of its cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..world.model import Robot
from .lookahead import AdaptiveLookahead, ScaledLookahead, reference_curvature
from .scan import ReferenceSearch, StopDistance, first_beyond, interp, window_max
from .vehicle import BicycleModel, bicycle_step_xy

__all__ = ["DriveSetup", "DriveState", "GearReference", "drive_gear", "stop_at_cusp"]

#: Distance [m] to its stop line at which a gear segment driven with the adaptive rule ends.
STOP_TOLERANCE = 1e-3

#: Speed used after the end of a followed speed profile, while the goal is not reached yet,
#: as a fraction of ``robot.max_speed``.
CREEP_FRACTION = 0.1
#: Most control periods spent at rest at one cusp (turning the wheels for the next gear).
MAX_STOP_STEPS = 100


@dataclass(frozen=True)
class DriveSetup:
    """What stays fixed over a run (see :func:`~hybridplan.tracking.pure_pursuit.track`).

    ``n_ahead``: look-ahead in samples ("paper" rule without ``fixed_distance``);
    ``fixed_distance``: look-ahead distance [m] or None; ``adaptive``: the adaptive rule or
    None; ``profile``: ``(t, cumulative |v| distance)`` of a followed speed profile, or None.
    """

    robot: Robot
    model: BicycleModel
    dt: float
    spacing: float
    n_ahead: int
    fixed_distance: float | None
    adaptive: AdaptiveLookahead | None
    goal_tolerance: float
    n_max: int
    profile: tuple[np.ndarray, np.ndarray] | None = None


@dataclass
class DriveState:
    """The run so far (mutated by the loop): the current pose, the poses (rows ``(x, y, yaw)``,
    arrays or tuples of floats), commands, applied steering, step count."""

    pose: np.ndarray
    poses: list = field(default_factory=list)
    vs: list[float] = field(default_factory=list)
    steers: list[float] = field(default_factory=list)
    steer: float = 0.0
    step: int = 0
    stop_times: list[float] = field(default_factory=list)

    def advance(self, setup: DriveSetup, v: float, steer: float) -> None:
        """Apply ``v`` [m/s] and ``steer`` [rad] for one period and record the step."""
        self.vs.append(float(v))
        self.steers.append(steer)
        self.pose = setup.model.step(self.pose, v, steer, setup.dt)
        self.poses.append(self.pose)
        self.step += 1


@dataclass(frozen=True, eq=False)
class GearReference:
    """One gear segment to drive: reference samples ``(K, 2)`` [m] every ``spacing`` metres,
    direction (+1 / -1), the gear's speed limit [m/s], whether it ends at the goal, the
    time window ``(t0, t1)`` [s] of its part of a followed speed profile, the unit tangent
    at its end in the direction of travel (None: the last chord's) and its signed curvature
    there [1/m] (turning left positive)."""

    ref: np.ndarray
    direction: int
    v_limit: float
    last: bool
    window: tuple[float, float] = (0.0, math.inf)
    end_tangent: np.ndarray | None = None
    end_curvature: float = 0.0

    def tangent(self) -> np.ndarray:
        """Unit tangent at the end, in the direction of travel."""
        if self.end_tangent is not None:
            return self.end_tangent
        d = self.ref[-1] - self.ref[-2] if len(self.ref) > 1 else np.array([1.0, 0.0])
        n = float(np.linalg.norm(d))
        return d / n if n > 0 else np.array([1.0, 0.0])

    def extended(self, length: float, spacing: float) -> np.ndarray:
        """The reference samples followed by ``length`` [m] of the path's continuation
        beyond the end (the arc of the end curvature, at most a quarter turn), every
        ``spacing`` [m]."""
        k = self.end_curvature
        if abs(k) > 0:
            length = min(length, 0.5 * math.pi / abs(k))
        u = np.arange(1, int(math.ceil(length / spacing)) + 1) * spacing
        t = self.tangent()
        th = math.atan2(t[1], t[0])
        if abs(k) * length < 1e-9:
            pts = self.ref[-1] + u[:, None] * t
        else:
            pts = (
                self.ref[-1]
                + np.column_stack(
                    [np.sin(th + k * u) - math.sin(th), math.cos(th) - np.cos(th + k * u)]
                )
                / k
            )
        return np.vstack([self.ref, pts])


def _steer_command(pose: np.ndarray, target: np.ndarray, direction: int, L: float) -> float:
    """Pure-pursuit steering angle [rad] toward ``target`` [m] in the gear ``direction``."""
    x, y, yaw = (float(c) for c in pose[:3])
    return _steer_xy(x, y, yaw, float(target[0]), float(target[1]), direction, L)


def _steer_xy(x: float, y: float, yaw: float, tx: float, ty: float, direction: int, L: float):
    """:func:`_steer_command` from the pose ``(x, y, yaw)`` toward ``(tx, ty)`` [m]."""
    dx, dy = tx - x, ty - y
    ld = math.hypot(dx, dy)
    if ld <= 1e-9:
        return 0.0
    heading = yaw if direction > 0 else yaw + math.pi
    alpha = math.atan2(dy, dx) - heading
    cmd = math.atan(2.0 * L * math.sin(alpha) / ld)
    return cmd if direction > 0 else -cmd


class _Speed:
    """Speed magnitude [m/s] for the next step of one gear segment: the gear's limit or the
    followed profile's mean speed over the step, capped by the adaptive rule ``scaled``."""

    def __init__(self, setup: DriveSetup, g: GearReference, scaled: ScaledLookahead | None):
        self.dt, self.g, self.scaled = setup.dt, g, scaled
        self.creep = CREEP_FRACTION * setup.robot.max_speed
        self.profile = setup.profile
        if self.profile is not None:
            prof_t, prof_s = self.profile
            self.xp, self.fp = prof_t.tolist(), prof_s.tolist()
            # the scalar interpolation is np.interp's for a sorted abscissa only
            self.sorted = len(self.xp) > 0 and bool(np.all(np.diff(prof_t) >= 0))

    def __call__(self, t_local: float, curv_ahead: float, left: float) -> float:
        """At ``t_local`` [s] into the segment, curvature ahead [1/m], distance left [m]."""
        g, dt = self.g, self.dt
        if self.profile is not None:
            t0, t1 = g.window
            tp = t0 + t_local
            if self.sorted:
                s0 = interp(tp, self.xp, self.fp)
                s1 = interp(min(tp + dt, t1), self.xp, self.fp)
            else:
                s0, s1 = np.interp([tp, min(tp + dt, t1)], *self.profile)
            v = (s1 - s0) / dt
            if tp + dt > t1:
                v = max(v, self.creep)
        else:
            v = g.v_limit
        if self.scaled is not None:
            radius = 1.0 / curv_ahead if curv_ahead > 0 else math.inf
            v = min(v, self.scaled.speed(g.v_limit, radius, left))
        return v


class _Run:
    """The loop's view of a :class:`DriveState`: the pose as floats, the records appended
    directly; :meth:`close` writes the pose, steering and step count back."""

    def __init__(self, setup: DriveSetup, state: DriveState) -> None:
        self.state, self.setup = state, setup
        self.x, self.y, self.yaw = (float(c) for c in state.pose[:3])
        self.steer, self.step = state.steer, state.step
        self.vs, self.steers, self.poses = state.vs.append, state.steers.append, state.poses.append
        self.L = setup.robot.wheelbase
        self.saturate = setup.model.saturate

    def drive(self, cmd: float, v: float) -> None:
        """Saturate ``cmd`` [rad], apply it with the signed speed ``v`` [m/s] for a period."""
        dt = self.setup.dt
        self.steer = self.saturate(cmd, self.steer, dt)
        self.vs(float(v))
        self.steers(self.steer)
        self.x, self.y, self.yaw = pose = bicycle_step_xy(
            self.x, self.y, self.yaw, v, self.steer, dt, self.setup.model.wheelbase
        )
        self.poses(pose)
        self.step += 1

    def close(self) -> None:
        """Write the pose, steering and step count back into the state."""
        st = self.state
        if st.step != self.step:
            st.pose = np.array([self.x, self.y, self.yaw])
        st.steer, st.step = self.steer, self.step


def drive_gear(setup: DriveSetup, state: DriveState, g: GearReference) -> bool:
    """Drive one gear segment with pure pursuit until its end (the goal, within the tolerance;
    a cusp, within the tolerance or once passed) or the time-out. Returns True at the end.

    With the adaptive rule: until the robot is on the segment's stop line (see the module's
    docstring); True when it got there (at the goal: within the tolerance)."""
    if setup.adaptive is not None:
        return _drive_gear_adaptive(setup, state, g, setup.adaptive)
    ref, K, sp = g.ref, len(g.ref), setup.spacing
    end = _EndTest(ref, setup.goal_tolerance, g.last)
    fixed = setup.fixed_distance
    ld_nominal = fixed if fixed is not None else setup.n_ahead * sp
    n_nom = int(math.ceil(ld_nominal / sp))
    window = n_nom + 10
    search = ReferenceSearch(ref, K, window + 1)
    xs, ys = search.xs, search.ys
    near_end = max(0, K - 1 - n_nom)
    speed = _Speed(setup, g, None)
    run = _Run(setup, state)
    step0, idx, reached = run.step, 0, False
    while run.step < setup.n_max:
        x, y = run.x, run.y
        # nearest reference sample, forward of the previous one
        idx = search.nearest(idx, min(K, idx + window + 1), x, y)
        if idx >= near_end and end(x, y):
            reached = True
            break
        v = speed((run.step - step0) * setup.dt, 0.0, 0.0)
        if fixed is None:
            j = min(idx + setup.n_ahead, K - 1)
        else:
            j = search.first_beyond(idx, x, y, fixed)
        run.drive(_steer_xy(x, y, run.yaw, xs[j], ys[j], g.direction, run.L), g.direction * v)
    if not reached:  # the last step may have ended at the end
        idx = search.nearest(idx, min(K, idx + window + 1), run.x, run.y)
        reached = idx >= near_end and end(run.x, run.y)
    run.close()
    return reached


def _drive_gear_adaptive(
    setup: DriveSetup, state: DriveState, g: GearReference, ad: AdaptiveLookahead
) -> bool:
    """:func:`drive_gear` with the adaptive rule ``ad``, up to the stop line."""
    robot, sp, dt = setup.robot, setup.spacing, setup.dt
    K = len(g.ref)
    scaled = ad.scaled(robot)
    ld_max = scaled.d_max
    n_nom = int(math.ceil(ld_max / sp))
    window = n_nom + 10
    # the reference and its continuation beyond the end (same first K samples)
    search = ReferenceSearch(g.extended(ld_max + sp, sp), K, window + 1)
    ex, ey = search.xs, search.ys
    curv_ahead = window_max(reference_curvature(g.ref), n_nom + 1)
    left_of = StopDistance(g.ref, g.tangent())
    speed = _Speed(setup, g, scaled)
    run = _Run(setup, state)
    step0, idx = run.step, 0
    reached = False
    while run.step < setup.n_max:
        x, y = run.x, run.y
        idx = search.nearest(idx, min(K, idx + window + 1), x, y)
        left = left_of(idx, x, y)
        if left <= STOP_TOLERANCE and idx >= K - 1 - n_nom:
            gx, gy = left_of.xs[-1], left_of.ys[-1]
            reached = (not g.last) or math.hypot(x - gx, y - gy) <= setup.goal_tolerance
            break
        v = min(speed((run.step - step0) * dt, curv_ahead[idx], max(left, 0.0)), left / dt)
        j = search.first_beyond(idx, x, y, scaled.stop_lookahead(v, left))
        run.drive(_steer_xy(x, y, run.yaw, ex[j], ey[j], g.direction, run.L), g.direction * v)
    run.close()
    return reached


def _first_beyond(ref: np.ndarray, idx: int, pose: np.ndarray, dist: float) -> int:
    """First reference sample from ``idx`` on at least ``dist`` [m] from the robot (else the
    last one)."""
    xs, ys = ref[:, 0].tolist(), ref[:, 1].tolist()
    return first_beyond(xs, ys, idx, float(pose[0]), float(pose[1]), dist)


class _EndTest:
    """Within ``tol`` [m] of the reference's end; before a cusp (not ``last``) also once the
    rear axle has passed the line through the cusp normal to the last chord."""

    def __init__(self, ref: np.ndarray, tol: float, last: bool) -> None:
        self.gx, self.gy = float(ref[-1, 0]), float(ref[-1, 1])
        self.end_dir = ref[-1] - ref[-2] if len(ref) > 1 else np.zeros(2)
        self.tol, self.last = tol, last
        self._u = np.empty(2)

    def __call__(self, x: float, y: float) -> bool:
        """For the rear axle at ``(x, y)`` [m]."""
        if math.hypot(x - self.gx, y - self.gy) < self.tol:
            return True
        if self.last:
            return False
        self._u[0], self._u[1] = x - self.gx, y - self.gy
        return float(np.dot(self._u, self.end_dir)) >= 0.0


def stop_at_cusp(setup: DriveSetup, state: DriveState, nxt: GearReference) -> None:
    """Stand still at a cusp: one control period at rest, more while a steering-rate limit
    turns the wheels toward the next gear's first pure-pursuit command."""
    state.stop_times.append(state.step * setup.dt)
    pose = state.pose
    ref = nxt.ref
    if setup.adaptive is not None:  # the target of the first step of the next gear
        hi = setup.adaptive.distances(setup.robot)[1]
        left = StopDistance(ref, nxt.tangent())(0, float(pose[0]), float(pose[1]))
        ref = nxt.extended(hi + setup.spacing, setup.spacing)
        ld = setup.adaptive.stop_lookahead(0.0, left, setup.robot)
    else:
        ld = setup.fixed_distance or setup.n_ahead * setup.spacing
    j = _first_beyond(ref, 0, pose, ld)
    cmd = setup.model.saturate(
        _steer_command(pose, ref[j], nxt.direction, setup.robot.wheelbase), 0.0, 1e9
    )
    for k in range(MAX_STOP_STEPS):
        if state.step >= setup.n_max or (k and abs(state.steer - cmd) <= 1e-9):
            break
        state.steer = setup.model.saturate(cmd, state.steer, setup.dt)
        state.advance(setup, 0.0, state.steer)
