"""Tests of hybridplan.evaluation.metrics: true distance to a curve (independent oracles)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hybridplan.curves import BezierCurve, Polyline
from hybridplan.errors import HybridPlanError
from hybridplan.evaluation.metrics import METRIC_KEYS, distance_to_curve, tracking_metrics
from hybridplan.tracking.pure_pursuit import Tracking, track
from hybridplan.world.model import Robot


def straight_pwb(start=(0.0, 0.0), end=(10.0, 0.0), M=5) -> BezierCurve:
    pts = np.linspace(start, end, 2 * M + 1)
    return BezierCurve(np.stack([pts[0:-1:2], pts[1::2], pts[2::2]], axis=1))


def wiggly_pwb(seed: int = 0, n: int = 33, step: float = 0.65) -> BezierCurve:
    rng = np.random.default_rng(seed)
    ang = np.cumsum(rng.normal(0.0, 0.5, n))
    Q = np.cumsum(np.c_[np.cos(ang), np.sin(ang)] * step, axis=0)
    segs = []
    for i in range(n - 2):
        P0 = Q[0] if i == 0 else 0.5 * (Q[i] + Q[i + 1])
        P2 = Q[-1] if i == n - 3 else 0.5 * (Q[i + 1] + Q[i + 2])
        segs.append([P0, Q[i + 1], P2])
    return BezierCurve(np.array(segs))


def random_pwb_any(seed: int) -> BezierCurve:
    """Non-C1 random segments with strong bends (several local minima per segment)."""
    rng = np.random.default_rng(seed)
    return BezierCurve(rng.uniform(-3, 3, (6, 3, 2)))


# --------------------------------------------------------------------------- distance


@pytest.mark.parametrize("curve", [wiggly_pwb(0), random_pwb_any(1), random_pwb_any(2)])
def test_bezier_distance_matches_dense_oracle(curve):
    rng = np.random.default_rng(7)
    cp = curve.control_points.reshape(-1, 2)
    lo, hi = cp.min(0) - 1, cp.max(0) + 1
    X = rng.uniform(lo, hi, (1500, 2))
    d = distance_to_curve(curve, X)
    dense = curve.sample(4000)  # independent oracle: nearest of 4000 samples per segment
    od, _ = cKDTree(dense).query(X)
    assert np.all(d <= od + 1e-12)  # never above the distance to an actual curve point
    h = np.max(np.linalg.norm(np.diff(dense, axis=0), axis=1))
    assert np.all(od - d <= h**2 / (8 * np.maximum(d, 1e-3)) + h * 1e-3 + 1e-12)


def test_bezier_distance_along_normals_is_the_offset():
    c = wiggly_pwb(3)
    rng = np.random.default_rng(0)
    s = rng.uniform(0.05, c.s_max - 0.05, 300)
    t = c(s, 1)
    n = np.c_[-t[:, 1], t[:, 0]] / np.linalg.norm(t, axis=1)[:, None]
    k = np.abs(c.curvature(s))
    off = rng.uniform(-1, 1, len(s)) * np.minimum(0.05, 0.2 / np.maximum(k, 1e-9))
    X = c(s) + off[:, None] * n
    d = distance_to_curve(c, X)
    # the foot point is a candidate, so d <= |off|; locally it is the closest point
    assert np.all(d <= np.abs(off) + 1e-12)
    assert np.median(np.abs(d - np.abs(off))) < 1e-12
    assert np.allclose(distance_to_curve(c, c(s)), 0.0, atol=1e-12)


def test_polyline_distance_exact():
    pl = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    X = np.array([[0.5, -1.0], [-3.0, 4.0], [2.0, 0.5], [1.5, 2.0], [0.5, 0.5]])
    expected = [1.0, 5.0, 1.0, math.hypot(0.5, 1.0), 0.5]
    assert np.allclose(distance_to_curve(pl, X), expected, atol=1e-15)
    rng = np.random.default_rng(1)
    Y = rng.uniform(-2, 3, (500, 2))
    od, _ = cKDTree(pl.sample(100000)).query(Y)
    assert np.allclose(distance_to_curve(pl, Y), od, atol=1e-5)


def test_distance_input_shapes():
    c = straight_pwb()
    assert distance_to_curve(c, np.array([3.0, 2.0])).shape == (1,)
    poses = np.array([[3.0, 2.0, 0.1], [11.0, 0.0, 0.0]])
    assert np.allclose(distance_to_curve(c, poses), [2.0, 1.0])
    assert distance_to_curve(c, np.zeros((0, 2))).shape == (0,)
    with pytest.raises(HybridPlanError):
        distance_to_curve(c, np.zeros((3, 1)))


# --------------------------------------------------------------------------- tracking metrics


def test_metrics_on_a_straight_line():
    c = straight_pwb()
    robot = Robot()
    tk = track(c, robot, lookahead="paper")  # constant speed: length / v
    m = tracking_metrics(c, tk, robot)
    assert tuple(m) == METRIC_KEYS
    assert m["max_deviation"] < 1e-12 and m["mean_deviation"] < 1e-12
    assert m["max_driven_curvature"] < 1e-12 and m["steering_saturation"] == 0.0
    assert m["execution_time"] == pytest.approx(10.0, abs=0.1 + 1e-9)
    assert m["final_position_error"] < 0.05 and m["final_heading_error"] < 1e-12
    assert m["min_footprint_clearance"] is None
    assert m["reached_goal"] is True and m["timed_out"] is False


def test_metrics_known_values_from_a_synthetic_run():
    c = straight_pwb()
    robot = Robot()
    t = np.arange(5) * 0.1
    steer = np.array([robot.max_steering, 0.1, -robot.max_steering, 0.0, 0.0])
    tk = Tracking(
        t=t,
        x=np.array([0.0, 1.0, 2.0, 3.0, 10.0]),
        y=np.array([0.0, 0.3, -0.1, 0.0, 0.2]),
        yaw=np.array([0.0, 0.0, 0.0, 0.0, 2 * math.pi + 0.25]),
        v=np.ones(5),
        steer=steer,
        reached_goal=False,
        timed_out=True,
        reference=c.sample(4),
    )
    seen = []

    def clearance(poses):
        seen.append(poses.shape)
        return 1.0 - poses[:, 1]

    m = tracking_metrics(c, tk, robot, clearance_fn=clearance)
    assert seen == [(5, 3)]
    assert m["max_deviation"] == pytest.approx(0.3)
    assert m["mean_deviation"] == pytest.approx(0.6 / 5)
    assert m["max_driven_curvature"] == pytest.approx(robot.kappa_max)
    assert m["steering_saturation"] == pytest.approx(0.5)  # 2 of 4 intervals at the limit
    assert m["final_position_error"] == pytest.approx(0.2)
    assert m["final_heading_error"] == pytest.approx(0.25)
    assert m["min_footprint_clearance"] == pytest.approx(0.7)
    assert m["execution_time"] == pytest.approx(0.4)
    assert m["reached_goal"] is False and m["timed_out"] is True


def test_metrics_pwl_corner_deviation():
    pl = Polyline(np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]]))
    robot = Robot()
    m = tracking_metrics(pl, track(pl, robot, lookahead="paper"), robot)
    assert m["reached_goal"]
    assert 0.05 < m["max_deviation"] < 1.0  # pure pursuit cuts the corner
    # a 1.5 m look-ahead turns the 90 degree corner at curvature <= 2 sin(45 deg) / 1.5
    assert 0.5 < m["max_driven_curvature"] <= 2 * math.sin(math.pi / 4) / 1.5 + 0.05
