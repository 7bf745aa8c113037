"""The test oracle itself: it must catch what it is meant to catch (hand-made curves)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from factory import base, square
from oracle import check


def _bez(P, directions=None):
    return SimpleNamespace(control_points=np.asarray(P, float), directions=directions)


WORLD = base(obstacles=[square(4.0, 2.0, 2.0)])  # start (1, 3, 0), goal (9, 3, 0)


def test_a_line_through_an_obstacle_is_caught():
    rep = check(WORLD, _bez([[[1, 3], [5, 3], [9, 3]]]))
    assert not rep.ok and rep.min_clearance < 0
    assert any("clearance" in p for p in rep.problems)


def test_a_clear_detour_with_a_kink_is_clear_but_not_c1():
    # below the square (y = 2 is its bottom edge): straight pieces at y = 1.5, headings 0
    P = [[[1, 3], [1.5, 3], [2, 2.5]], [[2, 2.5], [2.5, 2], [3, 1.5]]]
    P += [[[3, 1.5], [5, 1.5], [7, 1.5]], [[7, 1.5], [7.5, 2], [8, 2.5]]]
    P += [[[8, 2.5], [8.5, 3], [9, 3]]]
    rep = check(WORLD, _bez(P))
    assert rep.min_clearance > 0.2 and rep.c0 == 0.0
    # (2, 2.5) joins legs (0.5, -0.5) and (0.5, -0.5): C1; (3, 1.5): legs (0.5,-0.5), (2, 0)
    assert rep.c1 > 1.0 and not rep.ok
    assert rep.start_heading_error == 0.0 and rep.goal_heading_error == 0.0


def test_a_broken_joint_missed_goal_and_wrong_heading_are_caught():
    P = [[[1, 3], [1, 5], [3, 5]], [[3.1, 5], [5, 5], [8, 4]]]
    rep = check(WORLD, _bez(P))
    assert rep.c0 > 0.09 and rep.goal_error > 1.0
    assert abs(rep.start_heading_error - np.pi / 2) < 1e-12
    assert len(rep.problems) >= 4


def test_a_cusp_needs_anti_parallel_legs_and_reverse_heading():
    # forward to (3, 3), reverse back to the left: legs at the joint point in opposite ways
    P = [[[1, 3], [2, 3], [3, 3]], [[3, 3], [2, 3], [1.5, 3.5]]]
    w = base(goal=[1.5, 3.5, 0.0])
    good = check(w, _bez(P, directions=[1, -1]))
    assert good.c1 < 1e-12
    bad = check(w, _bez(P))  # the same curve read as forward only: C1 broken
    assert bad.c1 > 1.0
    # reversing, the body faces minus the last leg (-0.5, 0.5): angle -pi/4 against yaw 0
    assert abs(good.goal_heading_error - np.pi / 4) < 1e-12


def test_curvature_of_a_known_parabola():
    # B(t) = (2t, 2t^2) for P = (0,0),(1,0),(2,2): curvature at t=0 is |B'xB''|/|B'|^3 = 8/8 = 1
    w = base(start=[0.5, 0.5], goal=[2.5, 2.5])
    rep = check(w, _bez([[[0.5, 0.5], [1.5, 0.5], [2.5, 2.5]]]))
    assert abs(rep.max_curvature - 1.0) < 1e-12
