"""The body of an elongated robot along a curve: the independent check and the poses at load.

The checker here shares no code with hybridplan: poses from its own Bezier formula (heading
from a central finite difference of positions, times the gear), distances between convex
polygons from vertex-to-edge distances in NumPy.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hybridplan.curves import BezierCurve, Polyline
from hybridplan.errors import WorldError
from hybridplan.evaluation.evaluate import check
from hybridplan.evaluation.footprint import body_clearance
from hybridplan.world.model import Pose, Robot, World, world_from_dict

TUGGER = [[-0.2, -0.3], [1.0, -0.3], [1.0, 0.3], [-0.2, 0.3]]


def _tugger_world(bounds, obstacles=(), margin=0.1) -> World:
    """A world built without the load checks (the poses are not the point here)."""
    robot = Robot(footprint=np.array(TUGGER, float), wheelbase=0.8, max_steering=math.radians(40))
    return World(
        bounds=tuple(bounds),
        obstacles=tuple(np.array(o, float) for o in obstacles),
        start=Pose(1.0, 1.0, 0.0),
        goal=Pose(2.0, 1.0, 0.0),
        robot=robot,
        safety_margin=margin,
    )


# --------------------------------------------------------------------- the independent oracle


def _seg_dist(p, a, b):
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def _poly_dist(A, B):
    """Distance between two disjoint convex polygons (vertex-edge pairs both ways)."""
    best = math.inf
    for P, Q in ((A, B), (B, A)):
        for p in P:
            for k in range(len(Q)):
                best = min(best, _seg_dist(p, Q[k], Q[(k + 1) % len(Q)]))
    return best


def _overlap(A, B):
    """Separating-axis test of two convex polygons."""
    for P in (A, B):
        for k in range(len(P)):
            e = P[(k + 1) % len(P)] - P[k]
            n = np.array([-e[1], e[0]])
            a, b = A @ n, B @ n
            if a.max() < b.min() or b.max() < a.min():
                return False
    return True


def _oracle(bounds, obstacles, footprint, control_points, directions, n=400):
    """Smallest distance of the body to obstacles and bounds, sampled; -1 on any overlap
    (a body vertex inside an obstacle or outside the bounds; for the tests' shapes enough)."""
    F = np.asarray(footprint, float)
    xmin, ymin, xmax, ymax = bounds
    best = math.inf
    for P, g in zip(control_points, directions, strict=True):
        P = np.asarray(P, float)
        for t in np.linspace(0, 1, n + 1):
            pos = (1 - t) ** 2 * P[0] + 2 * (1 - t) * t * P[1] + t**2 * P[2]
            h = 1e-6
            t0, t1 = max(t - h, 0.0), min(t + h, 1.0)
            q0 = (1 - t0) ** 2 * P[0] + 2 * (1 - t0) * t0 * P[1] + t0**2 * P[2]
            q1 = (1 - t1) ** 2 * P[0] + 2 * (1 - t1) * t1 * P[1] + t1**2 * P[2]
            d = g * (q1 - q0)
            yaw = math.atan2(d[1], d[0])
            R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
            body = pos + F @ R.T
            slack = min(
                (body[:, 0] - xmin).min(),
                (xmax - body[:, 0]).min(),
                (body[:, 1] - ymin).min(),
                (ymax - body[:, 1]).min(),
            )
            if slack < 0:
                return -1.0
            best = min(best, slack)
            for obs in obstacles:
                obs = np.asarray(obs, float)
                if _overlap(body, obs):
                    return -1.0
                best = min(best, _poly_dist(body, obs))
    return best


# --------------------------------------------------------------------- the independent check


def test_straight_forward_and_reverse_bodies():
    """On a straight line the body leads (forward) or trails (reverse) the reference point."""
    w = _tugger_world([0, 0, 20, 4])
    line = [[[2.0, 2.0], [8.0, 2.0], [15.0, 2.0]]]
    fwd, _ = body_clearance(w, BezierCurve(np.array(line)))
    rev, pose = body_clearance(w, BezierCurve(np.array(line), directions=[-1]))
    # forward: the walls 2 - 0.3 = 1.7 m from the sides, the rear 0.2 m behind x = 2
    assert fwd == pytest.approx(1.7, abs=1e-9)
    # reverse: the body faces -x, so its front (1.0 m) reaches x = 1.0 at the start
    assert rev == pytest.approx(1.0, abs=1e-9)
    assert abs(abs(pose[2]) - math.pi) < 1e-9


@pytest.mark.parametrize("gear", [1, -1])
def test_turning_body_matches_oracle(gear):
    square = [[6.0, 5.0], [8.0, 5.0], [8.0, 7.0], [6.0, 7.0]]
    obstacles = [square, [[2.0, 6.2], [2.9, 7.1], [1.8, 8.0]]]
    w = _tugger_world([0, 0, 10, 10], obstacles)
    P = np.array([[[1.5, 1.5], [5.0, 1.5], [5.0, 4.0]], [[5.0, 4.0], [5.0, 6.5], [3.5, 8.0]]])
    dirs = [gear, gear]
    got, _ = body_clearance(w, BezierCurve(P, directions=dirs))
    want = _oracle(w.bounds, obstacles, TUGGER, P, dirs, n=800)
    # both sample (a vertex moves at most 1 cm between the library's samples)
    assert abs(got - want) <= 0.011


def test_polyline_body_each_edge_heading():
    w = _tugger_world([0, 0, 10, 10])
    pl = Polyline(np.array([[2.0, 2.0], [8.0, 2.0], [8.0, 8.5]]))
    got, pose = body_clearance(w, pl)
    # up the second edge the front reaches y = 9.5 at its end: 0.5 m from the top
    assert got == pytest.approx(0.5, abs=1e-9)
    assert pose[2] == pytest.approx(math.pi / 2)


def test_check_decides_by_the_body():
    """The disc (1.144 m) fails in a 2 m corridor; the body (0.7 m to the walls) decides."""
    w = _tugger_world([0, 0, 20, 2])
    curve = BezierCurve(np.array([[[2.0, 1.0], [8.0, 1.0], [15.0, 1.0]]]))
    chk = check(w, "pwl", curve, n_cells=1)
    assert chk.metrics["min_clearance"] < w.clearance
    assert chk.metrics["min_footprint_clearance_planned"] == pytest.approx(0.7, abs=1e-9)
    assert chk.status == "ok"
    # backing the same line from x = 1.05: the body's front passes the left wall
    bad = BezierCurve(np.array([[[1.05, 1.0], [8.0, 1.0], [15.0, 1.0]]]), directions=[-1])
    chk = check(w, "pwl", bad, n_cells=1)
    assert chk.status == "error"
    assert "footprint" in chk.message and "(1.05, 1.00)" in chk.message


def test_check_of_a_round_robot_has_no_body_key():
    w = World(bounds=(0, 0, 20, 4), obstacles=(), start=Pose(2, 2), goal=Pose(15, 2))
    chk = check(w, "pwl", BezierCurve(np.array([[[2.0, 2.0], [8.0, 2.0], [15.0, 2.0]]])), 1)
    assert chk.status == "ok" and "min_footprint_clearance_planned" not in chk.metrics


# --------------------------------------------------------------------- poses at load


def _tugger_dict(start, goal, obstacles=(), bounds=(0, 0, 20, 10)):
    return dict(
        bounds=list(bounds),
        obstacles=[list(map(list, o)) for o in obstacles],
        start=list(start),
        goal=list(goal),
        robot=dict(footprint=TUGGER, wheelbase=0.8, max_steering_deg=40),
        safety_margin=0.1,
    )


def test_pose_with_yaw_is_checked_with_the_footprint():
    """1.0 m from the left wall facing away: the body (0.2 m rear overhang) keeps 0.8 m, the
    disc (1.144 m) would not."""
    w = world_from_dict(_tugger_dict([1.0, 5.0, 0.0], [15.0, 5.0, 0.0]))
    assert w.start.yaw == 0.0
    # facing the wall, the front (1.0 m) touches it: refused, saying so; 5 cm further off,
    # with the footprint's distance
    with pytest.raises(WorldError, match=r"key 'start'.*footprint at this pose touches or"):
        world_from_dict(_tugger_dict([1.0, 5.0, math.pi], [15.0, 5.0, 0.0]))
    with pytest.raises(WorldError, match=r"key 'start'.*footprint at this pose is 0\.050 m"):
        world_from_dict(_tugger_dict([1.05, 5.0, math.pi], [15.0, 5.0, 0.0]))


def test_goal_between_shelves_and_backed_into_a_bay():
    shelves = [[[4, 0], [12, 0], [12, 4.2], [4, 4.2]], [[4, 5.8], [12, 5.8], [12, 10], [4, 10]]]
    # a 1.6 m aisle (y in [4.2, 5.8]): the 0.6 m body keeps 0.5 m to each side
    w = world_from_dict(_tugger_dict([1.0, 5.0, 0.0], [8.0, 5.0, 0.0], shelves))
    assert w.goal.xy.tolist() == [8.0, 5.0]
    # a 1.0 m wide bay, backed in (the body faces out of it, +y), 0.2 m to each side
    bay = [[[8, 0], [9, 0], [9, 2], [8, 2]], [[10, 0], [11, 0], [11, 2], [10, 2]]]
    world_from_dict(_tugger_dict([2.0, 5.0, 0.0], [9.5, 0.35, math.pi / 2], bay))
    # the same goal turned across the bay does not fit
    with pytest.raises(WorldError, match="key 'goal'.*footprint"):
        world_from_dict(_tugger_dict([2.0, 5.0, 0.0], [9.5, 0.35, 0.0], bay))


def test_pose_without_yaw_keeps_the_disc_and_says_why():
    with pytest.raises(WorldError, match=r"key 'start'.*1\.144 m.*give \[x, y, yaw\]"):
        world_from_dict(_tugger_dict([1.0, 5.0], [15.0, 5.0, 0.0]))


def test_round_robot_message_unchanged():
    d = _tugger_dict([0.2, 5.0, 0.0], [15.0, 5.0, 0.0])
    d["robot"] = {"radius": 0.3}
    msg = r"closer than safety_margin \+ robot size = 0\.400 m \(got"
    with pytest.raises(WorldError, match=msg):
        world_from_dict(d)


def test_accepted_pose_the_disc_corridors_cannot_hold_is_planned_with_the_footprint():
    import hybridplan as hp

    w = world_from_dict(_tugger_dict([1.0, 5.0, 0.0], [15.0, 5.0, 0.0]))
    res = hp.solve(w, route="graph", track=False)
    # the disc is boxed in at the start (its corridors cannot hold it): the footprint pass
    # is decided first, and the footprint's own regions hold the start
    first = res.attempts[0]
    assert first["what"] == "footprint gears first" and "boxed in" in first["reason"]
    assert res.status == "ok", res.message
    assert res.attempts[-1]["what"].startswith("footprint gear route")
    assert "boxed in" in res.metrics["footprint_pass"]
    d = _oracle(w.bounds, w.obstacles, TUGGER, res.curve.control_points, res.curve.directions)
    assert d >= w.safety_margin - 1e-6


# --------------------------------------------------------------------- the benchmark worlds


def test_aisle_worlds_fit_the_body_not_the_disc():
    from hybridplan.world.generators import aisle_world

    refused = 0
    for seed in range(9):
        d = aisle_world(seed)
        assert d == aisle_world(seed)  # deterministic
        assert d["name"].startswith(("aisle", "shelves", "bay")[seed % 3])
        fp = np.asarray(d["robot"]["footprint"])
        length, width = np.ptp(fp, axis=0)
        assert length >= 1.0 and width <= 0.8 and length > width
        w = world_from_dict(d)  # start and goal keep the margin with the body
        assert w.start.yaw is not None and w.goal.yaw is not None
        disc = dict(d, robot=dict(d["robot"], footprint=None))
        disc["robot"].pop("footprint")
        disc["robot"]["radius"] = w.robot.circumradius
        try:
            world_from_dict(disc)
        except WorldError:
            refused += 1
    assert refused >= 6  # most of them are refused for the disc of the same robot


# ------------------------------------------------------------- regions that know the heading


def _body_slack(bounds, obstacles, footprint, pose):
    """The oracle's distance of the body at one pose (-1 on any overlap)."""
    x, y, yaw = pose
    R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    body = np.array([x, y]) + np.asarray(footprint, float) @ R.T
    xmin, ymin, xmax, ymax = bounds
    best = min(
        (body[:, 0] - xmin).min(),
        (xmax - body[:, 0]).min(),
        (body[:, 1] - ymin).min(),
        (ymax - body[:, 1]).min(),
    )
    if best < 0:
        return -1.0
    for obs in obstacles:
        obs = np.asarray(obs, float)
        if _overlap(body, obs):
            return -1.0
        best = min(best, _poly_dist(body, obs))
    return best


def _rotated(F, th):
    c, s = np.cos(th), np.sin(th)
    F = np.asarray(F, float)
    return np.stack(
        [c[:, None] * F[:, 0] - s[:, None] * F[:, 1], s[:, None] * F[:, 0] + c[:, None] * F[:, 1]],
        -1,
    )


def test_cone_support_is_the_largest_support_over_the_cone():
    from hybridplan.smoothing.body import cone_support

    rng = np.random.default_rng(3)
    for _ in range(25):
        a, b, c, d = rng.uniform(0.1, 1.5, 4)
        F = np.array([[-a, -c], [b, -c], [b, d], [-a, d]])
        phi, alpha = rng.uniform(-math.pi, math.pi), rng.uniform(1e-3, 1.4)
        U = rng.normal(size=(6, 2))
        th = np.linspace(phi - alpha, phi + alpha, 20001)
        sampled = np.einsum("tkd,ud->utk", _rotated(F, th), U).max(axis=(1, 2))
        exact = cone_support(F, U, phi, alpha)
        assert np.all(exact >= sampled - 1e-12)  # never below a rotation's support
        assert np.all(exact <= sampled + 1e-6)  # and attained (to the sampling)


def test_swept_polygon_holds_every_rotated_footprint():
    from scipy.spatial import ConvexHull

    from hybridplan.smoothing.body import swept_polygon

    rng = np.random.default_rng(4)
    for _ in range(20):
        F = np.array(TUGGER) * rng.uniform(0.5, 2.0)
        phi, alpha = rng.uniform(-math.pi, math.pi), rng.uniform(1e-3, 1.2)
        hull = ConvexHull(swept_polygon(F, phi, alpha))
        V = _rotated(F, rng.uniform(phi - alpha, phi + alpha, 400)).reshape(-1, 2)
        assert (V @ hull.equations[:, :2].T + hull.equations[:, 2]).max() <= 1e-9


def _aisle(seed):
    from hybridplan.world.generators import aisle_world

    d = aisle_world(seed)
    return d, world_from_dict(d)


@pytest.mark.parametrize("seed", [1, 2])
def test_regions_keep_the_body_at_every_heading_of_their_cone(seed):
    """The anchor satisfies every row, and random reference points of each region at random
    headings of its cone keep the body the margin away (the oracle's own distances)."""
    from hybridplan.routing.gears import plan_gear_route
    from hybridplan.smoothing.anchor import fit_anchor
    from hybridplan.smoothing.body import body_of, body_regions
    from hybridplan.smoothing.gears import BODY_ARC_STEPS

    d, w = _aisle(seed)
    body = body_of(w)
    route = plan_gear_route(w, 2.0, 0, body=True)
    rng = np.random.default_rng(seed)
    checked = 0
    for seg in route.segments:
        for step in BODY_ARC_STEPS:
            P = fit_anchor(seg.states, seg.direction, route.rho, step).control_points
            corridor, runs = body_regions(w, P, seg.direction, body)
            if corridor is not None:
                break
        assert corridor is not None
        first = np.concatenate([[0], np.cumsum(runs)[:-1]])
        for H, b, (phi, alpha), i0, n in zip(
            corridor.H, corridor.b_in, corridor.cones, first, runs, strict=True
        ):
            pts = P[i0 : i0 + n].reshape(-1, 2)
            assert (pts @ H.T - b).max() <= 1e-9
            legs = np.concatenate(
                [P[i0 : i0 + n, 1] - P[i0 : i0 + n, 0], P[i0 : i0 + n, 2] - P[i0 : i0 + n, 1]]
            )
            off = (
                np.remainder(np.arctan2(legs[:, 1], legs[:, 0]) - phi + math.pi, 2 * math.pi)
                - math.pi
            )
            assert np.abs(off).max() <= alpha + 1e-9
            cand = pts[rng.integers(len(pts), size=60)] + rng.normal(scale=0.3, size=(60, 2))
            inside = cand[(cand @ H.T - b).max(axis=1) <= 0][:12]
            heading = phi + (0.0 if seg.direction > 0 else math.pi)
            for p in inside:
                yaw = heading + rng.uniform(-alpha, alpha)
                slack = _body_slack(w.bounds, d["obstacles"], body.footprint, (*p, yaw))
                assert slack >= w.safety_margin - 1e-9
                checked += 1
    assert checked >= 50


def _kappa(P, n=200):
    """Peak curvature of quadratic Bezier segments (own formula)."""
    t = np.linspace(0, 1, n)[:, None]
    out = 0.0
    for p in np.asarray(P, float):
        d1 = 2 * ((1 - t) * (p[1] - p[0]) + t * (p[2] - p[1]))
        d2 = 2 * (p[2] - 2 * p[1] + p[0])
        cross = np.abs(d1[:, 0] * d2[1] - d1[:, 1] * d2[0])
        out = max(out, float((cross / np.linalg.norm(d1, axis=1) ** 3).max()))
    return out


def test_issue_tugger_through_a_1_6_m_aisle_is_ok_and_drivable():
    """The issue's tugger (disc radius 1.04 m) through a 1.6 m straight aisle: infeasible with
    the disc (2.29 m needed), ok with the footprint; body, curvature and drive checked."""
    import hybridplan as hp

    shelves = [[[4, 0], [12, 0], [12, 4.2], [4, 4.2]], [[4, 5.8], [12, 5.8], [12, 10], [4, 10]]]
    w = world_from_dict(_tugger_dict([1.5, 5.0, 0.0], [15.0, 5.0, 0.0], shelves))
    res = hp.solve(w)
    assert res.status == "ok", res.message
    C = res.curve
    assert _oracle(w.bounds, shelves, TUGGER, C.control_points, C.directions) >= 0.1 - 1e-6
    assert _kappa(C.control_points) <= w.robot.kappa_max * (1 + 1e-6)
    assert res.metrics["min_footprint_clearance"] >= 0.0  # the driven body touched nothing
    assert res.metrics["reached_goal"] is True


@pytest.mark.parametrize("seed", [0, 2, 5])
def test_aisle_worlds_are_ok_with_the_body_kept_in_both_gears(seed):
    import hybridplan as hp

    d, w = _aisle(seed)
    res = hp.solve(w, track=False)
    assert res.status == "ok", res.message
    C = res.curve
    fp = d["robot"]["footprint"]
    assert _oracle(w.bounds, d["obstacles"], fp, C.control_points, C.directions, 150) >= 0.1 - 1e-6
    assert _kappa(C.control_points) <= w.robot.kappa_max * (1 + 1e-6)
    P = C.control_points
    assert np.abs(P[1:, 0] - P[:-1, 2]).max() <= 1e-9  # C0
    t0 = C.directions[0] * np.array([math.cos(d["start"][2]), math.sin(d["start"][2])])
    leg = P[0, 1] - P[0, 0]
    assert np.dot(leg, t0) / np.linalg.norm(leg) >= 1 - 1e-9  # the start heading and gear


def test_round_robot_never_takes_the_footprint_pass():
    import hybridplan as hp

    d = _tugger_dict(
        [1.0, 5.0, 0.0],
        [15.0, 5.0, 0.0],
        [[[4, 0], [12, 0], [12, 4.7], [4, 4.7]], [[4, 5.3], [12, 5.3], [12, 10], [4, 10]]],
    )
    d["robot"] = {"radius": 0.3, "wheelbase": 0.8, "max_steering_deg": 40}
    res = hp.solve(world_from_dict(d), track=False)
    assert res.status == "infeasible"
    assert not any("footprint" in a["what"] for a in res.attempts)


def test_bundled_tugger_bay_backs_in_with_the_body_kept():
    import hybridplan as hp
    from hybridplan.world.model import load_world

    path = Path(__file__).resolve().parents[1] / "worlds" / "footprint" / "tugger_bay.yaml"
    w = load_world(path)
    res = hp.solve(w)
    assert res.status == "ok", res.message
    C = res.curve
    assert C.n_cusps >= 1 and -1 in C.directions  # backed into the bay
    obstacles = [np.asarray(o) for o in w.obstacles]
    assert _oracle(w.bounds, obstacles, TUGGER, C.control_points, C.directions, 40) >= 0.1 - 1e-6


def test_a_drive_that_touches_is_repeated_with_the_tight_tracker_and_said():
    """aisle_world(4): the default look-ahead's drive cuts a turn into a shelf; the path is
    driven again with lookahead='tight' (recorded), and every driven pose keeps its body clear
    by the oracle's own distances."""
    import hybridplan as hp

    d, w = _aisle(4)
    res = hp.solve(w)
    assert res.status == "ok", res.message
    assert res.metrics.get("tracker") == "tight"
    assert any("lookahead='tight'" in x for x in res.warnings)
    assert res.metrics["tracker_retry"] == res.warnings[-1]
    poses = np.asarray(res.tracking.poses)[::5]
    fp = d["robot"]["footprint"]
    assert min(_body_slack(w.bounds, d["obstacles"], fp, p) for p in poses) >= 0.0
    # the same path with the tight rule asked for directly: no retry, the same drive
    again = hp.solve(w, lookahead="tight")
    assert again.status == "ok" and "tracker" not in again.metrics
    assert np.allclose(np.asarray(again.tracking.poses), np.asarray(res.tracking.poses))


def test_the_footprint_pass_keeps_the_deadline_and_says_so():
    """A forward-only tugger in an aisle world has no route (its dead end needs reversing):
    the footprint pass stops planning at the deadline and the result is a timeout, naming it."""
    import copy

    import hybridplan as hp
    from hybridplan.world.generators import aisle_world

    d = copy.deepcopy(aisle_world(300))
    d["robot"]["reverse"] = False
    res = hp.solve(world_from_dict(d), deadline=1.5)
    assert res.status == "timeout"
    assert "deadline of 1.5 s ran out in the footprint pass" in res.message
    assert "the deadline ran out" in res.message


def test_a_working_set_proxsuite_cannot_settle_does_not_eat_the_deadline():
    """random_heading_world(5) with a small car: a screened QP whose working set is infeasible
    ran ProxSuite's 4000 x 1500 iterations (18 s), three times, and the deadline ended the
    search before the gear route; with the screened solve's iterations bounded the full solve
    and the LP settle it, and the gear route gives an ok path that keeps the body clear."""
    import hybridplan as hp
    from hybridplan.world.generators import random_heading_world

    d = random_heading_world(5)
    d["robot"] = {
        "footprint": [[-0.1, -0.2], [0.5, -0.2], [0.5, 0.2], [-0.1, 0.2]],
        "wheelbase": 0.35,
        "max_steering_deg": 35,
    }
    w = world_from_dict(d)
    res = hp.solve(w, track=False)
    assert res.status == "ok", res.message
    assert not any(a["outcome"] == "timeout" for a in res.attempts)
    C = res.curve
    fp = d["robot"]["footprint"]
    obstacles = [np.asarray(o) for o in w.obstacles]
    assert (
        _oracle(w.bounds, obstacles, fp, C.control_points, C.directions, 60)
        >= w.safety_margin - 1e-6
    )


@pytest.mark.parametrize("seed", range(3))
def test_smallest_clearance_is_that_of_every_pose(seed):
    """The strided search gives the smallest clearance of every pose and the first pose that
    holds it, on consecutive poses along a path and on poses in no order, with overlaps."""
    from hybridplan.evaluation.footprint import footprint_clearances, smallest_clearance

    w = _tugger_world((0, 0, 12, 8), [[[4, 2], [6, 2], [6, 4], [4, 4]], [[8, 5], [9, 5], [9, 7]]])
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 3000)
    path = np.column_stack([1 + 10 * t, 3 + 2.5 * np.sin(4 * t + seed), 0.8 * np.cos(5 * t)])
    shuffled = np.column_stack(
        [rng.uniform(0, 12, 800), rng.uniform(0, 8, 800), rng.uniform(-math.pi, math.pi, 800)]
    )
    for poses in (path, shuffled, np.repeat(path[:400:50], 40, axis=0)):  # ties: equal poses
        ref = footprint_clearances(w, poses)
        d, k = smallest_clearance(w, poses)
        assert d == ref.min() and k == int(np.argmin(ref))


def test_subdivide_is_linspace_per_interval():
    """The footprint poses' parameter refinement gives, bit for bit, numpy's ``linspace`` on
    every interval (zero-length intervals and single parts included)."""
    from hybridplan.evaluation.footprint import subdivide

    rng = np.random.default_rng(7)
    for trial in range(300):
        n = int(rng.integers(2, 70))
        t = np.sort(rng.uniform(0.0, 1.0, n))
        t[0], t[-1] = 0.0, 1.0
        if trial % 5 == 0 and n > 3:
            t[2] = t[1]  # an interval of zero length
        k = rng.integers(1, 40, n - 1)
        ref = [np.linspace(t[j], t[j + 1], k[j] + 1)[:-1] for j in range(n - 1)]
        assert np.array_equal(subdivide(t, k), np.concatenate([*ref, t[-1:]]))
