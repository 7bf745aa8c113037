"""Tests of hybridplan.timing: TOPPRA path adapter, limits on a fine time grid, known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridplan.curves import BezierCurve, Polyline
from hybridplan.errors import TimingError
from hybridplan.timing import (
    BezierPath,
    PolylinePath,
    Trajectory,
    gridpoints,
    time_parameterize,
    toppra_path,
)
from hybridplan.world.model import Robot

# --------------------------------------------------------------------------- canonical curves


def straight_pwb(start=(0.0, 0.0), end=(10.0, 0.0), M=5) -> BezierCurve:
    """A straight line as M evenly parametrised quadratic segments (|p'| constant)."""
    pts = np.linspace(start, end, 2 * M + 1)
    return BezierCurve(np.stack([pts[0:-1:2], pts[1::2], pts[2::2]], axis=1))


def arc_pwb(R: float, theta: float, M: int) -> BezierCurve:
    """Circular arc of radius R [m], angle theta [rad], left turn from (0,0) heading +x, as M
    quadratic segments (P1 at the intersection of the end tangents)."""
    C = np.array([0.0, R])

    def on(a: float, r: float = R) -> np.ndarray:
        return C + r * np.array([math.sin(a), -math.cos(a)])

    segs = []
    for k in range(M):
        a0, a1 = theta * k / M, theta * (k + 1) / M
        segs.append([on(a0), on(0.5 * (a0 + a1), R / math.cos(0.5 * (a1 - a0))), on(a1)])
    return BezierCurve(np.array(segs))


def spline_pwb(Q: np.ndarray) -> BezierCurve:
    """C1 quadratic B-spline through control polygon Q as Bezier segments (joints at midpoints)."""
    n = len(Q)
    segs = []
    for i in range(n - 2):
        P0 = Q[0] if i == 0 else 0.5 * (Q[i] + Q[i + 1])
        P2 = Q[-1] if i == n - 3 else 0.5 * (Q[i + 1] + Q[i + 2])
        segs.append([P0, Q[i + 1], P2])
    return BezierCurve(np.array(segs))


def wiggly_pwb(seed: int = 0, n: int = 33, step: float = 0.65) -> BezierCurve:
    """~20 m, 31-segment C1 path of a random heading walk."""
    rng = np.random.default_rng(seed)
    ang = np.cumsum(rng.normal(0.0, 0.5, n))
    return spline_pwb(np.cumsum(np.c_[np.cos(ang), np.sin(ang)] * step, axis=0))


FULL = Robot(max_accel=0.5, max_lat_accel=0.8, max_steering_rate=math.radians(60))


def fd_speed(tr: Trajectory) -> np.ndarray:
    return np.linalg.norm(np.diff(np.c_[tr.x, tr.y], axis=0), axis=1) / np.diff(tr.t)


# --------------------------------------------------------------------------- adapter


@pytest.mark.parametrize("curve", [wiggly_pwb(1), arc_pwb(2.0, 2.0, 5)])
def test_bezier_adapter_derivatives_match_finite_differences(curve):
    path = toppra_path(curve)
    assert isinstance(path, BezierPath)
    assert path.dof == 2
    assert np.array_equal(path.path_interval, [0.0, curve.s_max])
    rng = np.random.default_rng(3)
    s = rng.uniform(0, curve.s_max, 200)
    s = s[np.abs(s - np.round(s)) > 1e-3]  # away from joints
    h = 1e-6
    d1_fd = (path(s + h) - path(s - h)) / (2 * h)
    d2_fd = (path(s + h, 1) - path(s - h, 1)) / (2 * h)
    assert np.allclose(path(s, 1), d1_fd, atol=1e-6)
    assert np.allclose(path(s, 2), d2_fd, atol=1e-6)
    assert path(0.5).shape == (2,) and path(s, 1).shape == (len(s), 2)
    # one-sided evaluation at a joint: left segment's end = right segment's start (C0, C1)
    k = np.array([1.0, 2.0])
    assert np.allclose(path.eval_in_segment(k, np.array([0, 1]), 0), path(k), atol=1e-12)
    assert np.allclose(path.eval_in_segment(k, np.array([0, 1]), 1), path(k, 1), atol=1e-9)


def test_polyline_adapter_is_arc_length():
    pl = Polyline(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 0.0], [3.0, 4.0]]))  # repeated point
    path = toppra_path(pl)
    assert isinstance(path, PolylinePath)
    assert np.allclose(path.path_interval, [0.0, 7.0])
    s = np.array([0.5, 2.9, 3.1, 6.0])
    assert np.allclose(np.linalg.norm(path(s, 1), axis=1), 1.0)
    h = 1e-6
    assert np.allclose((path(s + h) - path(s - h)) / (2 * h), path(s, 1), atol=1e-6)
    assert np.allclose(pl(path.to_curve_param(s)), path(s), atol=1e-12)
    assert np.allclose(path.turn_angles, [math.pi / 2])


