"""OMPL routes: every planner and space, validity with FCL, seeds, errors, path_to_array."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import textwrap

import factory
import numpy as np
import pytest

from hybridplan.errors import RoutingError
from hybridplan.routing.collision import FootprintChecker
from hybridplan.routing.ompl_route import PLANNERS, Route, path_to_array, plan_route
from hybridplan.world.model import Pose

FAST = 0.2  # [s] time limit of the optimising planners


@pytest.fixture(scope="module")
def world():
    """10 x 6 m box, one 2 m square between start and goal, car-like footprint."""
    return factory.build(factory.footprint_robot())


def one_square(**over):
    """factory.one_square() with keys overridden."""
    data = factory.one_square()
    data.update(over)
    return factory.build(data)


def dense_poses(states: np.ndarray, step: float = 0.01) -> np.ndarray:
    """Poses along straight-xy, shortest-arc-yaw motions between states, every ``step`` m."""
    out = [states[:1]]
    for a, b in zip(states[:-1], states[1:], strict=True):
        n = max(2, math.ceil(np.linalg.norm(b[:2] - a[:2]) / step) + 1)
        t = np.linspace(0.0, 1.0, n)[1:, None]
        dyaw = math.remainder(b[2] - a[2], 2 * math.pi)
        out.append(np.column_stack([a[:2] + t * (b[:2] - a[:2]), a[2] + t[:, 0] * dyaw]))
    return np.vstack(out)


def assert_route_valid(world, route: Route, between: float):
    """States keep the safety margin; densely sampled motions keep ``between`` [m]."""
    assert isinstance(route, Route)
    np.testing.assert_allclose(route.points[0], world.start.xy, atol=1e-9)
    np.testing.assert_allclose(route.points[-1], world.goal.xy, atol=1e-9)
    np.testing.assert_array_equal(route.points, route.states[:, :2])
    on_states = FootprintChecker(world, inflate=world.safety_margin)
    assert all(on_states.is_valid(*s) for s in route.states.tolist())
    clearance = FootprintChecker(world).clearances(dense_poses(route.states))
    assert clearance.min() >= between, clearance.min()
    xy_length = np.sum(np.linalg.norm(np.diff(route.points, axis=0), axis=1))
    assert route.length >= np.linalg.norm(world.goal.xy - world.start.xy) - 1e-9
    assert route.length == pytest.approx(xy_length, rel=0.02)
    assert route.plan_time > 0 and route.checks > 0


@pytest.mark.parametrize("planner", sorted(PLANNERS))
def test_each_planner_finds_a_valid_route(world, planner):
    route = plan_route(world, planner=planner, time_limit=FAST, seed=1)
    assert route.planner == planner and route.space == "se2"
    assert_route_valid(world, route, between=0.5 * world.safety_margin)


def test_rrtconnect_stops_at_first_solution(world):
    """Stopping at the first solution makes the answer independent of the time limit: the
    same seed gives the same route, check for check, with a 5 s and a 20 s limit (a planner
    that used its time would differ between runs)."""
    a = plan_route(world, time_limit=5.0, seed=4)
    b = plan_route(world, time_limit=20.0, seed=4)
    assert a.checks == b.checks
    assert np.array_equal(a.states, b.states)


def test_planner_names_are_case_insensitive(world):
    assert plan_route(world, planner=" RRTConnect ", seed=2).planner == "rrtconnect"


@pytest.mark.parametrize("space", ["reedsshepp", "dubins"])
def test_curved_spaces(world, space):
    route = plan_route(world, space=space, seed=4)
    assert route.space == space
    # The states sample the curves densely: consecutive states a few cm apart.
    assert np.max(np.linalg.norm(np.diff(route.points, axis=0), axis=1)) < 0.2
    assert_route_valid(world, route, between=0.25 * world.safety_margin)
    # Heading follows the direction of travel (forward, or backward for Reeds-Shepp).
    d = np.diff(route.points, axis=0)
    moving = np.linalg.norm(d, axis=1) > 1e-6
    heading = np.column_stack([np.cos(route.states[:-1, 2]), np.sin(route.states[:-1, 2])])
    cos = np.sum(d * heading, axis=1)[moving] / np.linalg.norm(d[moving], axis=1)
    assert np.all(np.abs(cos) > 0.9)
    if space == "dubins":
        assert np.all(cos > 0.9)


def test_rrtstar_with_reedsshepp(world):
    route = plan_route(world, planner="rrtstar", space="reedsshepp", time_limit=FAST)
    assert_route_valid(world, route, between=0.25 * world.safety_margin)


def test_dubins_refuses_symmetric_only_planners(world):
    with pytest.raises(RoutingError, match="rrtconnect"):
        plan_route(world, planner="prmstar", space="dubins", time_limit=FAST)


def test_point_and_disc_robots():
    for robot in ({"radius": 0.0}, {"radius": 0.3}):
        w = one_square(robot=robot)
        assert_route_valid(w, plan_route(w, seed=5), between=0.5 * w.safety_margin)


def test_same_seed_same_route_in_process(world):
    a = plan_route(world, seed=7)
    plan_route(world, seed=8)  # the generator has moved on in between
    try:  # whether RRT* finds a route in 0.05 s depends on the machine; either way it draws
        plan_route(world, planner="rrtstar", time_limit=0.05, seed=7)
    except RoutingError:
        pass
    b = plan_route(world, seed=7)
    np.testing.assert_array_equal(a.states, b.states)
    c = plan_route(world, seed=9)
    assert c.states.shape != a.states.shape or not np.array_equal(a.states, c.states)
    rs1 = plan_route(world, space="reedsshepp", seed=3)
    rs2 = plan_route(world, space="reedsshepp", seed=3)
    np.testing.assert_array_equal(rs1.states, rs2.states)


def test_start_and_goal_yaw():
    w = one_square(start=[1.0, 3.0, 1.0], goal=[9.0, 3.0])
    route = plan_route(w)
    assert route.states[0, 2] == pytest.approx(1.0)
    assert route.states[-1, 2] == pytest.approx(0.0)  # direction start -> goal
    w = one_square(start=[1.0, 3.0, math.pi], goal=[9.0, 3.0, -math.pi])
    route = plan_route(w)
    assert route.states[0, 2] == pytest.approx(-math.pi)  # [-pi, pi)
    assert route.states[-1, 2] == pytest.approx(-math.pi)
    w = one_square(start=[1.0, 1.0], goal=[9.0, 5.0])
    assert plan_route(w).states[0, 2] == pytest.approx(math.atan2(4.0, 8.0))


def test_start_pose_in_collision_is_reported(world):
    bad = dataclasses.replace(world, start=Pose(0.25, 3.0, 0.0))  # tail 0.15 m from the wall
    with pytest.raises(RoutingError, match="start pose"):
        plan_route(bad)


def test_free_heading_avoids_an_obstacle_in_front(world):
    # 0.6 m left of the square, facing the goal (+x) the nose is 0.15 m from it, inside the
    # 0.2 m margin: the nearest heading that fits is chosen instead.
    w = dataclasses.replace(world, start=Pose(3.4, 3.0, None))
    checker = FootprintChecker(w, inflate=w.safety_margin)
    assert not checker.is_valid(3.4, 3.0, 0.0)
    route = plan_route(w)
    assert checker.is_valid(*route.states[0])
    assert 0 < abs(route.states[0, 2]) <= math.pi / 2


def test_unknown_planner_lists_valid_names(world):
    with pytest.raises(RoutingError) as err:
        plan_route(world, planner="astar")
    for name in PLANNERS:
        assert name in str(err.value)
    with pytest.raises(RoutingError, match="se2"):
        plan_route(world, space="r2")


@pytest.mark.parametrize(
    "kwargs", [{"time_limit": 0}, {"time_limit": float("nan")}, {"seed": -1}, {"seed": 1.5}]
)
def test_bad_arguments(world, kwargs):
    with pytest.raises(RoutingError):
        plan_route(world, **kwargs)


def enclosed_goal_world():
    """The goal (8, 3) sits in a closed 2.6 m box of 0.2 m walls."""
    walls = [
        factory.rect(6.7, 1.7, 9.3, 1.9),
        factory.rect(6.7, 4.1, 9.3, 4.3),
        factory.rect(6.7, 1.7, 6.9, 4.3),
        factory.rect(9.1, 1.7, 9.3, 4.3),
    ]
    return factory.build(factory.base(obstacles=walls, goal=[8.0, 3.0, 0.0]))


def test_no_route_raises():
    with pytest.raises(RoutingError, match=r"OMPL RRTConnect found no route in 0.2 s"):
        plan_route(enclosed_goal_world(), time_limit=0.2)


def test_route_value_object(world):
    route = plan_route(world)
    with pytest.raises(dataclasses.FrozenInstanceError):
        route.length = 0.0
    with pytest.raises(ValueError):
        route.points[0, 0] = 1.0  # read-only arrays
    d = json.loads(json.dumps(route.to_dict()))
    assert d["planner"] == "rrtconnect" and len(d["states"]) == len(route.states)
    with pytest.raises(RoutingError):
        Route(
            points=np.zeros((3, 2)),
            states=np.zeros((2, 3)),
            planner="x",
            space="se2",
            plan_time=0.0,
            length=0.0,
        )


def test_no_leak_messages_and_quiet_stdout():
    """Planning (including a failure) prints nothing, and no "nanobind: leaked" at exit."""
    script = textwrap.dedent(
        """
        import sys
        sys.path.insert(0, sys.argv[1])
        import factory
        from hybridplan.errors import RoutingError
        from hybridplan.routing.ompl_route import plan_route
        w = factory.build(factory.footprint_robot())
        route = plan_route(w)
        plan_route(w, planner="prmstar", time_limit=0.05)
        plan_route(w, space="dubins")
        plan_route(w, seed=3)  # re-seeding after sampling started
        w2 = factory.build(factory.base(obstacles=[factory.rect(6, 0, 6.5, 6)]))
        try:
            plan_route(w2, time_limit=0.05)
        except RoutingError as e:
            kept = e  # a live exception at exit must not keep OMPL objects alive
        """
    )
    tests_dir = str(__import__("pathlib").Path(__file__).resolve().parent)
    proc = subprocess.run(
        [sys.executable, "-c", script, tests_dir], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert "leaked" not in proc.stdout + proc.stderr
    assert proc.stdout == ""
    assert proc.stderr == ""


def test_import_does_not_load_ompl():
    code = (
        "import sys, hybridplan.routing.ompl_route, hybridplan.routing.cells, "
        "hybridplan.routing.collision; print('ompl' in sys.modules, 'fcl' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["False", "False"]


# --------------------------------------------------------------------------- path_to_array


def _ompl_se2_path():
    from ompl import base as ob
    from ompl import geometric as og

    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(10.0)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
    si.setup()
    path = og.PathGeometric(si)
    poses = [(1.0, 2.0, 0.5), (3.0, 4.0, -1.0), (7.5, 1.25, 3.0)]
    for x, y, yaw in poses:
        s = space.allocState()
        s.setX(x)
        s.setY(y)
        s.setYaw(yaw)
        path.append(s)
    return path_to_array(path), np.array(poses), path.check()


def _ompl_realvector_path(dim: int, values):
    from ompl import base as ob
    from ompl import geometric as og

    space = ob.RealVectorStateSpace(dim)
    bounds = ob.RealVectorBounds(dim)
    bounds.setLow(-10.0)
    bounds.setHigh(10.0)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
    si.setup()
    path = og.PathGeometric(si)
    for v in values:
        s = space.allocState()
        for i, x in enumerate(v):
            s[i] = x
        path.append(s)
    return path_to_array(path)


def test_path_to_array_se2():
    arr, poses, valid = _ompl_se2_path()
    assert valid
    assert arr.shape == (3, 3)
    np.testing.assert_array_equal(arr, poses)


def test_path_to_array_realvector2():
    pts = [(0.0, 0.0), (1.5, -2.0), (4.0, 3.25), (-1.0, 9.0)]
    arr = _ompl_realvector_path(2, pts)
    assert arr.shape == (4, 2)
    np.testing.assert_array_equal(arr, pts)


def test_path_to_array_refuses_realvector3():
    with pytest.raises(RoutingError, match="not 2-D"):
        _ompl_realvector_path(3, [(0.0, 0.0, 0.0), (1.0, 1.0, 5.0), (2.0, 0.0, -3.0)])


def test_path_to_array_arrays():
    np.testing.assert_array_equal(path_to_array([[0, 1], [2, 3]]), [[0.0, 1.0], [2.0, 3.0]])
    assert path_to_array(np.zeros((5, 3))).shape == (5, 3)
    for bad, msg in [
        (np.zeros((4, 4)), "shape"),
        (np.zeros(6), "shape"),
        (np.zeros((0, 2)), "no points"),
        ([[0.0, np.nan]], "NaN"),
        ([[0.0, np.inf, 0.0]], "NaN"),
        ("abc", "expected"),
        ([[0, 1], [2]], "expected"),
    ]:
        with pytest.raises(RoutingError, match=msg):
            path_to_array(bad)


def test_a_polygon_footprint_keeps_ompls_motion_validator():
    from ompl import base as ob

    from hybridplan.routing.ompl_route import set_si_validity, state_space

    w = factory.build(factory.footprint_robot())
    si = ob.SpaceInformation(state_space(ob, "se2", 0.8, w.bounds))
    validity = set_si_validity(si, ob, w, FootprintChecker(w, inflate=w.safety_margin), "se2")
    assert validity.motions is None


def test_a_state_asked_again_gets_its_exact_answer():
    """The validity checker answers a state asked again (also through a copy) as the exact
    footprint test does, and counts every call."""
    from ompl import base as ob

    from hybridplan.routing.ompl_route import set_si_validity, state_space

    w = factory.build(factory.footprint_robot())
    sp = state_space(ob, "se2", 0.8, w.bounds)
    si = ob.SpaceInformation(sp)
    validity = set_si_validity(si, ob, w, FootprintChecker(w, inflate=w.safety_margin), "se2")
    exact = FootprintChecker(w, inflate=w.safety_margin)
    rng = np.random.default_rng(3)
    xmin, ymin, xmax, ymax = w.bounds
    states = []
    for x, y, yaw in rng.uniform([xmin, ymin, -math.pi], [xmax, ymax, math.pi], (300, 3)):
        st = sp.allocState()
        st.setX(float(x))
        st.setY(float(y))
        st.setYaw(float(yaw))
        states.append(st)
    expected = [exact.is_valid(s.getX(), s.getY(), s.getYaw()) for s in states]
    first = [validity.isValid(s) for s in states]
    copies = []
    for s in states:
        c = sp.allocState()
        sp.copyState(c, s)
        copies.append(c)
    again = [validity.isValid(c) for c in copies]
    assert first == expected == again
    assert 0 < sum(expected) < len(expected) and validity.calls == 2 * len(states)


@pytest.mark.parametrize(
    "robot, space",
    [("disc", "se2"), ("point", "se2"), ("disc", "reedsshepp"), ("disc", "dubins")],
)
def test_motion_checks_answer_as_the_discrete_check(robot, space):
    """The motion validator answers as OMPL's discrete check does: the end state and the
    states at i / n of the way, each tested exactly (here with a checker that has no validity
    bounds), on random motions and on short motions grazing the obstacles, in straight (SE(2))
    and curved spaces."""
    from ompl import base as ob

    from hybridplan.routing.ompl_route import set_si_validity, state_space

    data = factory.two_squares_gap(0.8)
    if robot == "disc":
        data["robot"] = {"radius": 0.3}
    w = factory.build(data)
    sp = state_space(ob, space, 0.8, w.bounds)
    si = ob.SpaceInformation(sp)
    fast = FootprintChecker(w, inflate=w.safety_margin)
    validity = set_si_validity(si, ob, w, fast, space)
    si.setup()
    exact = FootprintChecker(w, inflate=w.safety_margin)
    exact._centre = None  # the exact test only

    def reference(s1, s2) -> bool:
        n = sp.validSegmentCount(s1, s2)
        states = [s2]
        for i in range(1, n):
            st = sp.allocState()
            sp.interpolate(s1, s2, i / n, st)
            states.append(st)
        return all(exact.is_valid(s.getX(), s.getY(), s.getYaw()) for s in states)

    rng = np.random.default_rng(5)
    xmin, ymin, xmax, ymax = w.bounds
    corners = np.vstack(w.obstacles)
    answers, expected, pairs = [], [], []
    for k in range(600):
        s1, s2 = sp.allocState(), sp.allocState()
        a = rng.uniform([xmin, ymin, -math.pi], [xmax, ymax, math.pi])
        if k % 2:  # a short motion next to an obstacle's corner
            c = corners[rng.integers(len(corners))]
            a[:2] = c + rng.uniform(-0.8, 0.8, 2)
            b = a + rng.uniform([-0.6, -0.6, -1.0], [0.6, 0.6, 1.0])
        else:
            b = rng.uniform([xmin, ymin, -math.pi], [xmax, ymax, math.pi])
        b[2] = math.remainder(b[2], 2 * math.pi)
        for st, (x, y, yaw) in ((s1, a), (s2, b)):
            st.setX(float(np.clip(x, xmin, xmax)))
            st.setY(float(np.clip(y, ymin, ymax)))
            st.setYaw(float(yaw))
        if not exact.is_valid(s1.getX(), s1.getY(), s1.getYaw()):
            continue  # OMPL checks motions from valid states only
        answers.append(validity.motions.checkMotion(s1, s2))
        expected.append(reference(s1, s2))
        pairs.append((s1, s2))
    assert len(answers) > 150
    assert answers == expected
    assert 0 < sum(answers) < len(answers)  # both answers occur
    # asked again (as OMPL's simplification does), each motion gets the answer it got,
    # also from copies of its states
    again = []
    for s1, s2 in pairs:
        c1, c2 = sp.allocState(), sp.allocState()
        sp.copyState(c1, s1)
        sp.copyState(c2, s2)
        again.append(validity.motions.checkMotion(c1, c2))
    assert again == expected
