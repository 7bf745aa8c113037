"""A closed-form rest-to-rest timing for a gear run too short for TOPPRA.

TOPPRA works on ``x = sdot^2`` over the curve's own parameter; on a run of a few millimetres
(a Bezier segment of 1 to 2 mm has ``|p'|`` of that order, so ``x`` bounds near ``1e5``) its
solver reports "not controllable" once the acceleration limit is on (measured: every run of
up to 17 mm failed, from 35 mm on they were timed). Such a run is timed here instead, under
the same limits: the bounds on ``x`` at the TOPPRA gridpoints (speed norm, lateral
acceleration, steering rate, steering-jump zones: :func:`~.constraints.x_limits`) give the
largest speed allowed anywhere on the run, ``v_cap``; the robot accelerates at ``max_accel``
from rest, cruises at ``min(v_cap, sqrt(max_accel * length))`` if it gets there, and brakes
at ``max_accel`` to rest at the end (a triangle or a trapezoid in time; without an
acceleration limit it drives the run at ``v_cap``). Every limit holds by construction:
the speed is never above a bound of any point of the run, and the acceleration is
``+-max_accel`` or 0.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..curves import BezierCurve, Polyline
from ..errors import TimingError
from ..world.model import Robot
from .constraints import x_limits
from .paths import BezierPath, _cross, gridpoints, interval_lengths, interval_segments, toppra_path
from .trajectory import Trajectory, _curvature_violations, _heading, path_states

__all__ = ["SHORT_RUN", "time_short_run"]

#: Gear runs shorter than this [m] are timed in closed form rather than by TOPPRA.
SHORT_RUN = 0.05


def _profile(length: float, v_cap: float, a: float | None):
    """Peak speed [m/s], duration [s] and ``t -> (distance [m], speed [m/s])`` of the
    rest-to-rest profile over ``length`` [m]."""
    if a is None:
        T = length / v_cap
        return v_cap, T, lambda t: (np.clip(t, 0.0, T) * v_cap, np.full(np.shape(t), v_cap))
    vp = min(v_cap, math.sqrt(a * length))
    ta = vp / a
    tc = max(length - vp * ta, 0.0) / vp
    T = 2.0 * ta + tc

    def at(t):
        t = np.clip(np.asarray(t, dtype=float), 0.0, T)
        up, down = np.minimum(t, ta), np.clip(t - ta - tc, 0.0, ta)
        cruise = np.clip(t - ta, 0.0, tc)
        dist = 0.5 * a * up**2 + vp * cruise + vp * down - 0.5 * a * down**2
        speed = np.where(t < ta, a * t, np.where(t <= ta + tc, vp, vp - a * down))
        return np.minimum(dist, length), np.maximum(speed, 0.0)

    return vp, T, at


def time_short_run(
    curve: BezierCurve | Polyline,
    robot: Robot,
    n_per_segment: int,
    dt: float,
    corners: str,
    blend: float,
) -> Trajectory:
    """Time a short run from rest to rest in closed form (see the module's docstring).

    Parameters
    ----------
    curve : BezierCurve or Polyline
        One gear run, parametrised in the direction of travel.
    robot : Robot
        Its limits (for a reverse run: ``max_speed`` already the reverse speed limit).
    n_per_segment, dt, corners, blend
        As in :func:`~.trajectory.time_parameterize`: grid intervals per segment, sampling
        period [s], polyline corner handling, steering-jump blend length [m].

    Returns
    -------
    Trajectory
        ``n_gridpoints`` 0 (no TOPPRA run); ``limit_ratios`` from the profile itself.

    Raises
    ------
    TimingError
        When a bound on the run is zero (the robot would have to stay at rest) or the run has
        zero length.
    """
    t0 = time.perf_counter()
    path = toppra_path(curve)
    grid = gridpoints(path, n_per_segment)
    seg = interval_segments(path, grid)
    lim = x_limits(path, grid, seg, robot, corners, blend)
    ends = np.stack([grid[:-1], grid[1:]], axis=1)
    d1 = path.eval_in_segment(ends, seg[:, None], 1)
    d2 = path.eval_in_segment(ends, seg[:, None], 2)
    n = np.linalg.norm(d1, axis=-1)  # (N, 2): |p'| at both ends of each interval
    xe = np.stack([lim.x_upper[:-1], lim.x_upper[1:]], axis=1)
    v_cap = min(float(np.min(np.sqrt(xe) * n)), robot.max_speed)
    length = float(interval_lengths(path, grid, seg).sum())
    if not (v_cap > 0 and length > 0):
        raise TimingError(
            f"a {length:.3g} m gear run has a zero speed bound (v_cap {v_cap:.3g} m/s): the"
            " robot would have to stay at rest on it"
        )
    vp, T, at = _profile(length, v_cap, robot.max_accel)
    with np.errstate(divide="ignore", invalid="ignore"):
        kap = np.nan_to_num(_cross(d1, d2) / n**3)
    if lim.corner_kappa is not None:
        kap = np.maximum(np.abs(kap), lim.corner_kappa[:, None])
    ratios = {"speed": vp / robot.max_speed}
    if robot.max_lat_accel is not None:
        ratios["lat_accel"] = float(vp**2 * np.abs(kap).max() / robot.max_lat_accel)
    if robot.max_accel is not None:
        ratios["accel"] = 1.0
    if robot.max_steering_rate is not None:
        delta = np.arctan(robot.wheelbase * kap)
        if isinstance(path, BezierPath):
            dist = interval_lengths(path, grid, seg)
            rate = np.abs(delta[:, 1] - delta[:, 0]) * vp / np.maximum(dist, 1e-300)
            ratios["steering_rate"] = float(rate.max() / robot.max_steering_rate)
        ratios["steering_jump"] = max(
            (j * vp / (robot.max_steering_rate * b) for _, j, b in lim.zones), default=0.0
        )
    solve_time = time.perf_counter() - t0
    return _sample(path, curve, robot, (T, at), dt, ratios, solve_time)


def _sample(path, curve, robot: Robot, profile, dt: float, ratios, solve_time) -> Trajectory:
    """The profile sampled every ``dt`` [s] (and at its end), as a :class:`Trajectory`."""
    T, at = profile
    t = np.arange(0.0, T, dt)
    if T - t[-1] > 1e-9 * max(T, 1.0):
        t = np.append(t, T)
    else:
        t[-1] = T
    dist, speed = at(t)
    # arc length -> path parameter on a dense table (64 chords per segment or piece)
    lo, hi = (float(v) for v in path.path_interval)
    n_pieces = max(len(path.breakpoints) - 1, 1)
    s_tab = np.linspace(lo, hi, 64 * n_pieces + 1)
    pts = path(s_tab)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    arc *= float(dist[-1]) / max(float(arc[-1]), 1e-300)
    keep = np.concatenate([[True], np.diff(arc) > 0])
    s = np.interp(dist, arc[keep], s_tab[keep])
    if isinstance(path, BezierPath):
        seg = np.clip(np.floor(s).astype(int), 0, curve.n_segments - 1)
    else:
        seg = path.segment_of(s)
    p, d1, n, kappa = path_states(path, s, seg)
    return Trajectory(
        t=t,
        x=p[:, 0].copy(),
        y=p[:, 1].copy(),
        yaw=np.unwrap(_heading(path, s, seg, d1, n)),
        v=speed,
        kappa=kappa,
        s=path.to_curve_param(s),
        duration=float(T),
        curvature_violations=_curvature_violations(path, curve, robot),
        limit_ratios=ratios,
        solve_time=solve_time,
        n_gridpoints=0,
    )
