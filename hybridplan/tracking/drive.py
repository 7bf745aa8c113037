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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..world.model import Robot
from .lookahead import AdaptiveLookahead, reference_curvature
from .vehicle import BicycleModel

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
    """The run so far (mutated by the loop): poses, commands, applied steering, step count."""

    pose: np.ndarray
    poses: list[np.ndarray] = field(default_factory=list)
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
    dx, dy = target - pose[:2]
    ld = math.hypot(dx, dy)
    if ld <= 1e-9:
        return 0.0
    heading = pose[2] if direction > 0 else pose[2] + math.pi
    alpha = math.atan2(dy, dx) - heading
    cmd = math.atan(2.0 * L * math.sin(alpha) / ld)
    return cmd if direction > 0 else -cmd


def _speed(setup: DriveSetup, g: GearReference, t_local: float, curv_ahead: float, left: float):
    """Speed magnitude [m/s] for the next step."""
    robot, dt = setup.robot, setup.dt
    if setup.profile is not None:
        prof_t, prof_s = setup.profile
        t0, t1 = g.window
        tp = t0 + t_local
        s0, s1 = np.interp([tp, min(tp + dt, t1)], prof_t, prof_s)
        v = (s1 - s0) / dt
        if tp + dt > t1:
            v = max(v, CREEP_FRACTION * robot.max_speed)
    else:
        v = g.v_limit
    if setup.adaptive is not None:
        radius = 1.0 / curv_ahead if curv_ahead > 0 else math.inf
        v = min(v, setup.adaptive.speed(g.v_limit, radius, left, robot))
    return v


def drive_gear(setup: DriveSetup, state: DriveState, g: GearReference) -> bool:
    """Drive one gear segment with pure pursuit until its end (the goal, within the tolerance;
    a cusp, within the tolerance or once passed) or the time-out. Returns True at the end.

    With the adaptive rule: until the robot is on the segment's stop line (see the module's
    docstring); True when it got there (at the goal: within the tolerance)."""
    if setup.adaptive is not None:
        return _drive_gear_adaptive(setup, state, g, setup.adaptive)
    ref, K, sp = g.ref, len(g.ref), setup.spacing
    L = setup.robot.wheelbase
    goal = ref[-1]
    end_dir = ref[-1] - ref[-2] if K > 1 else np.zeros(2)
    if setup.adaptive is not None:
        ld_nominal = setup.adaptive.distances(setup.robot)[1]
        curv = reference_curvature(ref)
    else:
        fixed = setup.fixed_distance
        ld_nominal = fixed if fixed is not None else setup.n_ahead * sp
    n_nom = int(math.ceil(ld_nominal / sp))
    window = n_nom + 10
    near_end = max(0, K - 1 - n_nom)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    step0 = state.step
    idx = 0
    reached = False
    while state.step < setup.n_max:
        pose = state.pose
        # nearest reference sample, forward of the previous one
        hi = min(K, idx + window + 1)
        idx = idx + int(np.argmin(np.sum((ref[idx:hi] - pose[:2]) ** 2, axis=1)))
        if idx >= near_end and _at_end(pose, goal, end_dir, setup.goal_tolerance, g.last):
            reached = True
            break
        t_local = (state.step - step0) * setup.dt
        if setup.adaptive is not None:
            c_ahead = float(curv[idx : idx + n_nom + 1].max())
            v = _speed(setup, g, t_local, c_ahead, float(arc[-1] - arc[idx]))
            j = _first_beyond(ref, idx, pose, setup.adaptive.distance(v, setup.robot))
        else:
            v = _speed(setup, g, t_local, 0.0, 0.0)
            if setup.fixed_distance is None:
                j = min(idx + setup.n_ahead, K - 1)
            else:
                j = _first_beyond(ref, idx, pose, setup.fixed_distance)
        cmd = _steer_command(pose, ref[j], g.direction, L)
        state.steer = setup.model.saturate(cmd, state.steer, setup.dt)
        state.advance(setup, g.direction * v, state.steer)
    if not reached:  # the last step may have ended at the end
        pose = state.pose
        idx += int(np.argmin(np.sum((ref[idx : min(K, idx + window + 1)] - pose[:2]) ** 2, 1)))
        reached = idx >= near_end and _at_end(pose, goal, end_dir, setup.goal_tolerance, g.last)
    return reached


