"""Driving with gears: TOPPRA per gear segment, pure pursuit forward and in reverse, the
adaptive look-ahead, the robot keys, the plots and the blocking gap.

The test curves are built by hand: a three-point turn is a forward arc, a reverse arc and a
forward arc of radius 1 m (quadratic Bezier segments of 20 degrees, P1 at the intersection of
the end tangents), whose tangent legs are anti-parallel at the two cusps. The checks use
their own geometry (dense samples, finite differences, shapely), not the library's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from factory import base, build, rect
from test_timing import arc_pwb, straight_pwb, wiggly_pwb

import hybridplan as hp
from hybridplan.curves import BezierCurve, Polyline
from hybridplan.errors import TimingError, TrackingError, WorldError
from hybridplan.timing import time_parameterize
from hybridplan.tracking.lookahead import AdaptiveLookahead
from hybridplan.tracking.pure_pursuit import start_pose, track
from hybridplan.world.model import Robot

WORLDS = Path(__file__).resolve().parents[1] / "worlds"
FULL = Robot(max_accel=0.5, max_lat_accel=0.8, max_steering_rate=math.radians(60))

# --------------------------------------------------------------------------- hand-made curves


def arc_segments(p, phi: float, kappa: float, theta: float, M: int):
    """``M`` quadratic segments of a circular arc from ``p`` with travel direction ``phi``
    [rad], signed curvature ``kappa`` [1/m] and sweep ``theta`` [rad]; and the end direction."""
    c = np.asarray(p, float) + (1.0 / kappa) * np.array([-math.sin(phi), math.cos(phi)])
    sgn = 1.0 if kappa > 0 else -1.0

    def on(psi: float, scale: float = 1.0) -> np.ndarray:
        return c + scale / kappa * np.array([math.sin(psi), -math.cos(psi)])

    segs = []
    for k in range(M):
        a0, a1 = phi + sgn * theta * k / M, phi + sgn * theta * (k + 1) / M
        segs.append([on(a0), on(0.5 * (a0 + a1), 1.0 / math.cos(0.5 * (a1 - a0))), on(a1)])
    return np.array(segs), phi + sgn * theta


def three_point_turn(R: float = 1.0, thetas=(90.0, 45.0, 45.0)) -> BezierCurve:
    """Forward, reverse, forward arcs of radius ``R`` [m] sweeping ``thetas`` [deg] (22.5
    degrees per segment): the heading turns by their sum (180 degrees by default)."""
    segs, dirs, p, phi = [], [], np.array([1.0, 1.0]), 0.0
    for d, th in zip((1, -1, 1), thetas, strict=True):
        M = max(1, round(th / 22.5))
        s, phi_end = arc_segments(p, phi, 1.0 / R, math.radians(th), M)
        segs.append(s)
        dirs += [d] * M
        p, phi = s[-1, 2], phi_end + math.pi  # cusp: same point, travel direction reversed
    return BezierCurve(np.concatenate(segs), dirs)


def dense_distance(curve, pts: np.ndarray, n: int = 400) -> np.ndarray:
    """Distance [m] of each point to a dense polygon of ``curve`` (independent checker)."""
    P = curve.control_points
    t = np.linspace(0.0, 1.0, n)[:, None, None]
    S = (1 - t) ** 2 * P[:, 0] + 2 * (1 - t) * t * P[:, 1] + t**2 * P[:, 2]  # (n, M, 2)
    S = S.transpose(1, 0, 2).reshape(-1, 2)  # segment by segment, in order along the curve
    line = shapely.LineString(S)
    return shapely.distance(shapely.points(pts), line)


def bezier_curvature(P: np.ndarray, seg: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Signed curvature of segment ``seg`` at local ``t``, written out from the control points."""
    Q = P[seg]
    d1 = 2 * ((1 - t)[:, None] * (Q[:, 1] - Q[:, 0]) + t[:, None] * (Q[:, 2] - Q[:, 1]))
    d2 = 2 * (Q[:, 2] - 2 * Q[:, 1] + Q[:, 0])
    cr = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return cr / np.linalg.norm(d1, axis=1) ** 3


