"""The curvature rate a steering-rate limit allows and the curvature rate of a path, against
finite differences of the curvature sampled from the control points here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridplan.curves import BezierCurve
from hybridplan.smoothing.curvature_rate import (
    curvature_rate_limit,
    curvature_rate_report,
    max_curvature_rate,
    segment_curvature_rates,
)
from hybridplan.world.model import Robot


def _bezier(Q: np.ndarray, t: np.ndarray) -> np.ndarray:
    m = len(Q) - 1
    return sum(math.comb(m, k) * (t**k * (1 - t) ** (m - k))[:, None] * Q[k] for k in range(m + 1))


def _sampled_rates(P: np.ndarray, per: int = 20001) -> np.ndarray:
    """``max |d kappa / ds|`` per segment: kappa from the hodographs (difference points),
    differentiated by central differences over ``t`` and divided by the speed."""
    n = P.shape[1] - 1
    t = np.linspace(0.0, 1.0, per)
    h = 1e-6
    out = []
    for seg in P:
        L, M = np.diff(seg, axis=0), np.diff(seg, n=2, axis=0)

        def kap(tt, L=L, M=M):
            d1, d2 = n * _bezier(L, tt), n * (n - 1) * _bezier(M, tt)
            return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3

        tt = np.clip(t, h, 1 - h)
        dk = (kap(tt + h) - kap(tt - h)) / (2 * h)
        out.append(np.abs(dk / np.linalg.norm(n * _bezier(L, tt), axis=1)).max())
    return np.array(out)


@pytest.mark.parametrize("degree", [2, 3])
def test_segment_rates_against_finite_differences(degree):
    rng = np.random.default_rng(degree)
    P = np.cumsum(rng.uniform(0.3, 1.0, size=(6, degree + 1, 2)), axis=1)
    P[:, :, 1] += rng.normal(0.0, 0.3, size=(6, degree + 1))
    exact = segment_curvature_rates(P)
    sampled = _sampled_rates(P)
    assert np.all(exact >= sampled * (1 - 1e-3))  # never below (exact or an upper bound)
    tol = 1e-3 if degree == 2 else 5e-2  # the quadratic's is exact, the cubic's a bound
    assert np.all(exact <= sampled * (1 + tol) + 1e-9)


def test_a_circle_arc_and_a_line_have_no_rate_but_a_joint_jumps():
    line = np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]])
    assert segment_curvature_rates(line)[0] == 0.0
    turn = np.array([[[2.0, 0.0], [3.0, 0.0], [3.0, 1.0]]])
    curve = BezierCurve(np.concatenate([line, turn]))
    rate, jumps = max_curvature_rate(curve)
    assert jumps == 1 and rate > 0


def test_the_limit_and_who_holds_it():
    robot = Robot(wheelbase=0.5, max_speed=1.0, max_steering_rate=math.radians(60.0))
    sigma = curvature_rate_limit(robot)
    assert sigma == pytest.approx(math.radians(60.0) / 0.5)
    assert curvature_rate_limit(Robot()) is None
    straight = BezierCurve(np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]]))
    assert curvature_rate_report(straight, robot).held_by == "path"
    kink = BezierCurve(
        np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], [[2.0, 0.0], [3.0, 0.0], [3.0, 1.0]]])
    )
    rep = curvature_rate_report(kink, robot)
    assert rep.held_by == "time law" and rep.jumps == 1
    assert set(rep.to_metrics()) == {
        "curvature_rate_limit",
        "max_curvature_rate",
        "curvature_rate_jumps",
        "curvature_rate_held_by",
    }


def test_a_solve_with_a_steering_rate_limit_says_who_holds_it():
    """A gear path in degree 3 has no curvature jump: its rate is within sigma, the path
    holds the limit; the quadratic one jumps at its joints and the time law holds it. Either
    way the timed trajectory (checked on its grid) and the drive keep the steering rate."""
    import dataclasses

    import hybridplan as hp
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    w = world_from_dict(random_heading_world(38))
    robot = dataclasses.replace(w.robot, max_steering_rate=math.radians(60.0))
    w = dataclasses.replace(w, robot=robot)
    held = {}
    for degree in (2, 3):
        r = hp.solve(w, degree=degree)
        assert r.status == "ok", r.message
        m = r.metrics
        assert m["curvature_rate_limit"] == pytest.approx(curvature_rate_limit(robot))
        rate, jumps = max_curvature_rate(r.curve)
        assert m["max_curvature_rate"] == pytest.approx(rate)
        assert m["curvature_rate_jumps"] == jumps
        held[degree] = m["curvature_rate_held_by"]
        assert r.trajectory.limit_ratios["steering_rate"] <= 1.0 + 1e-6
        assert r.trajectory.limit_ratios.get("steering_jump", 0.0) <= 1.0 + 1e-6
        assert r.tracking.to_dict()["peak_steering_rate"] <= robot.max_steering_rate * (1 + 1e-9)
    assert held == {2: "time law", 3: "path"}


@pytest.mark.parametrize("seed", [29, 34])
def test_the_time_law_keeps_the_steering_rate_on_cubic_paths(seed):
    """The time law's steering-rate bound on a cubic segment counts the change of
    ``B' x B''`` along it (a quadratic segment's is constant): without it the timed
    trajectory steered up to 1.66 times the limit on these worlds."""
    import dataclasses

    import hybridplan as hp
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    w = world_from_dict(random_heading_world(seed))
    robot = dataclasses.replace(w.robot, max_steering_rate=math.radians(60.0))
    r = hp.solve(dataclasses.replace(w, robot=robot), degree=3)
    assert r.status == "ok" and r.curve.degree == 3
    assert r.trajectory.limit_ratios["steering_rate"] <= 1.0 + 1e-6
