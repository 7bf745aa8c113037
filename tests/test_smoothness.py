"""The smoothness term of the PWB objective and the smoothness metrics.

Oracles that share no code with the library: closed forms of a parabola (y = x^2 is one
quadratic Bezier segment), numerical quadrature (scipy.integrate.quad), curvature of the
circle through three sampled points (Menger), and the objective recomputed from the control
points.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from factory import BUNDLED, base, build, one_square
from scipy.integrate import quad

import hybridplan as hp
from hybridplan.cells.decomposition import decompose
from hybridplan.curves import BezierCurve, Polyline
from hybridplan.errors import HybridPlanError, WorldError
from hybridplan.evaluation.metrics import SMOOTHNESS_KEYS, smoothness_metrics
from hybridplan.routing.graph import graph_route
from hybridplan.smoothing.corridor import make_corridor
from hybridplan.smoothing.curvature import chord_terms
from hybridplan.smoothing.pwb import Assembly, build_pwb, solve_pwb
from hybridplan.world.model import load_world, world_from_dict

# --- metrics against closed forms and finite differences ---------------------------------


def _parabola(x0: float, x1: float, c: float = 1.0) -> list:
    """The quadratic Bezier segment of y = c x^2 for x in [x0, x1] (tangents meet at P1)."""
    xm = 0.5 * (x0 + x1)
    return [[x0, c * x0**2], [xm, c * (2 * x0 * xm - x0**2)], [x1, c * x1**2]]


def _parabola_kappa(x: float, c: float) -> float:
    return 2 * c / (1 + 4 * c**2 * x**2) ** 1.5


def test_straight_line_has_no_curvature():
    pts = np.linspace([0.0, 0.0], [10.0, 5.0], 11)
    m = smoothness_metrics(BezierCurve(np.stack([pts[0:-1:2], pts[1::2], pts[2::2]], axis=1)))
    assert m == dict.fromkeys(SMOOTHNESS_KEYS, 0.0)


def test_parabola_integral_matches_quadrature():
    m = smoothness_metrics(BezierCurve(np.array([_parabola(-1.0, 1.0)])), samples=2000)
    # int kappa^2 ds = int kappa(x)^2 sqrt(1 + 4 x^2) dx
    ref = quad(lambda x: _parabola_kappa(x, 1.0) ** 2 * math.sqrt(1 + 4 * x * x), -1, 1)[0]
    assert m["integral_kappa2"] == pytest.approx(ref, rel=1e-5)
    assert m["max_kappa_jump"] == 0.0 and m["kappa_sign_changes_per_10m"] == 0.0


def test_s_curve_jump_and_sign_change():
    """y = x^2 on [-1, 0] then y = -x^2 on [0, 1]: C1 at the origin, curvature +2 then -2."""
    P = np.array([_parabola(-1.0, 0.0, 1.0), _parabola(0.0, 1.0, -1.0)])
    m = smoothness_metrics(BezierCurve(P))
    assert m["max_kappa_jump"] == pytest.approx(4.0, rel=1e-12)
    assert m["mean_kappa_jump"] == pytest.approx(4.0, rel=1e-12)
    length = 2 * quad(lambda x: math.sqrt(1 + 4 * x * x), 0, 1)[0]
    assert m["kappa_sign_changes_per_10m"] == pytest.approx(10.0 / length, rel=1e-6)


def test_reverse_segments_flip_the_steering_sign():
    """A left-turning arc driven in reverse needs the opposite steering: the S-curve with its
    second half reversed has the same sign on both sides of the joint."""
    P = np.array([_parabola(-1.0, 0.0, 1.0), _parabola(0.0, 1.0, -1.0)])
    m = smoothness_metrics(BezierCurve(P, directions=[1, -1]))
    assert m["max_kappa_jump"] == pytest.approx(0.0, abs=1e-12)
    assert m["kappa_sign_changes_per_10m"] == 0.0


def _menger(p: np.ndarray) -> np.ndarray:
    """Signed curvature of the circle through consecutive triples of points (N, 2)."""
    a, b, c = p[:-2], p[1:-1], p[2:]
    cr = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    la = np.linalg.norm(b - a, axis=1)
    lb = np.linalg.norm(c - b, axis=1)
    lc = np.linalg.norm(c - a, axis=1)
    return 2 * cr / (la * lb * lc)


def _points(P: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of one segment by de Casteljau's construction."""
    t = t[:, None]
    a = (1 - t) * P[0] + t * P[1]
    b = (1 - t) * P[1] + t * P[2]
    return (1 - t) * a + t * b