def test_three_point_turn_is_what_it_says():
    c = three_point_turn()
    P = c.control_points
    assert c.n_cusps == 2 and c.directions.tolist() == [1, 1, 1, 1, -1, -1, 1, 1]
    assert np.linalg.norm(c(c.s_max) - c(0.0)) > 0.5  # it does not come back to the start
    assert c.max_curvature < Robot().kappa_max
    for k in (4, 6):  # cusps: shared joint, anti-parallel legs
        a, b = P[k - 1, 2] - P[k - 1, 1], P[k, 1] - P[k, 0]
        assert np.allclose(P[k - 1, 2], P[k, 0])
        assert np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)) == pytest.approx(-1.0)
    d = c.to_dict()
    assert d["directions"] == c.directions.tolist() and len(d["directions"]) == len(P)
    assert Polyline(np.eye(3)[:, :2]).to_dict()["directions"] == [1, 1]


# --------------------------------------------------------------------------- timing


@pytest.mark.parametrize("robot", [Robot(), FULL], ids=["speed", "all-limits"])
def test_timing_stops_at_cusps_and_signs_speed(robot):
    c = three_point_turn()
    tr = time_parameterize(c, robot)
    assert len(tr.cusp_times) == 2 and np.all(np.diff(tr.t) > 0)
    for tc in tr.cusp_times:
        i = int(np.argmin(np.abs(tr.t - tc)))
        assert tr.t[i] == pytest.approx(tc, abs=1e-12)
        assert abs(tr.v[i]) < 1e-6
        assert np.allclose([tr.x[i], tr.y[i]], c(round(tr.s[i])), atol=1e-9)
    rev = (tr.s > 4 + 1e-9) & (tr.s < 6 - 1e-9)
    fwd = (tr.s < 4 - 1e-9) | (tr.s > 6 + 1e-9)
    inner = np.abs(tr.v) > 1e-6
    assert np.all(tr.v[rev & inner] < 0) and np.all(tr.v[fwd & inner] > 0)
    # the reverse speed limit, on the TOPPRA grid and on the samples (finite differences)
    assert tr.limit_ratios["reverse_speed"] <= 1 + 1e-6
    assert tr.limit_ratios["speed"] <= 1 + 1e-6
    fd = np.linalg.norm(np.diff(np.c_[tr.x, tr.y], axis=0), axis=1) / np.diff(tr.t)
    mid = 0.5 * (tr.s[1:] + tr.s[:-1])
    assert fd[(mid > 4) & (mid < 6)].max() <= robot.reverse_speed_limit * (1 + 1e-3)
    assert fd.max() <= robot.max_speed * (1 + 1e-3)
    assert fd[(mid > 4) & (mid < 6)].max() > 0.9 * robot.reverse_speed_limit or robot is FULL
    # yaw is the body heading: continuous across the cusps, the velocity times the gear
    assert np.abs(np.diff(tr.yaw)).max() < 0.05
    vel = np.diff(np.c_[tr.x, tr.y], axis=0)
    moving = np.linalg.norm(vel, axis=1) > 1e-6
    yaw_mid = 0.5 * (tr.yaw[1:] + tr.yaw[:-1])
    sgn = np.sign(tr.v[1:] + tr.v[:-1])
    body = np.c_[np.cos(yaw_mid), np.sin(yaw_mid)] * sgn[:, None]
    cos = np.einsum("ij,ij->i", body, vel) / np.maximum(np.linalg.norm(vel, axis=1), 1e-300)
    assert cos[moving & (sgn != 0)].min() > 0.99


def test_timing_limits_hold_per_gear_segment():
    c = three_point_turn(R=1.2)
    tr = time_parameterize(c, FULL)
    for k in ("speed", "lat_accel", "accel", "steering_rate", "reverse_speed"):
        assert tr.limit_ratios[k] <= 1 + 1e-3, k
    # independent: lateral acceleration and steering rate from the control points
    seg = np.minimum(np.floor(tr.s).astype(int), c.n_segments - 1)
    kap = bezier_curvature(c.control_points, seg, tr.s - seg)
    assert np.max(tr.v**2 * np.abs(kap)) <= FULL.max_lat_accel * (1 + 1e-2)
    delta = np.arctan(FULL.wheelbase * kap) * np.where(c.directions[seg] > 0, 1.0, -1.0)
    same = seg[1:] == seg[:-1]
    rate = np.abs(np.diff(delta)) / np.diff(tr.t)
    assert rate[same].max() <= FULL.max_steering_rate * (1 + 1e-2)
    assert tr.curvature_violations == []


