"""The timed path: :func:`time_parameterize` (TOPPRA driver) and its result, :class:`Trajectory`.

:func:`time_parameterize` builds the path adapter and grid
(:mod:`hybridplan.timing.paths`), the bounds and toppra constraints
(:mod:`hybridplan.timing.constraints`), runs TOPPRA, then samples the constant-acceleration
profile uniformly in time, checks every limit on the grid (:attr:`Trajectory.limit_ratios`)
and lists where the path itself is too curved for the robot
(:attr:`Trajectory.curvature_violations`).

A polyline turns by a finite angle at each vertex (infinite curvature): an Ackermann robot can
follow it neither at speed nor by stopping (it cannot turn in place). By default
(``corners="arc"``) each corner is timed as a minimum-radius arc; with ``corners="stop"`` the
robot comes to rest at each vertex (the differential-drive reading). In both cases every
corner is reported in :attr:`Trajectory.curvature_violations` with ``kappa = +-inf``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from ..curves import BezierCurve, Polyline, split_gears
from ..errors import TimingError
from ..samples import peak_abs, peak_rate
from ..world.model import Robot
from .constraints import Limits, accel_coefficients, refine_grid, toppra_constraints, x_limits
from .paths import BezierPath, _cross, gridpoints, interval_segments, toppra_path

__all__ = [
    "Trajectory",
    "time_parameterize",
    "grid_intervals",
    "turn_intervals",
    "GRID_BUDGET",
    "GRID_TURN",
    "MIN_PER_SEGMENT",
]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed path, sampled uniformly in time.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], from 0 to ``duration``.
    x, y : numpy.ndarray
        Position of the reference point (rear axle) [m].
    yaw : numpy.ndarray
        Body heading [rad], unwrapped (continuous): the path tangent's angle, turned by pi on
        reverse segments.
    v : numpy.ndarray
        Signed speed [m/s]: the norm of the velocity, negative in reverse.
    kappa : numpy.ndarray
        Signed path curvature [1/m] in the direction of travel (0 on a polyline's straight
        pieces); the bicycle model's steering angle is ``atan(L kappa)`` forward and
        ``-atan(L kappa)`` in reverse.
    s : numpy.ndarray
        Curve parameter at each sample (``curve(s)`` gives ``x, y``).
    duration : float
        Total time [s].
    curvature_violations : list of (float, float)
        ``(s, kappa)``: where the path's curvature exceeds ``robot.kappa_max``, sorted by
        ``s``: the peak of each offending Bezier segment, and with ``kappa = +-inf`` each
        polyline corner and each Bezier joint where the tangent direction jumps (not C1;
        the timing does not slow down there).
    limit_ratios : dict
        Largest value / limit on the TOPPRA grid for ``"speed"``, ``"lat_accel"``, ``"accel"``,
        ``"steering_rate"`` (within segments) and ``"steering_jump"`` (joint blends); only the
        limits the robot gives. Values up to 1 (plus round-off) mean the limit holds. With
        reverse segments ``"speed"`` is taken against each gear's own limit and
        ``"reverse_speed"`` is the largest reverse speed over ``robot.reverse_speed_limit``.
    solve_time : float
        Wall time [s] of grid refinement, constraint set-up and TOPPRA (not the import of
        toppra, ~0.5 to 1 s on first use, nor the sampling of the arrays).
    n_gridpoints : int
        Number of TOPPRA gridpoints (all gear segments).
    cusp_times : tuple of float
        Times [s] at which the robot is at rest at a cusp and switches gear (empty for a
        forward-only path).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    kappa: np.ndarray
    s: np.ndarray
    duration: float
    curvature_violations: list[tuple[float, float]] = field(default_factory=list)
    limit_ratios: dict[str, float] = field(default_factory=dict)
    solve_time: float = 0.0
    n_gridpoints: int = 0
    cusp_times: tuple[float, ...] = ()

    def speed_at_time(self, t: float | np.ndarray) -> np.ndarray:
        """Signed speed [m/s] at time(s) ``t`` [s] (linear interpolation; 0 outside)."""
        return np.interp(t, self.t, self.v, left=0.0, right=0.0)

    def to_dict(self) -> dict:
        """The summary that ``result.json`` keeps (the samples go to its companion file,
        :data:`ARRAYS`; ``docs/results.md``).

        Returns
        -------
        dict
            ``duration`` [s], ``samples`` (count), ``sample_period`` [s], ``peak_speed``
            [m/s] (largest ``|v|``), ``peak_accel`` [m/s^2] (largest ``|dv/dt|`` between
            samples), ``peak_curvature`` [1/m] (largest finite ``|kappa|``),
            ``limit_ratios``, ``curvature_violations`` (``[s, kappa]`` pairs),
            ``n_gridpoints``, ``cusp_times`` [s] and ``seconds``, the wall time of the timing
            :attr:`solve_time` [s].
        """
        return {
            "duration": self.duration,
            "samples": len(self.t),
            "sample_period": float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0,
            "peak_speed": peak_abs(self.v),
            "peak_accel": peak_rate(self.v, self.t),
            "peak_curvature": peak_abs(self.kappa),
            "limit_ratios": dict(self.limit_ratios),
            "curvature_violations": [[s, k] for s, k in self.curvature_violations],
            "n_gridpoints": self.n_gridpoints,
            "cusp_times": list(self.cusp_times),
            "seconds": self.solve_time,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """The samples :data:`ARRAYS` by name (what the companion file of ``result.json``
        holds); times [s], positions [m], angles [rad], speeds [m/s], curvatures [1/m]."""
        return {k: getattr(self, k) for k in ARRAYS}


#: The sampled arrays of a :class:`Trajectory`, in the order of its fields.
ARRAYS = ("t", "x", "y", "yaw", "v", "kappa", "s")


#: Gridpoints of a long path's TOPPRA grid before refinement (see :func:`grid_intervals`).
GRID_BUDGET = 8000
#: Fewest grid intervals per segment of a long path.
MIN_PER_SEGMENT = 4


def grid_intervals(n_segments: int) -> int:
    """Default TOPPRA grid intervals per segment for a path of ``n_segments`` segments: 20 up
    to ``GRID_BUDGET / 20`` (400) segments, then ``GRID_BUDGET // n_segments``, at least
    :data:`MIN_PER_SEGMENT`.

    Measured on slaloms (300 gates, 2 407 segments; 1000 gates, 8 009): 6 intervals instead of
    20 give a trajectory 0.023 % / 0.016 % longer in time (the limits hold between gridpoints
    with either grid: :mod:`.constraints`) in a third of the time (0.96 -> 0.31 s, 3.5 ->
    1.1 s); 4 intervals, +0.049 % at 300 gates, in half the time of 6 (0.52 -> 0.24 s, one
    run). Paths of up to 400 segments keep the 20 intervals exactly, and up to 1 333 get at
    least 6.
    """
    return int(min(20, max(MIN_PER_SEGMENT, GRID_BUDGET // max(1, int(n_segments)))))


#: Turning [rad] of a Bezier segment's control polygon per TOPPRA grid interval of the default
#: grid (:func:`turn_intervals`).
GRID_TURN = 0.005


def turn_intervals(curve: BezierCurve, n_max: int) -> np.ndarray:
    """Default TOPPRA grid intervals of each segment of ``curve``: one per :data:`GRID_TURN`
    of the turning of its control polygon (the sum of the angles between consecutive legs,
    which bounds the turning of the segment's tangent), between :data:`MIN_PER_SEGMENT` and
    ``n_max`` (at most ``n_max``); the first and the last segment get ``n_max``.

    Where a segment hardly turns, its speed bound is nearly constant and a few intervals hold
    it as well as many (the constant-acceleration parameterisation between gridpoints is
    exact for an acceleration-limited run); the intervals go where the curvature changes.
    Measured against 20 intervals per segment everywhere on the curves of 30 random-heading
    worlds and the bundled ones, same run: TOPPRA's stage in 0.66 of the time (601 -> 358
    gridpoints, median), durations +0.001 % median, +0.154 % at most; uniform 10 intervals:
    0.59 of the time, +0.167 % median, +0.406 % at most. The limits hold between gridpoints
    on any grid (:mod:`.constraints`).
    """
    P = np.asarray(curve.control_points, dtype=float)
    legs = np.diff(P, axis=1)  # (S, degree, 2)
    a, b = legs[:, :-1], legs[:, 1:]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = np.einsum("...i,...i->...", a, b)
    turn = np.abs(np.arctan2(cross, dot)).sum(axis=1)
    lo = min(MIN_PER_SEGMENT, int(n_max))
    counts = np.clip(np.ceil(turn / GRID_TURN), lo, int(n_max)).astype(int)
    # the first and the last segment keep ``n_max``: without an acceleration limit the robot
    # leaves (and comes to) rest within the first (last) grid interval
    counts[[0, -1]] = int(n_max)
    return counts


def time_parameterize(
    curve: BezierCurve | Polyline,
    robot: Robot,
    n_per_segment: int | None = None,
    dt: float = 0.01,
    corners: Literal["arc", "stop"] = "arc",
    blend_length: float | None = None,
) -> Trajectory:
    """Time-optimal speed profile along ``curve`` under ``robot``'s limits (TOPPRA).

    The robot starts and ends at rest. A curve with reverse segments (``curve.directions``) is
    split at its cusps and each gear segment is timed on its own: the robot comes to rest at
    every cusp, reverse segments are held to ``robot.reverse_speed_limit``, the returned ``v``
    is negative in reverse and ``yaw`` is the body heading (tangent turned by pi in reverse),
    on one time axis. A forward-only curve is timed in one run, as before.

    The limits used are ``robot.max_speed`` (on the norm of the velocity) and, when given,
    ``max_accel`` (longitudinal), ``max_lat_accel`` and ``max_steering_rate``. A gear run
    shorter than 5 cm (``short.SHORT_RUN``), where TOPPRA reports "not controllable", is
    timed by a closed-form rest-to-rest profile under the same limits. The
    steering-angle limit is geometric: where the curvature exceeds ``robot.kappa_max`` it is
    reported in ``curvature_violations``, not fixed.

    Parameters
    ----------
    curve : BezierCurve or Polyline
        The path; a polyline is timed by arc length.
    robot : Robot
    n_per_segment : int, optional
        TOPPRA grid intervals per segment (>= 1); the grid is aligned with the joints (and
        refined where the bounds vary). Default: for a Bezier curve, per segment one interval
        per :data:`GRID_TURN` of turning, at least :data:`MIN_PER_SEGMENT`
        (:func:`turn_intervals`), and at most 20 for up to :data:`GRID_BUDGET` / 20 segments,
        then ``GRID_BUDGET // segments`` but at least :data:`MIN_PER_SEGMENT`
        (:func:`grid_intervals`), so that TOPPRA's cost grows with the path's length, not 20
        times it; for a polyline, the latter count on every piece.
    dt : float
        Sampling period of the returned arrays [s].
    corners : {"arc", "stop"}
        Polyline corners: a minimum-radius arc (default) or a stop at each vertex.
    blend_length : float, optional
        Travel [m] over which a steering jump (curvature jump at a joint, or entering a
        polyline corner arc) is spread when ``max_steering_rate`` is given; default the
        wheelbase.

    Returns
    -------
    Trajectory

    Raises
    ------
    TimingError
        On invalid parameters, when TOPPRA finds no parameterisation, or when the curve has
        reverse segments and the robot may not reverse (``robot.reverse`` false).

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> res = hp.solve(world, route="graph", track=False)
    >>> trajectory = hp.time_parameterize(res.curve, world.robot)
    >>> round(trajectory.duration, 2), trajectory.t.shape == trajectory.v.shape
    (14.73, True)
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise TimingError(f"dt must be a positive number of seconds, got {dt}")
    if corners not in ("arc", "stop"):
        raise TimingError(f"corners must be 'arc' or 'stop', got {corners!r}")
    blend = robot.wheelbase if blend_length is None else float(blend_length)
    if not blend > 0:
        raise TimingError(f"blend_length must be > 0 [m], got {blend_length}")
    if not isinstance(curve, (BezierCurve, Polyline)):
        toppra_path(curve)  # raises the TimingError that names the type
    adaptive = n_per_segment is None
    if adaptive:
        n_per_segment = grid_intervals(curve.n_segments)
    pieces = split_gears(curve)
    if len(pieces) == 1 and pieces[0].direction > 0:
        return _time_run(curve, robot, n_per_segment, dt, corners, blend, adaptive)
    if not robot.reverse:
        raise TimingError(
            f"the path has {len(pieces) - 1} cusp(s) / reverse segments but the robot may not"
            " reverse (robot.reverse: false)"
        )
    from .gearing import join_runs

    runs = []
    for pc in pieces:
        r = robot if pc.direction > 0 else replace(robot, max_speed=robot.reverse_speed_limit)
        runs.append(_time_run(pc.curve, r, n_per_segment, dt, corners, blend, adaptive))
    return join_runs(runs, pieces)


