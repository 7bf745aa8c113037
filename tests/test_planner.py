"""The planner object: built once per map, asked many times, the same results as fresh solves."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from factory import build, bundled, two_squares_gap
from oracle import assert_safe

import hybridplan as hp
from hybridplan.errors import WorldError
from hybridplan.result import WALL_CLOCK_KEYS
from hybridplan.world.model import world_from_dict


def _strip(d):
    """result.json without wall-clock fields."""
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if k not in WALL_CLOCK_KEYS}
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def _same(a: hp.Result, b: hp.Result) -> bool:
    return json.dumps(_strip(a.to_dict()), sort_keys=True) == json.dumps(
        _strip(b.to_dict()), sort_keys=True
    )


def test_queries_equal_fresh_solves():
    """Several queries on one planner give the results of fresh solves of worlds loaded
    with those poses (nothing kept between queries changes a result)."""
    path = bundled("sparse")[0]
    data = yaml.safe_load(path.read_text())
    planner = hp.Planner(hp.load_world(path), track=False)
    queries = [(None, None), ([1.0, 7.0, 0.0], None), (None, [11.0, 0.8]), ([5.0, 1.0], [9.0, 7.0])]
    for start, goal in queries:
        res = planner.plan(start, goal)
        fresh_data = dict(data, start=start or data["start"], goal=goal or data["goal"])
        fresh_world = world_from_dict(fresh_data, str(path))
        fresh = hp.solve(fresh_world, track=False)
        assert res.status == fresh.status == "ok"
        assert _same(res, fresh)
        assert_safe(fresh_data, res.curve)


def test_cells_are_made_once_per_map():
    """The second query reuses the first query's cells (the same object)."""
    world = build(two_squares_gap())
    planner = hp.Planner(world, route="graph", track=False)
    a = planner.plan()
    b = planner.plan(goal=(world.goal.x, world.goal.y - 0.5))
    assert a.ok and b.ok
    dec = hp.decompose(planner.query_world(), "merged", world.clearance)
    assert dec is hp.decompose(
        planner.query_world(goal=(world.goal.x, world.goal.y - 0.5)), "merged", world.clearance
    )


def test_query_options_override_defaults():
    world = build(two_squares_gap())
    planner = hp.Planner(world, method="pwl", track=False)
    assert planner.plan().method == "pwl"
    assert planner.plan(method="pwb").method == "pwb"
    assert planner.options.method == "pwl"


@pytest.mark.parametrize(
    ("start", "words"),
    [
        ((-1.0, 1.0), "outside the bounds"),
        ((1.0,), "start"),
        (("a", 1.0), "start"),
    ],
)
def test_bad_pose_is_named(start, words):
    planner = hp.Planner(build(two_squares_gap()), track=False)
    with pytest.raises(WorldError, match=words):
        planner.plan(start)


def test_pose_too_close_is_refused_with_distance():
    world = build(two_squares_gap())
    planner = hp.Planner(world, track=False)
    # a point just beside the first obstacle's edge
    xy = np.asarray(world.obstacles[0]).min(axis=0) - [0.05, -0.5]
    with pytest.raises(WorldError, match=r"start.*m from an obstacle"):
        planner.plan(tuple(xy))


def test_map_queries_equal_fresh_loads(tmp_path):
    """On a map world, a query whose pose sits next to a wall (accepted by the grid, the
    polygons opened about it) gives what a fresh load with that pose gives."""
    from hybridplan.world.mapworld import map_world_for_poses

    path = bundled("warehouse_map")[0]
    data = yaml.safe_load(path.read_text())
    data["map"] = str((path.parent / data["map"]).resolve())
    world = hp.load_world(path)
    planner = hp.Planner(world, track=False, route="graph")
    grid = world.grid
    # free pixel centres right next to a blocked pixel, kept by the grid's own clearance
    rows, cols = np.nonzero(~grid.blocked)
    tried = 0
    for r, c in zip(rows[::97], cols[::97], strict=True):
        xy = grid.origin[:2] + grid.resolution * np.array(
            [c + 0.5, grid.blocked.shape[0] - r - 0.5]
        )
        try:
            q = planner.query_world(start=tuple(xy))
        except WorldError:
            continue
        fresh = world_from_dict(dict(data, start=[float(xy[0]), float(xy[1])]), str(path))
        assert len(q.obstacles) == len(fresh.obstacles)
        assert all(np.array_equal(a, b) for a, b in zip(q.obstacles, fresh.obstacles, strict=True))
        tried += 1
        if tried == 3:
            break
    assert tried > 0
    same = map_world_for_poses(world, world.start, world.goal)
    assert same.__dict__.get("_memo") is world.__dict__.get("_memo")


def test_world_given_as_description_or_path():
    """``solve`` and ``Planner`` take a world description or a world file path as well as a
    World (the same result as the loaded world), and name the type of anything else."""
    path = bundled("sparse")[0]
    loaded = hp.solve(hp.load_world(path), route="graph", track=False)
    from_path = hp.solve(path, route="graph", track=False)
    from_dict = hp.solve(yaml.safe_load(path.read_text()), route="graph", track=False)
    assert loaded.status == "ok"
    assert np.array_equal(loaded.curve.control_points, from_path.curve.control_points)
    assert np.array_equal(loaded.curve.control_points, from_dict.curve.control_points)
    with pytest.raises(WorldError, match="got int"):
        hp.Planner(3)
    with pytest.raises(WorldError, match="'start' is missing"):
        hp.solve({"bounds": [0, 0, 1, 1]})


def test_a_footprint_over_a_wall_is_said_to_overlap_it():
    """A start whose reference point is free but whose footprint reaches over the boundary
    is refused as touching or overlapping it (never as "-0.000 m from" it), naming the
    margin it needs."""
    desc = two_squares_gap()
    desc["robot"] = {
        "footprint": [[-0.6, -0.2], [0.5, -0.2], [0.5, 0.2], [-0.6, 0.2]],
        "wheelbase": 0.3,
    }
    planner = hp.Planner(build(desc), track=False)
    with pytest.raises(WorldError, match=r"start.*footprint at this pose touches or") as info:
        planner.plan((0.4, 3.0, 0.0))  # the rear reaches 0.2 m past the left wall
    assert "-0.000" not in str(info.value) and "closer than safety_margin" in str(info.value)
