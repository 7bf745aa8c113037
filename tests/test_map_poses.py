"""Start and goal of map worlds judged by the grid: a pose that keeps its clearance from every
blocked pixel square is accepted and planned, whatever the conservative polygons do about it;
a refusal names the pixel and the distance.

The maps are drawn here at 1 m per pixel (a street map's scale), with walls whose staircases
the outward simplification swallows; the clearances are measured by brute force over every
blocked square, and paths by the independent oracle.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from oracle import assert_safe
from test_maps import brute_distance, squares_covered

import hybridplan as hp
from hybridplan.errors import WorldError
from hybridplan.world.gridpoly import grid_obstacles
from hybridplan.world.maps import load_map, write_map
from hybridplan.world.model import load_world

FREE, OCC = 254, 0
RADIUS, MARGIN = 0.3, 0.1  # clearance 0.4 m; the centre of a pixel next to a wall has 0.5 m


def slanted_street(n: int = 48) -> np.ndarray:
    """A walled square with two slanted walls (staircases of one-pixel steps) across it."""
    img = np.full((n, n), FREE, dtype=np.uint8)
    img[0], img[-1], img[:, 0], img[:, -1] = OCC, OCC, OCC, OCC
    for t in range(6, n - 6):
        img[t, int(0.55 * t) + 4 : int(0.55 * t) + 7] = OCC
        img[t, int(0.4 * t) + 26 : int(0.4 * t) + 28] = OCC
    return img


def _world(tmp_path, img, start, goal, robot=f"{{radius: {RADIUS}}}"):
    write_map(tmp_path / "m.yaml", img, 1.0)
    w = tmp_path / "w.yaml"
    w.write_text(
        f"map: m.yaml\nstart: {list(start)}\ngoal: {list(goal)}\nrobot: {robot}\n"
        f"safety_margin: {MARGIN}\n"
    )
    return w


def swallowed(img, folder):
    """Centres [m] of the free pixels next to a blocked one that the polygons come closer
    to than the clearance (0.5 m in the grid), per slanted wall side."""
    grid = load_map(write_map(folder / "probe.yaml", img, 1.0))
    _, region = grid_obstacles(grid)
    h = img.shape[0]
    rr, cc = np.nonzero(img == FREE)
    pts = np.column_stack([cc + 0.5, h - 1 - rr + 0.5])
    d = brute_distance(pts, grid.blocked, grid.origin, 1.0)
    near = np.isclose(d, 0.5)
    pts = pts[near]
    return pts[shapely.distance(region, shapely.points(pts)) < RADIUS + MARGIN]


def test_poses_next_to_walls_that_the_polygons_swallow_are_accepted_and_planned(tmp_path):
    img = slanted_street()
    pts = swallowed(img, tmp_path)
    # the premise: such poses exist between the slanted walls
    between = pts[(pts[:, 0] > 0.55 * 24 + 8) & (pts[:, 0] < 0.4 * 24 + 25)]
    assert len(between) >= 4
    start, goal = between[np.argmax(between[:, 1])], between[np.argmin(between[:, 1])]
    w = _world(tmp_path, img, start.tolist(), goal.tolist())
    world = load_world(w)
    # every blocked square still inside the polygons; the poses keep 0.4 m from them
    assert squares_covered(world.obstacles, world.grid.blocked, world.grid.origin, 1.0).all()
    d = world.distance_to_obstacles(np.array([start, goal]))
    assert d.min() >= RADIUS + MARGIN - 1e-9
    for route in ("ompl", "graph"):
        res = hp.solve(world, route=route)
        assert res.ok, (route, res.message)
        assert_safe(w, res.curve)


def test_polygons_are_untouched_when_no_pose_needs_it(tmp_path):
    img = slanted_street()
    w = _world(tmp_path, img, [3.5, 44.5], [44.5, 3.5])
    world = load_world(w)
    pieces, _ = grid_obstacles(load_map(tmp_path / "m.yaml"))
    assert len(world.obstacles) == len(pieces)
    assert all(np.array_equal(a, b) for a, b in zip(world.obstacles, pieces, strict=True))


@pytest.mark.parametrize("dx", [0.0, 0.049])
def test_a_pose_short_of_the_clearance_is_refused_naming_the_pixel(tmp_path, dx):
    img = np.full((20, 20), FREE, dtype=np.uint8)
    img[0], img[-1], img[:, 0], img[:, -1] = OCC, OCC, OCC, OCC
    img[5:15, 10] = OCC  # a wall at x in [10, 11] m
    # 0.5 m (and 0.451 m) from the wall: fine for 0.4 m, refused for 0.6 m
    w = _world(tmp_path, img, [9.5 + dx, 10.5], [3.5, 3.5], robot="{radius: 0.5}")
    with pytest.raises(WorldError) as info:
        load_world(w)
    msg = str(info.value)
    assert "'start'" in msg and f"is {0.5 - dx:.3f} m from the occupied pixel (row" in msg
    assert "column 10" in msg and "closer than safety_margin + robot size = 0.600 m" in msg
    w = _world(tmp_path, img, [9.5 + dx, 10.5], [3.5, 3.5])
    load_world(w)


def test_edge_of_the_map_is_named(tmp_path):
    img = np.full((20, 20), FREE, dtype=np.uint8)
    w = _world(tmp_path, img, [0.3, 10.0], [10.0, 10.0])
    with pytest.raises(WorldError, match=r"0\.300 m from the edge of the map"):
        load_world(w)


def test_footprint_with_a_yaw_is_judged_by_its_body_in_the_grid(tmp_path):
    img = np.full((20, 20), FREE, dtype=np.uint8)
    img[0], img[-1], img[:, 0], img[:, -1] = OCC, OCC, OCC, OCC
    img[5:15, 10] = OCC  # a wall at x in [10, 11] m
    # 0.9 x 0.1 m: along the wall it keeps 0.45 m, across it 0.05 m; its disc (0.553 m) would
    # not fit 0.5 m from the wall
    fp = "{footprint: [[-0.45, -0.05], [0.45, -0.05], [0.45, 0.05], [-0.45, 0.05]]}"
    w = _world(tmp_path, img, [9.5, 10.5, 1.5708], [3.5, 3.5], robot=fp)
    world = load_world(w)
    assert world.distance_to_obstacles(world.start.xy[None])[0] == pytest.approx(0.5)
    w = _world(tmp_path, img, [9.5, 10.5, 0.0], [3.5, 3.5], robot=fp)
    with pytest.raises(WorldError) as info:
        load_world(w)
    assert "the footprint at this pose is 0.050 m from the occupied pixel (row" in str(info.value)
    assert "closer than safety_margin = 0.100 m" in str(info.value)
    w = _world(tmp_path, img, [9.5, 10.5], [3.5, 3.5], robot=fp)
    with pytest.raises(WorldError, match="without a yaw"):
        load_world(w)


def test_planner_queries_open_the_polygons_as_a_fresh_load_does(tmp_path):
    """A Planner built on a map world, queried with poses that the polygons swallow, builds
    the obstacles a fresh load with those poses has (opened about them), and plans there;
    the loaded world's own poses keep sharing the map's values."""
    img = slanted_street()
    pts = swallowed(img, tmp_path)
    between = pts[(pts[:, 0] > 0.55 * 24 + 8) & (pts[:, 0] < 0.4 * 24 + 25)]
    start, goal = between[np.argmax(between[:, 1])], between[np.argmin(between[:, 1])]
    open_world = load_world(_world(tmp_path, img, [24.0, 44.0], [24.0, 3.0]))
    planner = hp.Planner(open_world, route="graph", track=False)
    q = planner.query_world(start.tolist(), goal.tolist())
    fresh = load_world(_world(tmp_path, img, start.tolist(), goal.tolist()))
    assert len(q.obstacles) == len(fresh.obstacles) != len(open_world.obstacles)
    assert all(np.array_equal(a, b) for a, b in zip(q.obstacles, fresh.obstacles, strict=True))
    res = planner.plan(start.tolist(), goal.tolist())
    assert res.ok, res.message
    assert_safe(_world(tmp_path, img, start.tolist(), goal.tolist()), res.curve)
    again = planner.query_world(open_world.start, open_world.goal)
    assert again.__dict__.get("_memo") is open_world.__dict__.get("_memo")
