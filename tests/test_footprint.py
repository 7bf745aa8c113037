"""The body of an elongated robot along a curve: the independent check and the poses at load.

The checker here shares no code with hybridplan: poses from its own Bezier formula (heading
from a central finite difference of positions, times the gear), distances between convex
polygons from vertex-to-edge distances in NumPy.
"""

from __future__ import annotations

import math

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
    # facing the wall, the front (1.0 m) touches it: refused, with the footprint's distance
    with pytest.raises(WorldError, match=r"key 'start'.*footprint at this pose is 0\.000 m"):
        world_from_dict(_tugger_dict([1.0, 5.0, math.pi], [15.0, 5.0, 0.0]))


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


def test_accepted_pose_the_disc_corridors_cannot_hold_is_infeasible_with_a_reason():
    import hybridplan as hp

    w = world_from_dict(_tugger_dict([1.0, 5.0, 0.0], [15.0, 5.0, 0.0]))
    res = hp.solve(w, route="graph", track=False)
    assert res.status == "infeasible"
    assert "start's footprint keeps the margin" in res.message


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