def test_gridpoints_aligned_to_joints():
    c = wiggly_pwb()
    g = gridpoints(toppra_path(c), n_per_segment=7)
    assert len(g) == 7 * c.n_segments + 1
    assert g[0] == 0.0 and g[-1] == c.s_max
    assert np.all(np.diff(g) > 0)
    assert set(range(c.n_segments + 1)) <= set(np.round(g[np.isclose(g, np.round(g))], 12))
    with pytest.raises(TimingError, match="n_per_segment"):
        gridpoints(toppra_path(c), 0)


# --------------------------------------------------------------------------- known answers


def test_straight_line_duration_without_accel_limit():
    L, v, n = 10.0, 1.0, 20
    tr = time_parameterize(straight_pwb(M=5), Robot(max_speed=v, max_accel=None), n_per_segment=n)
    delta = L / (5 * n)  # first and last grid intervals ramp from and to rest: + 2 delta / v
    assert tr.duration == pytest.approx((L + 2 * delta) / v, abs=1e-5)
    assert np.allclose(tr.y, 0.0) and tr.x[-1] == pytest.approx(L)
    assert tr.curvature_violations == []


def test_straight_line_duration_with_accel_limit():
    L, v, a = 10.0, 1.0, 0.5
    tr = time_parameterize(straight_pwb(M=5), Robot(max_speed=v, max_accel=a), dt=0.001)
    assert tr.duration == pytest.approx(L / v + v / a, rel=1e-4)  # trapezoidal profile
    acc = np.diff(tr.v) / np.diff(tr.t)
    assert np.max(np.abs(acc)) <= a * (1 + 1e-6)
    assert tr.limit_ratios["accel"] <= 1 + 1e-6


def test_speed_limit_is_on_the_norm_on_a_diagonal():
    """A per-axis box would let |v| reach 1.41 on a 45 degree line."""
    c = straight_pwb(end=(7.0, 7.0), M=4)
    tr = time_parameterize(c, Robot(max_speed=1.0, max_accel=None), dt=0.001)
    v = fd_speed(tr)
    assert v.max() <= 1.0 + 1e-6
    assert tr.v.max() == pytest.approx(1.0, abs=1e-6)
    delta = c.length / (4 * 20)
    assert tr.duration == pytest.approx(c.length + 2 * delta, abs=1e-5)


def test_limits_hold_on_a_fine_time_grid():
    c = wiggly_pwb()
    tr = time_parameterize(c, FULL, dt=0.001)
    v = fd_speed(tr)
    assert v.max() <= FULL.max_speed * (1 + 1e-6)
    assert np.max(tr.v**2 * np.abs(tr.kappa)) <= FULL.max_lat_accel * (1 + 1e-5)
    acc = np.diff(tr.v) / np.diff(tr.t)
    assert np.max(np.abs(acc)) <= FULL.max_accel * (1 + 1e-4)
    delta = np.arctan(FULL.wheelbase * tr.kappa)
    same_segment = np.floor(tr.s[1:]) == np.floor(tr.s[:-1])
    rate = np.abs(np.diff(delta)) / np.diff(tr.t)
    assert rate[same_segment].max() <= FULL.max_steering_rate * (1 + 1e-3)
    for k, r in tr.limit_ratios.items():
        assert r <= 1 + 1e-5, k
    assert set(tr.limit_ratios) == {"speed", "lat_accel", "accel", "steering_rate", "steering_jump"}
    # consistent with the samples: positions lie on the curve at the reported parameters
    assert np.allclose(c(tr.s), np.c_[tr.x, tr.y], atol=1e-12)
    assert tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(tr.duration)


def test_lateral_acceleration_limit_on_an_arc():
    R, a_lat = 2.0, 0.32
    c = arc_pwb(R, math.pi, 8)
    tr = time_parameterize(c, Robot(max_lat_accel=a_lat, max_accel=0.5), dt=0.002)
    assert np.max(tr.v**2 * np.abs(tr.kappa)) <= a_lat * (1 + 1e-5)
    mid = (tr.s > 3.0) & (tr.s < 5.0)
    assert np.median(tr.v[mid]) == pytest.approx(math.sqrt(a_lat * R), rel=0.02)
    assert tr.curvature_violations == []