def _c1_curve(seed: int) -> BezierCurve:
    """A random uniform quadratic B-spline (C1 by construction), gently bending."""
    rng = np.random.default_rng(seed)
    ang = np.cumsum(rng.normal(0.0, 0.4, 14))
    Q = np.cumsum(np.c_[np.cos(ang), np.sin(ang)], axis=0)
    mid = 0.5 * (Q[1:] + Q[:-1])
    P0 = np.vstack([Q[0], mid[1:-1]])
    P2 = np.vstack([mid[1:-1], Q[-1]])
    return BezierCurve(np.stack([P0, Q[1:-1], P2], axis=1))


@pytest.mark.parametrize("seed", range(4))
def test_random_curves_against_finite_differences(seed):
    curve = _c1_curve(seed)
    m = smoothness_metrics(curve)
    t = np.linspace(0.0, 1.0, 4001)
    integral, jumps, kap = 0.0, [], []
    for P in curve.control_points:
        X = _points(P, t)
        k = _menger(X)  # at t[1:-1]
        ds = np.linalg.norm(np.diff(X, axis=0), axis=1)
        integral += float(np.sum(k**2 * 0.5 * (ds[1:] + ds[:-1])))
        kap.append((k[0], k[-1]))  # nearly at the ends
    jumps = [abs(kap[i + 1][0] - kap[i][1]) for i in range(len(kap) - 1)]
    assert m["integral_kappa2"] == pytest.approx(integral, rel=2e-3)
    assert m["max_kappa_jump"] == pytest.approx(max(jumps), rel=1e-2, abs=1e-3)
    assert m["mean_kappa_jump"] == pytest.approx(np.mean(jumps), rel=1e-2, abs=1e-3)


def test_polyline_and_bad_input():
    assert smoothness_metrics(Polyline(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]))) == {
        k: None for k in SMOOTHNESS_KEYS
    }
    with pytest.raises(HybridPlanError):
        smoothness_metrics("not a curve")
    with pytest.raises(HybridPlanError):
        smoothness_metrics(BezierCurve(np.array([_parabola(0.0, 1.0)])), samples=1)


# --- the smoothness term in the QP -----------------------------------------------------------


def _corridor(world):
    dec = decompose(world, "merged", world.clearance)
    s, g = dec.locate(world.start.xy), dec.locate(world.goal.xy)
    cells, _ = graph_route(dec, world.start.xy, world.goal.xy, s, g)
    return make_corridor(dec, cells)


def _objective(P: np.ndarray, lam: float, w: float) -> float:
    """The paper's objective plus w times the squared jumps of B'' = 2 (P0 - 2 P1 + P2)."""
    legs = np.sum((P[:, 1] - P[:, 0]) ** 2) + np.sum((P[:, 2] - P[:, 1]) ** 2)
    d2 = 2 * (P[:, 0] - 2 * P[:, 1] + P[:, 2])
    return float(
        legs + lam * np.sum((P[:, 2] - P[:, 0]) ** 2) + w * np.sum(np.diff(d2, axis=0) ** 2)
    )


@pytest.mark.parametrize("dense", [True, False])
@pytest.mark.parametrize("yaw", [True, False])
def test_smoothness_term_is_the_stated_form(dense, yaw):
    w = load_world(BUNDLED[0])
    cor = _corridor(w)
    ya = (w.start.yaw, w.goal.yaw) if yaw else (None, None)
    prob = build_pwb(
        cor, w.start.xy, w.goal.xy, 7.0, 2, *ya, smoothness=3.0, assembly=Assembly(dense=dense)
    )
    rng = np.random.default_rng(1)
    x0 = np.zeros(prob.qp.n)
    for _ in range(3):
        x = rng.normal(size=prob.qp.n)
        got = prob.qp.objective(x) - prob.qp.objective(x0)
        ref = _objective(prob.control_points(x), 7.0, 3.0)
        ref -= _objective(prob.control_points(x0), 7.0, 3.0)
        assert got == pytest.approx(ref, rel=1e-9, abs=1e-9)


