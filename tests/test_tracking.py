"""Tests of hybridplan.tracking: the bicycle model and the RMTool-style pure-pursuit loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridplan.curves import BezierCurve, Polyline
from hybridplan.errors import TrackingError
from hybridplan.timing import time_parameterize
from hybridplan.tracking.pure_pursuit import Tracking, resample_by_arc_length, start_pose, track
from hybridplan.tracking.vehicle import BicycleModel, bicycle_step
from hybridplan.world.model import Robot


def straight_pwb(start=(0.0, 0.0), end=(10.0, 0.0), M=5) -> BezierCurve:
    pts = np.linspace(start, end, 2 * M + 1)
    return BezierCurve(np.stack([pts[0:-1:2], pts[1::2], pts[2::2]], axis=1))


def arc_pwb(R: float, theta: float, M: int) -> BezierCurve:
    """Left-turning arc of radius R from (0, 0) heading +x, M quadratic segments."""
    C = np.array([0.0, R])

    def on(a: float, r: float = R) -> np.ndarray:
        return C + r * np.array([math.sin(a), -math.cos(a)])

    segs = []
    for k in range(M):
        a0, a1 = theta * k / M, theta * (k + 1) / M
        segs.append([on(a0), on(0.5 * (a0 + a1), R / math.cos(0.5 * (a1 - a0))), on(a1)])
    return BezierCurve(np.array(segs))


# --------------------------------------------------------------------------- vehicle


def _rk4_reference(pose, v, steer, dt, L, n=2000):
    def f(p):
        return np.array([v * math.cos(p[2]), v * math.sin(p[2]), v * math.tan(steer) / L])

    p = np.array(pose, dtype=float)
    h = dt / n
    for _ in range(n):
        k1 = f(p)
        k2 = f(p + 0.5 * h * k1)
        k3 = f(p + 0.5 * h * k2)
        k4 = f(p + h * k3)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return p


@pytest.mark.parametrize("steer", [0.0, 1e-9, 0.3, -0.61])
def test_bicycle_step_is_exact(steer):
    pose = np.array([1.0, -2.0, 0.7])
    got = bicycle_step(pose, 0.8, steer, 0.5, 0.35)
    assert np.allclose(got, _rk4_reference(pose, 0.8, steer, 0.5, 0.35), atol=1e-10)


def test_bicycle_full_circle_returns_to_start():
    L, R = 0.35, 1.5
    steer = math.atan(L / R)
    dt = 2 * math.pi * R / 1.0  # one lap at 1 m/s in a single step
    end = bicycle_step(np.zeros(3), 1.0, steer, dt, L)
    assert np.allclose(end[:2], 0.0, atol=1e-12)
    assert end[2] == pytest.approx(2 * math.pi)


def test_steering_saturation_angle_and_rate():
    m = BicycleModel(0.35, math.radians(35), max_steering_rate=1.0)
    assert m.saturate(1.2, 0.0, 10.0) == pytest.approx(math.radians(35))
    assert m.saturate(-1.2, 0.0, 0.1) == pytest.approx(-0.1)
    assert BicycleModel(0.35, 0.5).saturate(-1.0, 0.4, 0.1) == -0.5
    with pytest.raises(TrackingError, match="max_steering"):
        BicycleModel(0.35, 2.0)


# --------------------------------------------------------------------------- pure pursuit


def test_reference_samples_every_v_dt():
    c = arc_pwb(2.0, math.pi, 6)
    ref = resample_by_arc_length(c, 0.1)
    gaps = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    assert np.allclose(gaps[:-1], 0.1, atol=1e-4)
    assert np.allclose(ref[0], c(0.0)) and np.allclose(ref[-1], c(c.s_max))
    assert np.allclose(start_pose(c), [0.0, 0.0, 0.0], atol=1e-12)


def test_straight_line_zero_deviation_and_duration():
    tk = track(straight_pwb(), Robot(), lookahead="paper")  # constant speed: length / v
    assert isinstance(tk, Tracking)
    assert tk.reached_goal and not tk.timed_out
    assert np.max(np.abs(tk.y)) < 1e-12 and np.max(np.abs(tk.steer)) < 1e-12
    assert tk.execution_time == pytest.approx(10.0, abs=0.1 + 1e-9)  # length / v, within dt
    assert tk.v[-1] == 0.0 and np.all(tk.v[:-1] == 1.0)
    d = tk.to_dict()  # the summary of result.json; the samples are tk.arrays()
    assert d["samples"] == len(tk.t) and d["execution_time"] == tk.execution_time
    assert d["reached_goal"] is True and d["peak_speed"] == 1.0 and d["peak_steering"] < 1e-12
    assert set(tk.arrays()) == {"t", "x", "y", "yaw", "v", "steer", "reference"}


def test_straight_line_off_axis_start_heading():
    c = straight_pwb(start=(1.0, 1.0), end=(-5.0, 7.0), M=3)
    tk = track(c, Robot())
    assert tk.yaw[0] == pytest.approx(3 * math.pi / 4)
    assert tk.reached_goal
    assert np.max(np.abs(tk.x + tk.y - 2.0)) < 1e-9  # stays on the line x + y = 2


@pytest.mark.parametrize("lookahead_distance", [None, 1.0])
def test_arc_steady_state_steering(lookahead_distance):
    R, L = 3.0, 0.35
    tk = track(arc_pwb(R, 1.5 * math.pi, 12), Robot(), lookahead_distance=lookahead_distance)
    assert tk.reached_goal
    n = len(tk.steer)
    mid = tk.steer[n // 4 : 3 * n // 4]
    assert np.median(mid) == pytest.approx(math.atan(L / R), rel=0.02)
    r = np.hypot(tk.x, tk.y - R)
    assert np.max(np.abs(r[n // 4 : 3 * n // 4] - R)) < 0.05  # stays near the circle


def test_full_circle_does_not_stop_at_the_start():
    R = 2.0
    tk = track(arc_pwb(R, 2 * math.pi, 16), Robot())  # start == end
    assert tk.reached_goal
    assert tk.execution_time > 0.9 * 2 * math.pi * R


def test_tight_curve_saturates_steering():
    robot = Robot()
    tk = track(arc_pwb(0.3, math.pi, 6), robot)  # kappa 3.3 > kappa_max 2
    assert np.max(np.abs(tk.steer)) == pytest.approx(robot.max_steering)
    assert np.max(np.abs(tk.steer)) <= robot.max_steering


def test_steering_rate_limit_respected():
    robot = Robot(max_steering_rate=0.5)
    pl = Polyline(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]))
    tk = track(pl, robot)
    rates = np.abs(np.diff(tk.steer[:-1])) / 0.1
    assert rates.max() <= 0.5 + 1e-9


def test_timeout_reported():
    tk = track(straight_pwb(), Robot(), timeout=2.0)
    assert tk.timed_out and not tk.reached_goal
    assert tk.execution_time == pytest.approx(2.0)


def test_follow_speed_profile():
    c = arc_pwb(3.0, math.pi, 8)
    robot = Robot(max_accel=0.5, max_lat_accel=0.2)
    tr = time_parameterize(c, robot)
    tk = track(c, robot, trajectory=tr, follow_speed_profile=True)
    assert tk.reached_goal
    assert tk.v[0] < 0.1 and np.max(tk.v) <= robot.max_speed + 1e-9
    assert np.max(tk.v) == pytest.approx(math.sqrt(0.2 * 3.0), rel=0.05)
    assert tk.execution_time == pytest.approx(tr.duration, abs=1.0)
    with pytest.raises(TrackingError, match="trajectory"):
        track(c, robot, follow_speed_profile=True)


def test_invalid_parameters():
    c = straight_pwb()
    for kw in ({"dt": 0.0}, {"lookahead_steps": 0}, {"goal_tolerance": -1.0}):
        with pytest.raises(TrackingError):
            track(c, Robot(), **kw)


def test_plot_tracking_smoke(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hybridplan.plotting.profiles import plot_tracking

    c = arc_pwb(2.0, math.pi, 4)
    fig, ax = plt.subplots()
    plot_tracking(ax, c, track(c, Robot(), timeout=3.0))
    assert len(ax.lines) >= 4
    fig.savefig(tmp_path / "tracking.png")
    plt.close(fig)


def test_heading_at_zero_length_legs():
    from hybridplan.tracking.pure_pursuit import path_heading

    # P0 == P1 at the start; at the end P2 - P1 = (0, 3e-11), round-off noise from a solver:
    # the heading is the limit direction of the last leg, not the noise's direction
    P = np.array([[[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]], [[1.0, 1.0], [2.0, 2.0], [2.0, 2 + 3e-11]]])
    c = BezierCurve(P)
    assert path_heading(c, 0.0) == pytest.approx(math.pi / 4)
    assert path_heading(c, c.s_max) == pytest.approx(math.pi / 4, abs=1e-6)
    assert start_pose(c)[2] == pytest.approx(math.pi / 4)