def _distance_left(g: GearReference, arc: np.ndarray, idx: int, pose: np.ndarray) -> float:
    """Distance [m] along the path from the robot's projection to the segment's end
    (negative once past the stop line); on the last reference interval, to the stop line."""
    ref, K = g.ref, len(g.ref)
    if idx >= K - 2:
        return -float(np.dot(pose[:2] - ref[-1], g.tangent()))
    d = ref[idx + 1] - ref[idx]
    along = float(np.dot(pose[:2] - ref[idx], d)) / max(float(np.linalg.norm(d)), 1e-300)
    return float(arc[-1] - arc[idx]) - along


def _drive_gear_adaptive(
    setup: DriveSetup, state: DriveState, g: GearReference, ad: AdaptiveLookahead
) -> bool:
    """:func:`drive_gear` with the adaptive rule ``ad``, up to the stop line."""
    robot, sp = setup.robot, setup.spacing
    ref, K = g.ref, len(g.ref)
    ld_max = ad.distances(robot)[1]
    ext = g.extended(ld_max + sp, sp)
    curv = reference_curvature(ref)
    n_nom = int(math.ceil(ld_max / sp))
    window = n_nom + 10
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    step0, idx = state.step, 0
    while state.step < setup.n_max:
        pose = state.pose
        hi = min(K, idx + window + 1)
        idx = idx + int(np.argmin(np.sum((ref[idx:hi] - pose[:2]) ** 2, axis=1)))
        left = _distance_left(g, arc, idx, pose)
        if left <= STOP_TOLERANCE and idx >= K - 1 - n_nom:
            return (not g.last) or math.hypot(*(pose[:2] - ref[-1])) <= setup.goal_tolerance
        t_local = (state.step - step0) * setup.dt
        c_ahead = float(curv[idx : idx + n_nom + 1].max())
        v = min(_speed(setup, g, t_local, c_ahead, max(left, 0.0)), left / setup.dt)
        j = _first_beyond(ext, idx, pose, ad.stop_lookahead(v, left, robot))
        cmd = _steer_command(pose, ext[j], g.direction, robot.wheelbase)
        state.steer = setup.model.saturate(cmd, state.steer, setup.dt)
        state.advance(setup, g.direction * v, state.steer)
    return False


def _first_beyond(ref: np.ndarray, idx: int, pose: np.ndarray, dist: float, n: int = 64) -> int:
    """First reference sample from ``idx`` on at least ``dist`` [m] from the robot (else the
    last one). The next ``n`` samples are searched first, then the rest (same answer)."""
    for lo, hi in ((idx, min(len(ref), idx + n)), (min(len(ref), idx + n), len(ref))):
        if lo >= hi:
            continue
        far = np.flatnonzero(np.linalg.norm(ref[lo:hi] - pose[:2], axis=1) >= dist)
        if len(far):
            return lo + int(far[0])
    return len(ref) - 1


def _at_end(pose, goal, end_dir, tol: float, last: bool) -> bool:
    """Within ``tol`` [m] of ``goal``; before a cusp (not ``last``) also once the rear axle
    has passed the line through the cusp normal to the path."""
    if math.hypot(*(pose[:2] - goal)) < tol:
        return True
    return (not last) and float(np.dot(pose[:2] - goal, end_dir)) >= 0.0


def stop_at_cusp(setup: DriveSetup, state: DriveState, nxt: GearReference) -> None:
    """Stand still at a cusp: one control period at rest, more while a steering-rate limit
    turns the wheels toward the next gear's first pure-pursuit command."""
    state.stop_times.append(state.step * setup.dt)
    pose = state.pose
    ref = nxt.ref
    if setup.adaptive is not None:  # the target of the first step of the next gear
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
        hi = setup.adaptive.distances(setup.robot)[1]
        ref = nxt.extended(hi + setup.spacing, setup.spacing)
        ld = setup.adaptive.stop_lookahead(0.0, _distance_left(nxt, arc, 0, pose), setup.robot)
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