def test_zero_weight_is_the_papers_problem_exactly():
    w = load_world(BUNDLED[0])
    cor = _corridor(w)
    a = build_pwb(cor, w.start.xy, w.goal.xy, w.lam, 2, w.start.yaw, w.goal.yaw)
    b = build_pwb(cor, w.start.xy, w.goal.xy, w.lam, 2, w.start.yaw, w.goal.yaw, smoothness=0.0)
    for k in ("P", "q", "C", "l", "u"):
        assert np.array_equal(getattr(a.qp, k), getattr(b.qp, k))


def test_curvature_program_carries_the_same_term():
    """The curvature restriction's programs have the plain smooth objective on the path's
    variables (plus the slack penalty on their own)."""
    w = load_world(BUNDLED[0])
    cor = _corridor(w)
    args = (cor, w.start.xy, w.goal.xy, w.lam, 2, w.start.yaw, w.goal.yaw)
    plain = build_pwb(*args, smoothness=2.0, assembly=Assembly(dense=False))
    sol, curve = solve_pwb(plain)
    assert curve is not None
    D, ell0 = chord_terms(curve.control_points, w.robot.kappa_max)
    spec = {"dir": D, "ell0": ell0, "kappa": w.robot.kappa_max, "penalty": 1e3}
    curv = build_pwb(*args, smoothness=2.0, curvature=spec)
    n = plain.qp.n
    Pc = curv.qp.P.toarray()
    np.testing.assert_allclose(Pc[:n, :n], plain.qp.P.toarray(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(curv.qp.q[:n], plain.qp.q, rtol=0, atol=1e-12)


def test_smooth_objective_gives_smoother_verified_paths():
    """On a world with a bend the smooth objective keeps every guarantee (the independent check
    of the pipeline, the curvature bound) and lowers the curvature jumps and int kappa^2."""
    world = build(one_square())
    out = {}
    for objective in ("paper", "smooth"):
        res = hp.solve(dataclasses.replace(world, objective=objective), route="graph", track=False)
        assert res.ok, res.message
        m = res.metrics
        assert m["min_clearance"] >= m["required_clearance"] - 1e-9
        assert m["max_curvature"] <= m["kappa_limit"] * (1 + 1e-9)
        P = res.curve.control_points
        assert np.abs(P[1:, 0] - P[:-1, 2]).max() < 1e-9  # C0
        out[objective] = smoothness_metrics(res.curve)
    assert out["smooth"]["max_kappa_jump"] < out["paper"]["max_kappa_jump"]
    assert out["smooth"]["integral_kappa2"] < out["paper"]["integral_kappa2"]


# --- the world's switch --------------------------------------------------------------------


def test_world_keys_parse_and_round_trip():
    w = world_from_dict(base(smoother={"lambda": 5, "objective": "paper", "smoothness": 2.5}))
    assert (w.lam, w.objective, w.smoothness, w.smoothness_weight) == (5, "paper", 2.5, 0.0)
    w2 = world_from_dict(w.to_dict())
    assert (w2.objective, w2.smoothness) == ("paper", 2.5)
    d = world_from_dict(base())
    assert d.objective == "smooth" and d.smoothness_weight == d.smoothness > 0


@pytest.mark.parametrize(
    "sm, key",
    [
        ({"objective": "wiggly"}, "smoother.objective"),
        ({"objective": 3}, "smoother.objective"),
        ({"smoothness": -1.0}, "smoother.smoothness"),
        ({"smoothness": float("nan")}, "smoother.smoothness"),
        ({"smoothness": "high"}, "smoother.smoothness"),
    ],
)
def test_bad_smoother_values_name_the_key(sm, key):
    with pytest.raises(WorldError, match=key.replace(".", r"\.")):
        world_from_dict(base(smoother=sm))


def test_profile_plot_marks_the_joints(tmp_path):
    """The joint times are where the curve parameter crosses an integer (checked against a
    direct search in the samples), and the plot draws one line per joint."""
    from hybridplan.plotting.profiles import joint_times, plot_profiles

    res = hp.solve(load_world(BUNDLED[-1]), route="graph")
    tr = res.trajectory
    tj = joint_times(tr)
    assert len(tj) == res.curve.n_segments - 1
    for j, t in enumerate(tj, start=1):
        k = int(np.searchsorted(tr.s, j))  # first sample at or past joint j
        assert tr.t[k - 1] <= t <= tr.t[k]
    fig = plot_profiles(tr, load_world(BUNDLED[-1]).robot)
    lines = [ln for ln in fig.axes[1].lines if ln.get_color() == "0.6"]
    assert len(lines) == len(tj)
    fig.savefig(tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 1000


def test_large_smooth_problem_stays_banded():
    """The term couples four consecutive middle points: the banded interior-point method still
    solves the long corridor's QP, to Clarabel's objective."""
    from hybridplan.smoothing.backends import clarabel_solve
    from hybridplan.smoothing.banded import solve_banded
    from hybridplan.world.generators import corridor_world

    w = world_from_dict(corridor_world(70))
    cor = _corridor(w)
    prob = build_pwb(cor, w.start.xy, w.goal.xy, w.lam, 2, w.start.yaw, w.goal.yaw, smoothness=5.0)
    qp = prob.qp
    assert qp.n > 300
    ok, x, _, status = solve_banded(qp.P, qp.q, qp.C, qp.l, qp.u, max_bandwidth=12)
    assert ok, status
    okc, xc, _, stc = clarabel_solve(qp)
    assert okc, stc
    assert qp.objective(x) == pytest.approx(qp.objective(xc), rel=1e-7, abs=1e-7)
    assert max(qp.residuals(x)) <= 1e-9


def test_smoothness_metrics_in_blocks_equal_the_whole_array():
    """A path longer than one block (300 segments x 200 samples, blocks of 20 000): sign
    changes and jumps across block boundaries, the integral, against the whole-array formulas
    written here."""
    from hybridplan.curves import BezierCurve
    from hybridplan.evaluation.metrics import SMOOTHNESS_BLOCK, smoothness_metrics

    rng = np.random.default_rng(7)
    P = rng.normal(size=(300, 3, 2))
    P[1:, 0] = P[:-1, 2]
    dirs = rng.choice([-1, 1], size=300)
    curve = BezierCurve(P, directions=dirs)
    assert 300 * 200 > 2 * SMOOTHNESS_BLOCK
    t = np.linspace(0.0, 1.0, 200)[None, :, None]
    a, b = (P[:, 1] - P[:, 0])[:, None], (P[:, 2] - P[:, 1])[:, None]
    d1 = 2.0 * ((1.0 - t) * a + t * b)
    d2 = 2.0 * (b - a)
    speed = np.sqrt(d1[..., 0] ** 2 + d1[..., 1] ** 2)
    kappa = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / speed**3 * dirs[:, None]
    seq = kappa.ravel()
    s = np.sign(seq[np.abs(seq) > 0.05])
    jumps = np.abs(kappa[1:, 0] - kappa[:-1, -1])
    f = kappa**2 * speed
    got = smoothness_metrics(curve)
    assert got["kappa_sign_changes_per_10m"] == pytest.approx(
        10.0 * np.count_nonzero(s[1:] != s[:-1]) / curve.length, rel=1e-12
    )
    assert got["max_kappa_jump"] == pytest.approx(jumps.max(), rel=1e-9)
    assert got["mean_kappa_jump"] == pytest.approx(jumps.mean(), rel=1e-9)
    assert got["integral_kappa2"] == pytest.approx(
        np.sum(0.5 * (f[:, 1:] + f[:, :-1])) / 199, rel=1e-9
    )
