"""FootprintChecker (python-fcl) against shapely, an independent geometry library."""

from __future__ import annotations

import math

import factory
import numpy as np
import pytest
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon, box

from hybridplan.errors import RoutingError
from hybridplan.routing.collision import FootprintChecker
from hybridplan.world.model import world_from_dict

CAR = [[-0.1, -0.15], [0.45, -0.15], [0.45, 0.15], [-0.1, 0.15]]
PENTAGON = [[-0.2, -0.1], [0.3, -0.25], [0.5, 0.0], [0.3, 0.25], [-0.2, 0.1]]


def random_world(robot: dict, seed: int = 0, n: int = 10):
    """A 20 m x 10 m world with ``n`` random convex polygons (some overlap, some touch the
    bounds), start and goal in free corners."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(n):
        cx, cy = rng.uniform(3.0, 17.0), rng.uniform(-0.5, 10.5)
        k = int(rng.integers(3, 8))
        ang = np.sort(rng.uniform(0.0, 2 * np.pi, k))
        r = rng.uniform(0.4, 1.5)
        obstacles.append(np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)]).tolist())
    return world_from_dict(
        {
            "bounds": [0, 0, 20, 10],
            "obstacles": obstacles,
            "start": [1.0, 5.0],
            "goal": [19.0, 5.0],
            "robot": robot,
            "safety_margin": 0.1,
        }
    )


def shapely_footprint(world, x, y, yaw):
    robot = world.robot
    if robot.footprint is not None:
        poly = affinity.rotate(Polygon(robot.footprint), yaw, origin=(0, 0), use_radians=True)
        return affinity.translate(poly, x, y)
    return Point(x, y)


def shapely_distance(world, x, y, yaw):
    """Signed-ish distance: exact when positive, -1 in collision or outside the bounds."""
    fp = shapely_footprint(world, x, y, yaw)
    r = 0.0 if world.robot.footprint is not None else world.robot.radius
    bnd = box(*world.bounds)
    region = world.obstacle_region
    d = min(fp.distance(bnd.exterior), fp.distance(region) if world.obstacles else math.inf) - r
    inside = bnd.contains(fp) and not (world.obstacles and fp.intersects(region))
    return d if inside and d > 0 else -1.0


def random_poses(rng, n, world):
    xmin, ymin, xmax, ymax = world.bounds
    return np.column_stack(
        [
            rng.uniform(xmin - 0.5, xmax + 0.5, n),
            rng.uniform(ymin - 0.5, ymax + 0.5, n),
            rng.uniform(-np.pi, np.pi, n),
        ]
    )


ROBOTS = {
    "car": {"footprint": CAR},
    "pentagon": {"footprint": PENTAGON},
    "disc": {"radius": 0.25},
    "point": {"radius": 0.0},
}


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("inflate", [0.0, 0.15])
def test_matches_shapely(name, inflate):
    world = random_world(ROBOTS[name], seed=len(name))
    checker = FootprintChecker(world, inflate=inflate)
    rng = np.random.default_rng(42)
    poses = random_poses(rng, 1500, world)
    fcl_d = checker.clearances(poses)
    disagreements, worst = 0, 0.0
    for (x, y, yaw), d in zip(poses.tolist(), fcl_d.tolist(), strict=True):
        ref = shapely_distance(world, x, y, yaw)
        if ref > 0:
            worst = max(worst, abs(d - ref))
            assert d > 0
        else:
            assert d < 0, (x, y, yaw, d)
        expected = ref >= inflate
        if abs(ref - inflate) < 1e-9:
            continue  # on the threshold to rounding: either answer is right
        disagreements += checker.is_valid(x, y, yaw) != expected
    assert disagreements == 0
    assert worst <= 1e-6
    # Both valid and invalid poses were exercised.
    valid = np.array([checker.is_valid(*p) for p in poses.tolist()])
    assert 0.2 < valid.mean() < 0.9


def test_near_obstacle_poses_match_shapely():
    """Poses concentrated within 0.3 m of obstacle boundaries, where mistakes would show."""
    world = random_world({"footprint": CAR}, seed=7)
    checker = FootprintChecker(world, inflate=0.1)
    rng = np.random.default_rng(1)
    boundary = world.obstacle_region.boundary
    s = rng.uniform(0, boundary.length, 800)
    pts = shapely.get_coordinates(shapely.line_interpolate_point(boundary, s))
    poses = np.column_stack(
        [pts + rng.normal(0, 0.3, pts.shape), rng.uniform(-np.pi, np.pi, len(pts))]
    )
    for x, y, yaw in poses.tolist():
        ref = shapely_distance(world, x, y, yaw)
        if abs(ref - 0.1) > 1e-9:
            assert checker.is_valid(x, y, yaw) == (ref >= 0.1)
        if ref > 0:
            assert checker.distance(x, y, yaw) == pytest.approx(ref, abs=1e-6)


def test_boundary_is_exact_and_far_outside_is_invalid():
    world = factory.build(factory.footprint_robot())  # 10 x 6 box, one square
    checker = FootprintChecker(world)
    # Facing +x at x: the nose (0.45 m ahead) is 10 - x - 0.45 from the right wall.
    assert checker.distance(9.0, 1.0, 0.0) == pytest.approx(0.55, abs=1e-12)
    assert checker.distance(9.6, 1.0, 0.0) == pytest.approx(-0.05, abs=1e-12)
    for x, y in [(50.0, 3.0), (-1e6, -1e6), (5.0, 100.0)]:
        assert not checker.is_valid(x, y, 0.3)
        assert checker.distance(x, y, 0.3) < 0


def test_inside_obstacle_is_negative():
    world = factory.build(factory.footprint_robot())  # square [4, 6] x [2, 4]
    checker = FootprintChecker(world)
    assert checker.distance(5.0, 3.0, 0.0) < 0  # footprint deep inside the square
    assert not checker.is_valid(5.0, 3.0, 1.0)
    # Facing the square from the left: nose 0.45 m ahead of the axle.
    assert checker.distance(3.0, 3.0, 0.0) == pytest.approx(0.55, abs=1e-9)
    assert checker.distance(3.0, 3.0, math.pi) == pytest.approx(0.9, abs=1e-9)


def test_inflate_threshold():
    world = factory.build(factory.footprint_robot())
    d = FootprintChecker(world).distance(3.0, 3.0, 0.0)  # 0.55 m
    assert FootprintChecker(world, inflate=0.5).is_valid(3.0, 3.0, 0.0)
    assert not FootprintChecker(world, inflate=d + 1e-6).is_valid(3.0, 3.0, 0.0)


def test_no_obstacles():
    world = factory.build(factory.base(robot={"radius": 0.3}))
    checker = FootprintChecker(world, inflate=0.2)
    assert checker.distance(5.0, 3.0) == pytest.approx(2.7)
    assert checker.is_valid(0.6, 3.0)
    assert not checker.is_valid(0.4, 3.0)


def test_disc_distance_is_yaw_independent():
    world = random_world({"radius": 0.25}, seed=3)
    checker = FootprintChecker(world)
    for yaw in (-3.0, 0.0, 1.0, 2.5):
        assert checker.distance(1.0, 5.0, yaw) == pytest.approx(
            checker.distance(1.0, 5.0), abs=1e-8
        )


def test_clearances_shapes_and_errors():
    world = factory.build(factory.one_square())  # point robot
    checker = FootprintChecker(world)
    two = checker.clearances(np.array([[1.0, 3.0], [2.0, 3.0]]))
    three = checker.clearances(np.array([[1.0, 3.0, 0.0], [2.0, 3.0, 0.0]]))
    np.testing.assert_allclose(two, three)
    np.testing.assert_allclose(three, [1.0, 2.0], atol=1e-8)
    assert checker.clearances(np.zeros((0, 3))).shape == (0,)
    with pytest.raises(RoutingError, match="shape"):
        checker.clearances(np.zeros((4, 5)))
    with pytest.raises(RoutingError, match="NaN"):
        checker.clearances([[1.0, np.nan, 0.0]])
    car = FootprintChecker(factory.build(factory.footprint_robot()))
    with pytest.raises(RoutingError, match="yaw"):
        car.clearances(np.array([[1.0, 3.0]]))


def test_non_finite_and_bad_inflate():
    world = factory.build(factory.one_square())
    checker = FootprintChecker(world)
    assert not checker.is_valid(float("nan"), 1.0, 0.0)
    assert not checker.is_valid(1.0, 1.0, float("inf"))
    with pytest.raises(RoutingError, match="finite"):
        checker.distance(float("nan"), 1.0, 0.0)
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(RoutingError, match="inflate"):
            FootprintChecker(world, inflate=bad)


def test_disc_validity_bounds_give_the_exact_answers():
    """The per-square lower bounds of a disc robot's validity answer as the exact test does,
    on random states and on states right at the margin of every obstacle."""
    import factory
    import numpy as np

    from hybridplan.routing.collision import FootprintChecker

    world = factory.build(factory.two_squares_gap(0.8))
    fast = FootprintChecker(world, inflate=world.safety_margin)
    exact = FootprintChecker(world, inflate=world.safety_margin)
    exact._centre = None  # the exact test only
    assert fast._centre is not None
    rng = np.random.default_rng(3)
    xmin, ymin, xmax, ymax = world.bounds
    pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(4000, 2))
    # and states within a few millimetres of the margin around the obstacles' corners
    corners = np.vstack(world.obstacles)
    near = corners[rng.integers(len(corners), size=2000)]
    ang = rng.uniform(0, 2 * np.pi, 2000)
    rad = world.safety_margin + rng.uniform(-0.005, 0.005, 2000)
    pts = np.vstack([pts, near + rad[:, None] * np.c_[np.cos(ang), np.sin(ang)]])
    answers = [fast.is_valid(x, y) for x, y in pts.tolist()]
    assert answers == [exact.is_valid(x, y) for x, y in pts.tolist()]
    assert len(fast._centre) > 0


def test_footprint_validity_bounds_give_the_exact_answers():
    """A polygon footprint's validity bounds (the squares' disc about its reference point, and
    the cover of discs along its length at the pose's yaw) answer as the exact test does, on
    random poses and on poses right at the margin of the obstacles' corners; the cover holds
    the footprint."""
    import factory
    import numpy as np
    from shapely.geometry import Point, Polygon
    from shapely.ops import unary_union

    from hybridplan.routing.collision import FootprintChecker, _disc_cover

    world = factory.build(factory.footprint_robot())
    fp = np.asarray(world.robot.footprint, dtype=float)
    cover = _disc_cover(fp)
    assert 1 < len(cover) <= 6
    union = unary_union([Point(x, y).buffer(r, 256) for x, y, r in cover])
    assert union.buffer(1e-6).contains(Polygon(fp))
    fast = FootprintChecker(world, inflate=world.safety_margin)
    exact = FootprintChecker(world, inflate=world.safety_margin)
    exact._centre = None  # the exact test only
    rng = np.random.default_rng(4)
    xmin, ymin, xmax, ymax = world.bounds
    poses = rng.uniform([xmin, ymin, -np.pi], [xmax, ymax, np.pi], size=(3000, 3))
    corners = np.vstack(world.obstacles)
    near = corners[rng.integers(len(corners), size=3000)]
    ang = rng.uniform(0, 2 * np.pi, 3000)
    rad = rng.uniform(0.0, 2.5, 3000)
    ring = np.c_[
        near + rad[:, None] * np.c_[np.cos(ang), np.sin(ang)], rng.uniform(-np.pi, np.pi, 3000)
    ]
    poses = np.vstack([poses, ring])
    answers = [fast.is_valid(x, y, t) for x, y, t in poses.tolist()]
    assert answers == [exact.is_valid(x, y, t) for x, y, t in poses.tolist()]
    assert 0.2 < np.mean(answers) < 0.95
    settled = sum(fast._cover_clear(x, y, t) for x, y, t in poses.tolist())
    assert settled > 0


def test_validity_bounds_of_a_world_of_many_vertices_give_the_exact_answers():
    """With more than BLOCK_VERTICES vertices the bounds are filled a square at a time (one
    scalar distance each); the answers stay those of the exact test."""
    import factory
    import numpy as np

    from hybridplan.routing.collision import BLOCK_VERTICES, FootprintChecker

    rng = np.random.default_rng(8)
    obstacles = []
    for x, y in rng.uniform([0.5, 0.5], [9.0, 5.0], size=(90, 2)):
        obstacles.append(factory.square(float(x), float(y), 0.3))
    data = factory.base(obstacles=obstacles, start=[0.2, 0.2], goal=[9.8, 5.8])
    data["robot"] = {"radius": 0.1}
    data["safety_margin"] = 0.05
    world = factory.build(data)
    fast = FootprintChecker(world, inflate=world.safety_margin)
    assert fast._vertices > BLOCK_VERTICES and fast._block_side == 1
    exact = FootprintChecker(world, inflate=world.safety_margin)
    exact._centre = None
    xmin, ymin, xmax, ymax = world.bounds
    pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(4000, 2))
    answers = [fast.is_valid(x, y) for x, y in pts.tolist()]
    assert answers == [exact.is_valid(x, y) for x, y in pts.tolist()]
    assert 0.05 < np.mean(answers) < 0.95
    assert len(fast._centre) > 100