def test_timing_forward_only_unchanged():
    """Known answers of the forward-only timing, recorded before the gears were added (on
    the uniform grid of 20 intervals per segment, then the default)."""
    for c, dur, vsum, n in (
        (wiggly_pwb(2), 25.837716922935137, 2037.1268673733211, 2585),
        (arc_pwb(3.0, 1.5 * math.pi, 12), 16.14558745948016, 1413.8584808838164, 1616),
        (Polyline(np.array([[0, 0], [4, 0], [4, 4], [8, 5.0]])), 16.382802147641335, None, 1640),
    ):
        tr = time_parameterize(c, FULL, n_per_segment=20)
        assert tr.duration == pytest.approx(dur, rel=1e-12) and len(tr.t) == n
        if vsum is not None:
            assert float(tr.v.sum()) == pytest.approx(vsum, rel=1e-12)
        assert tr.cusp_times == ()
        # a gear piece is timed as the curve on its own: the first run of a split curve
    c = three_point_turn()
    first = time_parameterize(BezierCurve(c.control_points[:4]), Robot())
    whole = time_parameterize(c, Robot())
    n = len(first.t)
    assert np.array_equal(whole.x[:n], first.x) and np.array_equal(whole.t[:n], first.t)


def test_default_grid_follows_the_turning():
    """The default grid puts its intervals where the segments turn: no more gridpoints than
    20 per segment (fewer on a gentle curve, as many on a tight arc), the same duration within
    0.05 %, every limit held on its grid."""
    cases = ((wiggly_pwb(2), True), (arc_pwb(3.0, 1.5 * math.pi, 12), False))
    for c, fewer in (*cases, (three_point_turn(), None)):
        uniform = time_parameterize(c, FULL, n_per_segment=20)
        tr = time_parameterize(c, FULL)
        assert tr.n_gridpoints <= uniform.n_gridpoints
        if fewer is not None:
            assert (tr.n_gridpoints < uniform.n_gridpoints) == fewer
        assert tr.duration == pytest.approx(uniform.duration, rel=5e-4)
        assert tr.duration >= uniform.duration * (1 - 1e-6)
        assert max(tr.limit_ratios.values()) <= 1 + 1e-6
    # a straight segment turns not at all: the fewest intervals, but the first and last
    # segments keep 20 (the robot leaves and comes to rest within their first interval)
    from hybridplan.timing.trajectory import MIN_PER_SEGMENT, turn_intervals

    counts = turn_intervals(straight_pwb(M=5), 20)
    assert counts.tolist() == [20, MIN_PER_SEGMENT, MIN_PER_SEGMENT, MIN_PER_SEGMENT, 20]


def test_all_reverse_and_no_reverse_robot():
    c = BezierCurve(straight_pwb().control_points, [-1] * 5)
    tr = time_parameterize(c, Robot(max_reverse_speed=0.3))
    assert tr.cusp_times == () and np.all(tr.v <= 0) and tr.v.min() == pytest.approx(-0.3)
    assert np.allclose(np.remainder(tr.yaw, 2 * math.pi), math.pi)
    with pytest.raises(TimingError, match="reverse"):
        time_parameterize(three_point_turn(), Robot(reverse=False))


# --------------------------------------------------------------------------- tracking


@pytest.mark.parametrize("lookahead", ["adaptive", "paper"])
def test_tracks_three_point_turn(lookahead):
    c = three_point_turn()
    robot = Robot()
    tk = track(c, robot, lookahead=lookahead)
    assert tk.reached_goal and not tk.timed_out
    assert len(tk.stop_times) == 2
    end = c(c.s_max)
    assert math.hypot(tk.x[-1] - end[0], tk.y[-1] - end[1]) < 0.05
    dev = dense_distance(c, np.c_[tk.x, tk.y])
    assert dev.max() < 0.1
    heading = math.remainder(float(tk.yaw[-1] - tk.yaw[0]) - math.pi, math.tau)
    assert abs(heading) < 0.35  # the turn turned the robot around
    # reversing between the stops, at rest at each stop, and the stops count in the time
    t = tk.t[:-1]
    v = tk.v[:-1]
    a, b = tk.stop_times
    assert np.all(v[(t > a + 0.15) & (t < b - 0.05)] <= 0) and np.any(v < 0)
    assert np.all(v[t < a - 1e-9] > 0) and np.all(v[t > b + 0.15] > 0)
    assert v[np.isclose(t, a)] == pytest.approx(0.0) and v[np.isclose(t, b)] == pytest.approx(0.0)
    dist = np.sum(np.abs(v) * 0.1)
    assert tk.execution_time >= dist / robot.max_speed + 2 * 0.1 - 1e-9
    # driven backwards: the displacement is against the heading on the reverse part
    rev = np.flatnonzero((t > a + 0.15) & (t < b - 0.05))
    dx = np.c_[tk.x[rev + 1] - tk.x[rev], tk.y[rev + 1] - tk.y[rev]]
    assert np.all(np.einsum("ij,ij->i", dx, np.c_[np.cos(tk.yaw[rev]), np.sin(tk.yaw[rev])]) < 0)
    m = hp.tracking_metrics(c, tk, robot)
    assert m["max_deviation"] == pytest.approx(dev.max(), abs=1e-5)
    assert m["final_heading_error"] < 0.35