def test_curvature_violation_reported_for_a_tight_curve():
    robot = Robot()  # kappa_max = tan(35 deg) / 0.35 = 2.0 1/m
    tr = time_parameterize(arc_pwb(0.3, math.pi, 6), robot)
    assert len(tr.curvature_violations) == 6
    for s, k in tr.curvature_violations:
        assert k > robot.kappa_max
        assert s - math.floor(s) == pytest.approx(0.5)  # symmetric segments peak mid-way
    assert time_parameterize(arc_pwb(1.0, math.pi, 6), robot).curvature_violations == []


def test_non_c1_joint_and_zero_length_segment():
    P = np.array(
        [
            [[0, 0], [0.5, 0], [1, 0]],
            [[1, 0], [1, 0], [1, 0]],  # zero length
            [[1, 0], [1.5, 0.5], [2, 1]],  # heading jumps by 45 degrees at s = 2
            [[2, 1], [2.5, 1.5], [3, 2]],
        ],
        dtype=float,
    )
    tr = time_parameterize(BezierCurve(P), FULL)
    assert tr.curvature_violations == [(2.0, math.inf)]
    assert np.all(np.isfinite(tr.yaw)) and np.all(np.isfinite(tr.v))
    assert tr.x[-1] == pytest.approx(3.0) and tr.y[-1] == pytest.approx(2.0)


def test_short_legs_refine_the_grid_and_keep_the_limits():
    """Like QP output: a 1 cm leg before a sharp turn, and a zero-length final leg."""
    P = np.array(
        [
            [[0.0, 0.0], [1.0, 0.0], [1.01, 0.0]],
            [[1.01, 0.0], [1.02, 0.0], [1.02, 1.0]],  # C1, curvature peak ~100 1/m near t = 0
            [[1.02, 1.0], [1.02, 2.0], [1.02, 2.0]],  # P1 == P2: |p'| -> 0 at the end
        ]
    )
    c = BezierCurve(P)
    assert c.continuity_residuals()[1] < 1e-12
    for robot in (Robot(), FULL):
        tr = time_parameterize(c, robot, n_per_segment=10, dt=0.0005)
        assert tr.n_gridpoints > 3 * 10 + 1  # refined near the short legs
        assert fd_speed(tr).max() <= robot.max_speed * (1 + 1e-4)  # 1e-5 seen: sampled bound
        assert np.all(np.isfinite(tr.yaw))
        assert tr.yaw[-1] == pytest.approx(math.pi / 2, abs=1e-6)
        assert [round(s) for s, _ in tr.curvature_violations] == [1]
    assert np.max(tr.v**2 * np.abs(tr.kappa)) <= FULL.max_lat_accel * (1 + 1e-3)
    delta = np.arctan(FULL.wheelbase * tr.kappa)
    same = np.floor(tr.s[1:]) == np.floor(tr.s[:-1])
    rate = np.abs(np.diff(delta)) / np.diff(tr.t)
    assert rate[same].max() <= FULL.max_steering_rate * (1 + 1e-2)


def test_plot_profiles_smoke(tmp_path):
    from hybridplan.plotting.profiles import plot_profiles

    tr = time_parameterize(arc_pwb(0.4, 2.0, 4), FULL)
    out = tmp_path / "profiles.png"
    plot_profiles(tr, FULL, path=out)
    assert out.stat().st_size > 1000
    fig = plot_profiles(tr, FULL, title="sparse: pwb")
    assert fig.axes[0].get_title() == f"sparse: pwb: duration {tr.duration:.2f} s"


def test_polyline_corners_reported_and_handled():
    pl = Polyline(np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [10.0, 5.0]]))
    robot = Robot(max_accel=0.5, max_lat_accel=0.5)
    arc = time_parameterize(pl, robot)
    assert arc.curvature_violations == [(1.0, math.inf), (2.0, -math.inf)]
    at_corner = np.abs(arc.s - 1.0) < 1e-3
    v_corner = math.sqrt(robot.max_lat_accel / robot.kappa_max)
    assert arc.v[at_corner].max() <= v_corner * 1.01
    stop = time_parameterize(pl, robot, corners="stop", dt=0.001)
    assert stop.v[np.abs(stop.s - 1.0) < 1e-3].min() < 0.05
    assert stop.duration > arc.duration
    free = time_parameterize(pl, Robot(max_accel=None), n_per_segment=10)  # the paper's
    assert free.duration == pytest.approx((15.0 + 2 * 0.5) / 1.0, abs=1e-5)


