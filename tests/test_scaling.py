"""Long routes and large worlds (issue 16): the indexed structures give the values of the
brute-force ones, and a long slalom still solves and passes the independent check.

The brute-force references here are computed in the test (shapely on every obstacle, dense
sampling of the curve); no timing is asserted (speed is in scripts/bench/scaling_pipeline.py).
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from oracle import assert_safe
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

import hybridplan as hp
from hybridplan.evaluation.metrics import distance_to_curve
from hybridplan.evaluation.verify import min_obstacle_distance
from hybridplan.smoothing.regions import SHORTCUT_WINDOW, shortcut
from hybridplan.world.generators import random_world, slalom_world


def _union(data: dict):
    """The obstacles as the user wrote them, united and clipped to the bounds."""
    return unary_union([Polygon(o) for o in data["obstacles"]]).intersection(box(*data["bounds"]))


def test_slalom_world_is_the_issue_slalom():
    d = slalom_world(5)
    assert d["bounds"] == [0.0, 0.0, 18.0, 8.0]
    assert d["start"][:2] == [1.0, 1.0] and d["goal"][:2] == [17.0, 7.0]  # after a floor gate
    assert slalom_world(4)["goal"][:2] == [14.0, 1.0]  # after a ceiling gate
    for i, o in enumerate(d["obstacles"]):
        o = np.asarray(o)
        assert np.allclose(o.mean(axis=0)[0], 3.0 + 3.0 * i)
        assert np.allclose(np.ptp(o, axis=0), [0.6, 5.0])
        assert (o[:, 1].min() == 0.0) if i % 2 == 0 else (o[:, 1].max() == 8.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_indexed_obstacle_distances_equal_the_union_distance(seed):
    data = random_world(seed, n_obstacles=25)
    world = hp.world_from_dict(data)
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = world.bounds
    X = rng.uniform([x0, y0], [x1, y1], (600, 2))
    pts = shapely.points(X)
    lines = shapely.linestrings(np.stack([X[:300], X[300:]], axis=1))
    region = _union(data)
    for geoms in (pts, lines):
        ref = shapely.distance(geoms, region)
        assert np.allclose(world.obstacle_distance(geoms), ref, rtol=0, atol=1e-12)
        thr = rng.uniform(0.0, 2.0, len(geoms))
        closer = world.obstacle_closer(geoms, thr)
        assert closer.any() and not closer.all()
        assert np.all(np.abs(ref - thr)[closer != (ref < thr)] < 1e-9)  # only rounding ties
    # signed distances: negative inside an obstacle, against the bounds too
    d = world.distance_to_obstacles(X)
    inside = shapely.intersects(pts, region)
    ref = np.where(inside, -shapely.distance(pts, region.boundary), shapely.distance(pts, region))
    ref = np.minimum(ref, np.min([X[:, 0] - x0, x1 - X[:, 0], X[:, 1] - y0, y1 - X[:, 1]], 0))
    assert np.allclose(d, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_block_local_distances_equal_the_union_distance(seed):
    """Scattered points and a wandering path (inside obstacles and out of the bounds at times):
    the candidates of each block of points hold every point's nearest obstacle."""
    from hybridplan.evaluation.verify import local_distances

    data = random_world(seed, n_obstacles=40)
    world = hp.world_from_dict(data)
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = world.bounds
    scattered = rng.uniform([x0 - 1, y0 - 1], [x1 + 1, y1 + 1], (700, 2))
    walk = np.asarray(data["start"][:2]) + np.cumsum(rng.normal(scale=0.05, size=(900, 2)), 0)
    region = _union(data)
    for X in (scattered, walk):
        pts = shapely.points(X)
        inside = shapely.intersects(pts, region)
        ref = np.where(
            inside, -shapely.distance(pts, region.boundary), shapely.distance(pts, region)
        )
        edge = np.min([X[:, 0] - x0, x1 - X[:, 0], X[:, 1] - y0, y1 - X[:, 1]], 0)
        dx = np.maximum.reduce([x0 - X[:, 0], np.zeros(len(X)), X[:, 0] - x1])
        dy = np.maximum.reduce([y0 - X[:, 1], np.zeros(len(X)), X[:, 1] - y1])
        edge = np.where(edge >= 0, edge, -np.hypot(dx, dy))  # outside: minus the way back in
        ref = np.minimum(ref, edge)
        assert np.allclose(local_distances(world, X), ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_min_obstacle_distance_is_the_smallest_of_all_samples(seed):
    data = random_world(seed, n_obstacles=25)
    world = hp.world_from_dict(data)
    rng = np.random.default_rng(seed)
    # a wandering polyline of 3000 samples about 1 cm apart, crossing obstacles at times
    steps = rng.normal(scale=0.01, size=(3000, 2)) + 0.004
    X = np.asarray(data["start"][:2]) + np.cumsum(steps, axis=0)
    region = _union(data)
    pts = shapely.points(X)
    inside = shapely.intersects(pts, region)
    ref = np.where(inside, -shapely.distance(pts, region.boundary), shapely.distance(pts, region))
    x0, y0, x1, y1 = world.bounds
    ref = np.minimum(ref, np.min([X[:, 0] - x0, x1 - X[:, 0], X[:, 1] - y0, y1 - X[:, 1]], 0))
    assert min_obstacle_distance(world, X) == pytest.approx(float(ref.min()), abs=1e-12)


def test_distance_to_a_long_curve_matches_dense_sampling():
    res = hp.solve(hp.world_from_dict(slalom_world(12)), route="graph", track=False)
    assert res.status == "ok"
    P = res.curve.control_points
    t = np.linspace(0.0, 1.0, 1001)[:, None, None]
    S = ((1 - t) ** 2 * P[:, 0] + 2 * t * (1 - t) * P[:, 1] + t**2 * P[:, 2]).reshape(-1, 2)
    rng = np.random.default_rng(3)
    # points near the curve, where several segments compete for the nearest point
    X = S[rng.integers(0, len(S), 300)] + rng.normal(scale=0.3, size=(300, 2))
    dense = np.array([np.sqrt(((S - x) ** 2).sum(-1)).min() for x in X])
    d = distance_to_curve(res.curve, X)
    assert np.all(d <= dense + 1e-12)  # the exact distance is never above a sample's
    assert np.all(dense - d < 1e-3)  # and within the sampling error of it


def test_shortcut_merges_a_long_straight_run_and_keeps_clearance():
    # a 200 m aisle with a route of 500 collinear points: one chord, past many windows
    data = {
        "bounds": [0.0, 0.0, 202.0, 4.0],
        "obstacles": [[[50.0, 3.0], [60.0, 3.0], [60.0, 4.0], [50.0, 4.0]]],
        "start": [1.0, 1.0],
        "goal": [201.0, 1.0],
        "safety_margin": 0.2,
    }
    world = hp.world_from_dict(data)
    pts = np.column_stack([np.linspace(1.0, 201.0, 500), np.full(500, 1.0)])
    assert len(pts) > 4 * SHORTCUT_WINDOW
    out = shortcut(world, pts, 0.2)
    assert len(out) == 2 and np.array_equal(out, pts[[0, -1]])
    # a zig-zag route: every kept chord keeps the margin (checked with shapely here)
    data = slalom_world(8)
    world = hp.world_from_dict(data)
    zig = hp.solve(world, route="graph", track=False).route[:, :2]
    kept = shortcut(world, zig, world.clearance)
    assert 2 < len(kept) < len(zig)
    chords = shapely.linestrings(np.stack([kept[:-1], kept[1:]], axis=1))
    assert np.all(shapely.distance(chords, _union(data)) >= world.clearance - 1e-9)


def test_a_30_gate_slalom_solves_and_passes_the_independent_check():
    data = slalom_world(30)
    res = hp.solve(hp.world_from_dict(data), route="graph")
    assert res.status == "ok", res.message
    rep = assert_safe(data, res.curve)
    assert res.metrics["reached_goal"]
    # the library's own check agrees with the oracle's to the sampling
    assert res.metrics["min_clearance"] == pytest.approx(rep.min_clearance, abs=5e-3)
    assert res.metrics["path_length"] > 3.0 * 30


def test_the_default_route_on_a_30_gate_slalom_finds_a_route_or_falls_back():
    data = slalom_world(30)
    res = hp.solve(hp.world_from_dict(data))  # OMPL RRTConnect, 1 s
    assert res.status == "ok", res.message
    assert_safe(data, res.curve)
    routes = [a for a in res.attempts if a["stage"] == "route"]
    assert routes and routes[-1]["outcome"] == "ok"


def test_a_long_corridor_triangulated_in_strips_is_a_conforming_cover():
    from hybridplan.cells.decomposition import TILE_VERTICES, decompose

    world = hp.world_from_dict(slalom_world(300))  # 8 vertices per gate: 2405
    dec = decompose(world, "merged", world.clearance)
    assert shapely.get_num_coordinates(dec.region) > TILE_VERTICES  # the strips are used
    cells = [Polygon(c.vertices) for c in dec.cells]
    # the cells cover the eroded free space exactly, without overlaps (shapely, here)
    assert sum(c.area for c in cells) == pytest.approx(dec.region.area, rel=1e-9)
    assert unary_union(cells).symmetric_difference(dec.region).area < 1e-9 * dec.region.area
    # conforming: the cell graph is connected, every shared edge seen from both sides
    seen = {(c.index, j) for c in dec.cells for j in c.neighbors if j >= 0}
    assert all((j, i) in seen for i, j in seen)
    reach, todo = {0}, [0]
    while todo:
        for j in dec.cells[todo.pop()].neighbors:
            if j >= 0 and j not in reach:
                reach.add(j)
                todo.append(j)
    assert len(reach) == len(dec.cells)


@pytest.mark.parametrize(
    "footprint", [None, [[-0.1, -0.15], [0.45, -0.15], [0.45, 0.15], [-0.1, 0.15]]]
)
def test_min_pose_clearance_is_the_smallest_of_all_poses(footprint):
    from hybridplan.evaluation.metrics import min_pose_clearance
    from hybridplan.routing.collision import FootprintChecker

    data = random_world(4, n_obstacles=25)
    if footprint is not None:
        data["robot"] = {"footprint": footprint}
    world = hp.world_from_dict(data)
    rng = np.random.default_rng(5)
    # a run of 4000 poses about 1 cm and 0.01 rad apart, in and out of obstacles at times
    steps = np.column_stack([rng.normal(0.006, 0.01, (4000, 2)), rng.normal(0, 0.01, 4000)])
    Q = np.array([*data["start"][:2], 0.3]) + np.cumsum(steps, axis=0)
    fn = FootprintChecker(world).clearances
    R = world.robot.circumradius
    # the whole run (it enters obstacles: the negative minimum), and its free first part
    for poses in (Q, Q[: int(np.argmax(fn(Q) < 0.05)) or len(Q)]):
        assert min_pose_clearance(fn, poses, R) == float(np.min(fn(poses)))


def _reference_portal_length(dec, start, goal, s_cell, g_cell, spacing=1.0) -> float:
    """Shortest portal path length by a plain heap Dijkstra over nodes built edge by edge
    (the midpoint and more every ``spacing`` m, at most 7 per shared edge, as documented)."""
    import heapq
    import math

    pts = [tuple(start), tuple(goal)]
    members: dict[int, list[int]] = {s_cell: [0], g_cell: [1]}
    for c in dec.cells:
        for k, j in enumerate(c.neighbors):
            if j <= c.index:
                continue
            a = c.vertices[k]
            b = c.vertices[(k + 1) % len(c.vertices)]
            n = min(7, max(1, math.ceil(math.dist(a, b) / spacing)))
            for m in range(n):
                t = (m + 0.5) / n
                pts.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
                members.setdefault(c.index, []).append(len(pts) - 1)
                members.setdefault(j, []).append(len(pts) - 1)
    nbrs: dict[int, set] = {}
    for nodes in members.values():
        for u in nodes:
            nbrs.setdefault(u, set()).update(nodes)
    best = {0: 0.0}
    heap = [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == 1:
            return d
        if d > best[u]:
            continue
        for v in nbrs[u] - {u}:
            nd = d + math.dist(pts[u], pts[v])
            if nd < best.get(v, math.inf):
                best[v] = nd
                heapq.heappush(heap, (nd, v))
    return math.inf


@pytest.mark.parametrize("case", ["random3", "random11", "grid", "slalom", "office"])
def test_the_graph_route_is_the_shortest_portal_path(case):
    """The vectorised graph route against a heap Dijkstra written here: the same length, a
    cell sequence of neighbours from the start's cell to the goal's, every inner point on the
    shared edge of two cells of the route."""
    from pathlib import Path

    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.world.generators import grid_world

    if case.startswith("random"):
        world = hp.world_from_dict(random_world(seed=int(case[6:])))
    elif case == "grid":
        world = hp.world_from_dict(grid_world(12, 8, 0.2, 1.0))
    elif case == "slalom":
        world = hp.world_from_dict(slalom_world(12))
    else:
        world = hp.load_world(Path(__file__).parents[1] / "worlds" / "office.yaml")
    dec = decompose(world, "merged", world.clearance)
    s, g = dec.locate(world.start.xy), dec.locate(world.goal.xy)
    cells, pts = graph_route(dec, world.start.xy, world.goal.xy, s, g)
    ref = _reference_portal_length(dec, world.start.xy, world.goal.xy, s, g)
    length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    assert length == pytest.approx(ref, rel=1e-9, abs=1e-9)
    assert cells[0] == s and cells[-1] == g and len(set(cells)) == len(cells)
    for a, b in zip(cells[:-1], cells[1:], strict=True):
        assert b in dec.cells[a].neighbors
    route = set(cells)
    for p in pts[1:-1]:
        on = [c.index for c in dec.cells if c.index in route and np.max(c.H @ p - c.b) <= 1e-9]
        assert len(on) >= 2  # on the boundary of two route cells: a shared edge


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_segments_closer_equals_the_union_distance(seed):
    """World.segments_closer (distance bounds, then the exact query) against the distance to
    the union of the obstacles as written, on a grid of small squares (where the bounds
    settle most segments) and a random world; segments of every length, some of zero length,
    distances asked near each segment's own distance."""
    from hybridplan.world.generators import grid_world

    rng = np.random.default_rng(seed)
    for data in (grid_world(12, 9, 0.2, 1.0), random_world(seed=seed)):
        world = hp.world_from_dict(data)
        union = _union(data)
        x0, y0, x1, y1 = data["bounds"]
        a = rng.uniform([x0, y0], [x1, y1], size=(400, 2))
        b = a + rng.normal(scale=rng.choice([0.05, 1.0, 6.0], size=(400, 1)), size=(400, 2))
        b[:20] = a[:20]
        lines = shapely.linestrings(np.stack([a, b], 1))
        exact = shapely.distance(lines, union)
        ask = np.maximum(exact + rng.choice([-1e-6, 1e-6, -0.05, 0.05, 0.3], size=400), 1e-3)
        got = world.segments_closer(a, b, ask)
        assert np.array_equal(got, exact < ask)
    assert world._typical_radius == np.inf or len(world.obstacles) >= 64
    assert hp.world_from_dict(grid_world(12, 9, 0.2, 1.0))._typical_radius < 0.3  # bounds used


def test_a_zero_length_line_is_as_close_to_an_obstacle_as_its_point():
    """GEOS's within-distance test finds nothing near a zero-length line; obstacle_closer
    tests it as its point (it used to report such a line as clear of everything)."""
    world = hp.world_from_dict(random_world(seed=0))
    o = np.asarray(world.obstacles[0])
    p = o[np.argmax(o[:, 0])] + [0.05, 0.0]  # just right of the obstacle's rightmost vertex
    flat = shapely.linestrings([p, p])
    d = float(shapely.distance(shapely.points(p), world.obstacle_region))
    assert 0.0 < d <= 0.05
    assert bool(world.obstacle_closer([flat], d + 0.01)[0])
    assert bool(world.segments_closer([p], [p], d + 0.01)[0])
    assert not bool(world.obstacle_closer([flat], d - 1e-6)[0])