def test_tracks_three_point_turn_following_its_profile():
    c = three_point_turn()
    tr = time_parameterize(c, FULL)
    tk = track(c, FULL, trajectory=tr, follow_speed_profile=True)
    assert tk.reached_goal and len(tk.stop_times) == 2
    assert np.abs(tk.v).max() <= FULL.max_speed + 1e-9
    rev = (tk.t > tk.stop_times[0] + 0.15) & (tk.t < tk.stop_times[1] - 0.05)
    assert -tk.v[rev].min() <= FULL.reverse_speed_limit + 1e-9
    assert dense_distance(c, np.c_[tk.x, tk.y]).max() < 0.1


def random_gear_path(rng) -> BezierCurve:
    """1 to 4 gear segments of 1 to 3 arcs each (|kappa| <= 0.8 kappa_max), cusps between."""
    segs, dirs, p, phi = [], [], np.zeros(2), 0.0
    d = int(rng.choice([1, -1]))
    for _ in range(int(rng.integers(1, 5))):
        for _ in range(int(rng.integers(1, 4))):
            k = float(rng.uniform(0.05, 1.6)) * float(rng.choice([1, -1]))
            th = float(rng.uniform(0.3, 1.5)) if abs(k) > 0.3 else float(rng.uniform(0.05, 0.5))
            M = max(1, math.ceil(th / math.radians(25)))
            s, phi = arc_segments(p, phi, k, th, M)
            segs.append(s)
            dirs += [d] * M
            p = s[-1, 2]
        d, phi = -d, phi + math.pi
    return BezierCurve(np.concatenate(segs), dirs)


def test_random_gear_paths_are_driven_closely():
    """Measured on 40 such paths: adaptive max deviation 0.109 m (paper rule: 0.563 m)."""
    rng = np.random.default_rng(1)
    robot = Robot()
    for _ in range(10):
        c = random_gear_path(rng)
        tk = track(c, robot)
        assert tk.reached_goal and len(tk.stop_times) == c.n_cusps
        assert dense_distance(c, np.c_[tk.x, tk.y]).max() < 0.15
        tr = time_parameterize(c, robot)
        assert len(tr.cusp_times) == c.n_cusps
        assert np.all(np.diff(tr.t) > 0) and tr.limit_ratios["speed"] <= 1 + 1e-6


def test_reverse_straight_line_and_start_pose():
    c = BezierCurve(straight_pwb().control_points, [-1] * 5)
    assert start_pose(c)[2] == pytest.approx(math.pi)
    tk = track(c, Robot(), lookahead="paper")
    assert tk.reached_goal and np.max(np.abs(tk.y)) < 1e-9
    assert np.all(tk.v[:-1] == -Robot().reverse_speed_limit)
    assert np.all(np.diff(tk.x) >= 0)  # moving +x while facing -x
    assert tk.execution_time == pytest.approx(10.0 / 0.5, abs=0.1 + 1e-9)
    with pytest.raises(TrackingError, match="reverse"):
        track(c, Robot(reverse=False))
    with pytest.raises(TrackingError, match="lookahead"):
        track(c, Robot(), lookahead="nope")
    with pytest.raises(TrackingError, match="cusps"):
        track(three_point_turn(), Robot(), trajectory=time_parameterize(c, Robot()),
              follow_speed_profile=True)  # fmt: skip