def _time_run(
    curve, robot: Robot, n_per_segment: int, dt: float, corners: str, blend: float,
    adaptive: bool = False,
):  # fmt: skip
    """One TOPPRA run over the whole of ``curve``, from rest to rest (one gear); a run shorter
    than :data:`~.short.SHORT_RUN` is timed in closed form (:mod:`~.short`). With
    ``adaptive``, a Bezier curve's grid has :func:`turn_intervals` (at most
    ``n_per_segment``) per segment."""
    path = toppra_path(curve)
    from .short import SHORT_RUN, time_short_run

    if curve.length < SHORT_RUN:
        return time_short_run(curve, robot, n_per_segment, dt, corners, blend)
    try:
        from .loader import import_toppra

        ta = import_toppra().algorithm
    except ImportError as e:  # pragma: no cover - toppra is a dependency
        raise TimingError(f"toppra is not importable: {e}") from e
    t0 = time.perf_counter()
    counts = n_per_segment
    if adaptive and isinstance(curve, BezierCurve):
        counts = turn_intervals(curve, n_per_segment)
    grid = refine_grid(path, gridpoints(path, counts), robot)
    seg = interval_segments(path, grid)
    lim = x_limits(path, grid, seg, robot, corners, blend)
    accel = accel_coefficients(path, grid, seg)
    try:
        constraints = toppra_constraints(
            lim.x_upper, accel if robot.max_accel is not None else None, robot.max_accel
        )
        instance = ta.TOPPRA(
            constraints,
            path,
            gridpoints=grid,
            solver_wrapper="seidel",
            parametrizer="ParametrizeConstAccel",
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            out = instance.compute_trajectory(0.0, 0.0)
    except TimingError:
        raise
    except Exception as e:  # toppra raises assorted types; none may leak
        raise TimingError(f"TOPPRA failed on a {len(grid)}-point grid: {e}") from e
    if out is None:
        code = instance.problem_data.return_code
        raise TimingError(
            f"TOPPRA found no time-parameterisation (return code {code}) on a {len(grid)}-point"
            " grid; the limits may be inconsistent, e.g. a zero speed bound along an interval"
        )
    sd = np.asarray(instance.problem_data.sd_vec, dtype=float)
    solve_time = time.perf_counter() - t0
    if np.any(sd[:-1] + sd[1:] <= 0):
        i = int(np.flatnonzero(sd[:-1] + sd[1:] <= 0)[0])
        raise TimingError(
            f"the robot would have to stay at rest on the interval s in [{grid[i]:.4g}, "
            f"{grid[i + 1]:.4g}] (zero speed bound at both ends): no finite duration"
        )
    ratios = _limit_ratios(path, grid, seg, sd, robot, lim, accel)
    return _sample(path, curve, grid, sd, dt, robot, ratios, solve_time)


def _limit_ratios(path, grid, seg, sd, robot: Robot, lim: Limits, accel) -> dict[str, float]:
    """Largest value / limit on the grid (both one-sided values at joints)."""
    A, B, d = accel
    x = sd**2
    xe = np.stack([x[:-1], x[1:]], axis=1)  # (N, 2) at interval ends
    speed = A * np.sqrt(xe)
    ratios = {"speed": float(speed.max() / robot.max_speed)}
    ends = np.stack([grid[:-1], grid[1:]], axis=1)
    d1 = path.eval_in_segment(ends, seg[:, None], 1)
    d2 = path.eval_in_segment(ends, seg[:, None], 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        kap = np.nan_to_num(_cross(d1, d2) / A**3)
    if lim.corner_kappa is not None:
        kap = np.maximum(np.abs(kap), lim.corner_kappa[:, None])
    if robot.max_lat_accel is not None:
        ratios["lat_accel"] = float((speed**2 * np.abs(kap)).max() / robot.max_lat_accel)
    if robot.max_accel is not None:
        u = (x[1:] - x[:-1]) / (2.0 * d)
        a_t = A * u[:, None] + B * xe
        ratios["accel"] = float(np.abs(a_t).max() / robot.max_accel)
    if robot.max_steering_rate is not None:
        dt_i = 2.0 * d / (sd[:-1] + sd[1:])
        delta = np.arctan(robot.wheelbase * kap)
        if isinstance(path, BezierPath):
            rate = np.abs(delta[:, 1] - delta[:, 0]) / dt_i
            ratios["steering_rate"] = float(rate.max() / robot.max_steering_rate)
        jump = 0.0
        for mask, j, blend in lim.zones:
            v_zone = float(speed[mask].max())
            jump = max(jump, j * v_zone / (robot.max_steering_rate * blend))
        ratios["steering_jump"] = jump
    return ratios


def _heading_jumps(P: np.ndarray) -> list[tuple[float, float]]:
    """Joints where the tangent direction jumps (a curve that is not C1): ``(s, +-inf)``."""
    scale = max(float(np.abs(P).max()), 1.0) * 1e-12

    def first(*vs: np.ndarray) -> np.ndarray | None:
        return next((v for v in vs if np.linalg.norm(v) > scale), None)

    out = []
    prev = None  # end tangent of the last segment of non-zero length
    for i, Q in enumerate(P):
        start, end = first(Q[1] - Q[0], Q[-1] - Q[0]), first(Q[-1] - Q[-2], Q[-1] - Q[0])
        if start is None or end is None:
            continue
        if prev is not None:
            ang = math.atan2(float(_cross(prev, start)), float(np.dot(prev, start)))
            if abs(ang) > 1e-6:
                out.append((float(i), math.copysign(math.inf, ang)))
        prev = end
    return out


def _peak_params(P: np.ndarray) -> np.ndarray:
    """Local parameter of each segment's curvature peak: exact for quadratic segments (where
    the hodograph is shortest); for degree n the largest of 257 samples."""
    if P.shape[1] != 3:
        from ..curves import bezier_points

        t = np.broadcast_to(np.linspace(0.0, 1.0, 257), (len(P), 257))
        d1, d2 = bezier_points(P[:, None], t, 1), bezier_points(P[:, None], t, 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.abs(_cross(d1, d2)) / np.linalg.norm(d1, axis=-1) ** 3
        return t[0][np.argmax(np.where(np.isnan(k), np.inf, k), axis=1)]
    a = P[:, 1] - P[:, 0]
    dd = P[:, 2] - 2 * P[:, 1] + P[:, 0]
    den = np.einsum("ij,ij->i", dd, dd)
    with np.errstate(divide="ignore", invalid="ignore"):
        tpk = np.where(den > 1e-300, -np.einsum("ij,ij->i", a, dd) / den, 0.0)
    return np.clip(tpk, 0.0, 1.0)


def _curvature_violations(path, curve, robot: Robot) -> list[tuple[float, float]]:
    kmax = robot.kappa_max
    out: list[tuple[float, float]] = []
    if isinstance(path, BezierPath):
        P = curve.control_points
        s_pk = np.arange(len(P)) + _peak_params(P)
        d1 = path.eval_in_segment(s_pk, np.arange(len(P)), 1)
        d2 = path.eval_in_segment(s_pk, np.arange(len(P)), 2)
        n = np.linalg.norm(d1, axis=1)
        c = _cross(d1, d2)
        with np.errstate(divide="ignore", invalid="ignore"):
            k_pk = np.where(n > 0, c / n**3, np.sign(c) * np.inf)
        for s, k in zip(s_pk, k_pk, strict=True):
            if abs(k) > kmax * (1 + 1e-9):
                out.append((float(s), float(k)))
        out.extend(_heading_jumps(P))
        out.sort()
    else:
        idx = path._index[1:-1]
        for s, th in zip(idx, path.turn_angles, strict=True):
            if abs(th) >= 1e-9:
                out.append((float(s), math.copysign(math.inf, th)))
    return out


def _heading(path, s, seg, d1, n) -> np.ndarray:
    """Tangent angle [rad]; where ``|p'|`` (nearly) vanishes, the direction of a short chord
    inside the segment (the limit direction); on a zero-length piece, the previous heading."""
    yaw = np.arctan2(d1[:, 1], d1[:, 0])
    small = n <= 1e-7 * max(float(n.max()), 1e-300)
    if not small.any():
        return yaw
    if isinstance(path, BezierPath):
        lo = np.maximum(s[small] - 1e-4, seg[small])
        hi = np.minimum(s[small] + 1e-4, seg[small] + 1)
        ch = path.eval_in_segment(hi, seg[small], 0) - path.eval_in_segment(lo, seg[small], 0)
        yaw[small] = np.arctan2(ch[:, 1], ch[:, 0])
        nc = np.linalg.norm(ch, axis=1)
        still = np.zeros(len(n), dtype=bool)
        still[np.flatnonzero(small)[nc <= 1e-12 * max(float(n.max()), 1e-300)]] = True
    else:
        still = small
    if still.any() and not still.all():
        idx = np.arange(len(n))
        last = np.maximum.accumulate(np.where(still, 0, idx))
        first = int(np.flatnonzero(~still)[0])
        yaw = yaw[np.where(still & (idx < first), first, last)]
    return yaw


def path_states(path, s: np.ndarray, seg: np.ndarray):
    """Position ``(K, 2)`` [m], first derivative ``(K, 2)``, its norm ``(K,)`` and the signed
    curvature ``(K,)`` [1/m] of ``path`` at parameters ``s`` in segments ``seg``."""
    p = path.eval_in_segment(s, seg, 0)
    d1 = path.eval_in_segment(s, seg, 1)
    d2 = path.eval_in_segment(s, seg, 2)
    n = np.linalg.norm(d1, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.nan_to_num(_cross(d1, d2) / n**3, nan=0.0)
    return p, d1, n, kappa


def _sample(path, curve, grid, sd, dt, robot, ratios, solve_time) -> Trajectory:
    x = sd**2
    d = np.diff(grid)
    u = (x[1:] - x[:-1]) / (2.0 * d)
    ts = np.concatenate([[0.0], np.cumsum(2.0 * d / (sd[:-1] + sd[1:]))])
    T = float(ts[-1])
    t = np.arange(0.0, T, dt)
    if T - t[-1] > 1e-9 * max(T, 1.0):
        t = np.append(t, T)
    else:
        t[-1] = T
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(d) - 1)
    tau = t - ts[i]
    sdot = np.maximum(sd[i] + u[i] * tau, 0.0)
    s = np.clip(grid[i] + sd[i] * tau + 0.5 * u[i] * tau**2, grid[i], grid[i + 1])
    seg = interval_segments(path, grid)[i]
    p, d1, n, kappa = path_states(path, s, seg)
    yaw = np.unwrap(_heading(path, s, seg, d1, n))
    return Trajectory(
        t=t,
        x=p[:, 0].copy(),
        y=p[:, 1].copy(),
        yaw=yaw,
        v=n * sdot,
        kappa=kappa,
        s=path.to_curve_param(s),
        duration=T,
        curvature_violations=_curvature_violations(path, curve, robot),
        limit_ratios=ratios,
        solve_time=solve_time,
        n_gridpoints=len(grid),
    )