def test_steering_jump_blend_slows_the_robot():
    c = wiggly_pwb()
    slow = time_parameterize(c, Robot(max_steering_rate=0.2))
    fast = time_parameterize(c, Robot(max_steering_rate=5.0))
    assert slow.duration > fast.duration
    assert slow.limit_ratios["steering_jump"] <= 1 + 1e-6


def test_errors_are_timing_errors(monkeypatch):
    c = straight_pwb()
    with pytest.raises(TimingError, match="dt"):
        time_parameterize(c, Robot(), dt=0.0)
    with pytest.raises(TimingError, match="corners"):
        time_parameterize(c, Robot(), corners="round")
    with pytest.raises(TimingError, match="zero length"):
        time_parameterize(Polyline(np.zeros((3, 2))), Robot())
    with pytest.raises(TimingError, match="BezierCurve or Polyline"):
        toppra_path(np.zeros((3, 2)))
    import toppra.algorithm

    monkeypatch.setattr(toppra.algorithm.TOPPRA, "compute_trajectory", lambda *a, **k: None)
    with pytest.raises(TimingError, match="no time-parameterisation"):
        time_parameterize(c, Robot())


def test_to_dict_of_a_20m_path():
    c = wiggly_pwb()
    assert 18.0 < c.length < 23.0 and c.n_segments == 31
    tr = time_parameterize(c, FULL, n_per_segment=20)
    assert tr.n_gridpoints == 31 * 20 + 1
    d = tr.to_dict()  # the summary of result.json; the samples are tr.arrays()
    assert d["samples"] == len(tr.t) and d["n_gridpoints"] == tr.n_gridpoints
    assert d["duration"] == tr.duration and d["peak_speed"] == np.abs(tr.v).max()
    assert d["peak_accel"] <= FULL.max_accel * (1 + 1e-2)  # chords of the sampled speed
    arrays = tr.arrays()
    assert set(arrays) == {"t", "x", "y", "yaw", "v", "kappa", "s"}
    assert all(len(v) == len(tr.t) for v in arrays.values())


def test_the_default_robot_accelerates_gently_and_null_means_none():
    """A world without ``max_accel`` gets DEFAULT_MAX_ACCEL (no jump from 0 to full speed);
    ``max_accel: null`` is the paper's unlimited setting."""
    from factory import base

    from hybridplan.world.model import DEFAULT_MAX_ACCEL, world_from_dict

    w = world_from_dict(base())
    assert w.robot.max_accel == DEFAULT_MAX_ACCEL
    tr = time_parameterize(straight_pwb(M=5), w.robot, dt=0.01)
    acc = np.diff(tr.v) / np.diff(tr.t)
    assert np.max(np.abs(acc)) <= DEFAULT_MAX_ACCEL * (1 + 1e-3)
    assert tr.v[np.searchsorted(tr.t, 0.1)] <= DEFAULT_MAX_ACCEL * 0.1 + 1e-3
    free = world_from_dict(base(robot={"max_accel": None}))
    assert free.robot.max_accel is None
    assert world_from_dict(free.to_dict()).robot.max_accel is None  # round trip keeps "none"


def test_long_paths_get_a_coarser_grid_within_a_bound_of_the_fine_one():
    """Up to 400 segments the grid has 20 intervals per segment as always; beyond, the budget
    of 8000 gridpoints sets it (at least 4). On a 2000-segment wave (4 intervals) the coarse
    grid's duration is within 0.1 % of the 20-interval one and never below it by more than
    TOPPRA's own tolerance, and the speed limit holds at every sample."""
    from hybridplan.timing.trajectory import grid_intervals

    assert [grid_intervals(n) for n in (1, 400, 401, 800, 1333, 2000, 10**6)] == [
        20,
        20,
        19,
        10,
        6,
        4,
        4,
    ]
    x = np.linspace(0.0, 400.0, 2 * 2000 + 1)
    pts = np.column_stack([x, 0.6 * np.sin(x / 1.7)])
    P = np.stack([pts[:-1:2], pts[1::2], pts[2::2]], axis=1)
    P[1:, 0] = P[:-1, 2] = 0.5 * (P[:-1, 1] + P[1:, 1])  # C1 joints
    curve = BezierCurve(P)
    robot = Robot(radius=0.2, wheelbase=0.35, max_steering=math.radians(35), max_speed=1.0)
    coarse = time_parameterize(curve, robot)
    fine = time_parameterize(curve, robot, n_per_segment=20)
    assert abs(coarse.duration - fine.duration) <= 1e-3 * fine.duration
    assert coarse.duration >= fine.duration * (1 - 1e-6)
    assert np.abs(coarse.v).max() <= robot.max_speed * (1 + 1e-6)