def test_polyline_gears_and_reverse_end_heading():
    pl = Polyline(np.array([[0, 0], [3, 0], [4, 1], [1, 1.5], [-1, 1.5]]), [1, 1, -1, -1])
    tr = time_parameterize(pl, Robot())
    assert len(tr.cusp_times) == 1 and tr.v.min() < 0 < tr.v.max()
    assert [s for s, _ in tr.curvature_violations] == [1.0, 3.0]  # corners, not the cusp
    tk = track(pl, Robot())
    assert tk.reached_goal and len(tk.stop_times) == 1
    m = hp.tracking_metrics(pl, tk, Robot())
    # the last edge points -x and is driven in reverse: the robot ends facing +x
    assert abs(math.remainder(float(tk.yaw[-1]), math.tau)) < 0.1
    assert m["final_heading_error"] < 0.1 and m["final_position_error"] < 0.05


def test_forward_paper_tracking_unchanged():
    """Known answers of the paper's tracker, recorded before the gears were added."""
    cases = (
        (wiggly_pwb(2), (19.400000000000002, 18.980632816355357, -1.771999093811356,
                         -1.3106402431214852), (23.700000000000003, -5.143493359260123)),
        (arc_pwb(3.0, 1.5 * math.pi, 12), (14.100000000000001, -2.999754268551906,
                                           3.0396150551112293, 16.490724690211735),
         (15.700000000000001, 18.339064932674294)),
        (Polyline(np.array([[0, 0], [4, 0], [4, 4], [8, 5.0]])),
         (11.3, 7.95368186541453, 4.994686151487554, 0.3551845362987003),
         (14.600000000000001, 0.9869268338382478)),
    )  # fmt: skip
    for c, (T, x, y, ssum), (T2, ssum2) in cases:
        tk = track(c, FULL, lookahead="paper")
        got = (tk.execution_time, tk.x[-1], tk.y[-1], float(tk.steer.sum()))
        assert got == pytest.approx((T, x, y, ssum), rel=1e-12, abs=1e-12)
        tr = time_parameterize(c, FULL, n_per_segment=20)  # the grid of the known answers
        tk = track(c, FULL, trajectory=tr, follow_speed_profile=True, lookahead="paper")
        assert (tk.execution_time, float(tk.steer.sum())) == pytest.approx((T2, ssum2), rel=1e-12)


def test_adaptive_lookahead_regulation():
    a = AdaptiveLookahead()
    r = Robot()
    lo, hi = a.distances(r)
    assert (lo, hi) == pytest.approx((0.4, 1.5), rel=1e-3)
    assert a.distance(1.0, r) == pytest.approx(0.8) and a.distance(10.0, r) == hi
    assert a.speed(1.0, math.inf, math.inf, r) == 1.0
    assert a.speed(1.0, 0.5, math.inf, r) == pytest.approx(0.5, rel=1e-3)  # R = 1 turning radius
    assert a.speed(1.0, 1e-3, math.inf, r) == pytest.approx(a.min_speed_fraction)
    assert a.speed(1.0, math.inf, 0.0, r) == pytest.approx(a.approach_min_fraction)
    with pytest.raises(TrackingError, match="max_distance"):
        AdaptiveLookahead(min_distance=2.0, max_distance=1.0)
    # into a tight corner (straight, quarter circle of 0.6 m, straight) the adaptive tracker
    # cuts the turn less than the paper's 1.5 m look-ahead (measured 0.063 m against 0.178 m)
    a_s, _ = arc_segments([3.0, 0.0], 0.0, 1 / 0.6, math.pi / 2, 4)
    e = a_s[-1, 2]
    c = BezierCurve(
        np.concatenate(
            [[[[0.0, 0.0], [1.5, 0.0], [3.0, 0.0]]], a_s, [[e, e + [0.0, 1.5], e + [0.0, 3.0]]]]
        )
    )
    tp = track(c, r, lookahead="paper")
    tk = track(c, r)
    assert tk.reached_goal and tp.reached_goal
    d_paper = dense_distance(c, np.c_[tp.x, tp.y]).max()
    assert dense_distance(c, np.c_[tk.x, tk.y]).max() < 0.5 * d_paper


def _footprint_clearance(world, tk) -> float:
    """Smallest distance [m] of the driven robot (disc, or footprint polygon at each pose) to
    the obstacles and the bounds (shapely); asserts it never overlaps them."""
    fp = world.robot.footprint
    if fp is None:
        shapes = shapely.points(np.c_[tk.x, tk.y])
        pad = world.robot.radius
    else:
        c, s = np.cos(tk.yaw)[:, None], np.sin(tk.yaw)[:, None]
        xs = tk.x[:, None] + c * fp[:, 0] - s * fp[:, 1]
        ys = tk.y[:, None] + s * fp[:, 0] + c * fp[:, 1]
        shapes = shapely.polygons(np.stack([xs, ys], axis=-1))
        pad = 0.0
    bound = shapely.box(*world.bounds)
    assert shapely.within(shapes, bound).all()
    d = shapely.distance(shapes, bound.exterior)
    if world.obstacles:
        obs = shapely.union_all([shapely.Polygon(o) for o in world.obstacles])
        assert not shapely.intersects(shapes, obs).any()
        d = np.minimum(d, shapely.distance(shapes, obs))
    return float(d.min()) - pad


@pytest.mark.parametrize("name", sorted(p.stem for p in WORLDS.glob("*.yaml")))
def test_default_tracker_keeps_bundled_pwb_paths_in_the_margin(name):
    w = hp.load_world(WORLDS / f"{name}.yaml")
    res = hp.solve(w, route="graph", track=False)
    assert res.ok
    tk = track(res.curve, w.robot)
    assert tk.reached_goal
    assert dense_distance(res.curve, np.c_[tk.x, tk.y]).max() < w.safety_margin
    assert _footprint_clearance(w, tk) > 0.0


# --------------------------------------------------------------------------- robot keys


def test_robot_keys():
    w = build(base(robot={"reverse": False, "max_reverse_speed": 0.4}))
    assert w.robot.reverse is False and w.robot.reverse_speed_limit == 0.4
    assert w.robot.to_dict()["reverse"] is False
    d = build(base()).robot
    assert d.reverse is True and d.reverse_speed_limit == pytest.approx(0.5 * d.max_speed)
    assert "reverse" not in d.to_dict() and "max_reverse_speed" not in d.to_dict()
    with pytest.raises(WorldError, match=r"robot\.reverse.*true or false.*'yes'"):
        build(base(robot={"reverse": "yes"}), source="w.yaml")
    with pytest.raises(WorldError, match=r"w\.yaml.*robot\.max_reverse_speed.*> 0"):
        build(base(robot={"max_reverse_speed": -1.0}), source="w.yaml")


# --------------------------------------------------------------------------- plots and the gap


def test_plots_with_reverse_segments(tmp_path):
    from hybridplan.plotting.profiles import plot_profiles
    from hybridplan.plotting.world import plot_result
    from hybridplan.result import Result

    w = build(
        base(bounds=[-2.0, -2.0, 5.0, 4.0], goal=[3.0, 2.0], robot={"radius": 0.1}),
    )
    c = three_point_turn()
    res = Result("ok", "hand-made", "pwb", c, metrics={"path_length": c.length})
    res.tracking = track(c, w.robot)
    plot_result(w, res, tmp_path / "p.png")
    tr = time_parameterize(c, w.robot)
    fig = plot_profiles(tr, w.robot)
    ax = fig.axes[0]
    assert ax.get_ylim()[0] < -w.robot.reverse_speed_limit  # signed speed shown
    labels = [ln.get_label() for ln in ax.lines]
    assert "max reverse" in labels
    plot_profiles(tr, w.robot, tmp_path / "prof.png")
    assert (tmp_path / "p.png").stat().st_size > 0 and (tmp_path / "prof.png").stat().st_size > 0


def test_blocking_gap_and_infeasible_plot(tmp_path):
    from hybridplan.cells.diagnose import blocking_gap, blocking_place
    from hybridplan.plotting.world import new_axes, plot_gap

    w = build(base(obstacles=[rect(4.0, 0.0, 6.0, 2.85), rect(4.0, 3.15, 6.0, 6.0)]))
    gap = blocking_gap(w)
    assert gap.text == blocking_place(w)
    assert f"({gap.point[0]:.2f}, {gap.point[1]:.2f})" in gap.text
    assert 4.0 <= gap.point[0] <= 6.0 and gap.point[1] == pytest.approx(3.0, abs=0.05)
    assert gap.width == pytest.approx(0.3, abs=0.02) and gap.required == pytest.approx(0.4)
    res = hp.solve(w, route="graph", track=False)
    assert res.status == "infeasible" and gap.text in res.message
    fig, ax = new_axes(w)
    plot_gap(ax, w, res)
    marks = [ln for ln in ax.lines if ln.get_label().startswith("blocking gap")]
    assert len(marks) == 1 and np.allclose(marks[0].get_xydata()[0], gap.point)
    from hybridplan.plotting.world import plot_result

    plot_result(w, res, tmp_path / "inf.png")
    assert (tmp_path / "inf.png").stat().st_size > 0
