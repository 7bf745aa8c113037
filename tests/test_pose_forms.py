"""The ways a world file gives a start or goal (``docs/conventions.md``).

* ``[x, y]``, ``[x, y, yaw]`` [rad], ``{x, y, yaw}`` (``yaw`` [rad] or ``free``) and
  ``{x, y, yaw_deg}`` [deg] load to the same :class:`~hybridplan.Pose` when they say the same;
* a yaw within one turn either way is wrapped to [-pi, pi];
* the schema accepts each valid form; invalid ones are refused by the loader and the schema
  naming the same key (the cases are in ``tests/test_schemas.py``).
"""

from __future__ import annotations

import math

import pytest
from factory import base, write

import hybridplan as hp
from hybridplan.world.model import parse_pose

#: Forms that say the same pose, each with the Pose it loads to.
SAME = [
    ([2.0, 3.0], hp.Pose(2.0, 3.0)),
    ({"x": 2.0, "y": 3.0, "yaw": "free"}, hp.Pose(2.0, 3.0)),
    ([2.0, 3.0, math.pi / 2], hp.Pose(2.0, 3.0, math.pi / 2)),
    ({"x": 2, "y": 3, "yaw": math.pi / 2}, hp.Pose(2.0, 3.0, math.pi / 2)),
    ({"x": 2, "y": 3, "yaw_deg": 90}, hp.Pose(2.0, 3.0, math.pi / 2)),
    ({"x": 2, "y": 3, "yaw_deg": -270}, hp.Pose(2.0, 3.0, math.pi / 2)),
    ([2.0, 3.0, math.pi / 2 - 2 * math.pi], hp.Pose(2.0, 3.0, math.pi / 2)),
    ({"x": 2, "y": 3, "yaw_deg": 180}, hp.Pose(2.0, 3.0, math.pi)),
    ([2.0, 3.0, math.pi], hp.Pose(2.0, 3.0, math.pi)),
    ({"x": 2, "y": 3, "yaw_deg": 0}, hp.Pose(2.0, 3.0, 0.0)),
]


@pytest.mark.parametrize(("given", "pose"), SAME, ids=repr)
def test_every_form_loads_to_its_pose(given, pose):
    world = hp.world_from_dict(base(start=given))
    assert world.start == pose
    assert parse_pose("start", given) == pose


@pytest.mark.parametrize(("given", "pose"), SAME, ids=repr)
def test_the_schema_accepts_every_form(given, pose):
    pytest.importorskip("jsonschema")
    from hybridplan.schemas import problems

    assert problems(base(start=given, goal={"x": 9.0, "y": 3.0, "yaw": "free"})) == []


def test_yaml_free_and_degrees_load_from_a_file(tmp_path):
    text = (
        "bounds: [0, 0, 10, 6]\nstart: {x: 1, y: 3, yaw: free}\ngoal: {x: 9, y: 3, yaw_deg: -90}\n"
    )
    (tmp_path / "w.yaml").write_text(text)
    world = hp.load_world(tmp_path / "w.yaml")
    assert world.start == hp.Pose(1.0, 3.0)
    assert world.goal == hp.Pose(9.0, 3.0, -math.pi / 2)


def test_a_yaw_within_one_turn_is_wrapped_to_minus_pi_pi():
    for yaw in (-2 * math.pi, -4.0, -1.0, 0.0, 3.5, 6.0, 2 * math.pi):
        got = parse_pose("goal", [0.0, 0.0, yaw]).yaw
        assert -math.pi <= got <= math.pi
        assert math.isclose(math.cos(got), math.cos(yaw), abs_tol=1e-12)
        assert math.isclose(math.sin(got), math.sin(yaw), abs_tol=1e-12)
    for deg in (-360, -200, 359, 360):
        got = parse_pose("goal", {"x": 0, "y": 0, "yaw_deg": deg}).yaw
        assert -math.pi <= got <= math.pi
        assert math.isclose(math.cos(got), math.cos(math.radians(deg)), abs_tol=1e-12)


def test_a_written_world_reads_back_the_same_poses(tmp_path):
    world = hp.world_from_dict(
        base(start={"x": 1, "y": 3, "yaw": "free"}, goal={"x": 9, "y": 3, "yaw_deg": 45})
    )
    again = hp.load_world(write(tmp_path / "w.yaml", world.to_dict()))
    assert (again.start, again.goal) == (world.start, world.goal)


def test_a_free_heading_in_the_list_form_is_refused_with_the_two_ways():
    for third in (None, "free"):
        with pytest.raises(hp.WorldError, match=r"w.yaml: key 'start\[2\]'.*\[x, y\].*yaw: free"):
            hp.world_from_dict(base(start=[1.0, 3.0, third]), "w.yaml")


def test_a_mapping_without_a_heading_names_the_three_ways():
    with pytest.raises(hp.WorldError) as e:
        hp.world_from_dict(base(goal={"x": 9.0, "y": 3.0}), "w.yaml")
    msg = str(e.value)
    assert msg.startswith("w.yaml: key 'goal.yaw': missing")
    assert "yaw [rad]" in msg and "yaw_deg [deg]" in msg and "yaw: free" in msg


def test_a_footprint_robot_at_a_free_heading_is_checked_with_its_disc():
    robot = {"footprint": [[-0.2, -0.3], [0.9, -0.3], [0.9, 0.3], [-0.2, 0.3]]}
    for start in ([0.9, 3.0], {"x": 0.9, "y": 3.0, "yaw": "free"}):
        with pytest.raises(hp.WorldError, match="without a yaw the heading is unknown"):
            hp.world_from_dict(base(start=start, goal=[5.0, 3.0, 0.0], robot=robot))
    hp.world_from_dict(
        base(start={"x": 0.9, "y": 3.0, "yaw_deg": 0}, goal=[5.0, 3.0, 0.0], robot=robot)
    )


def test_a_planner_query_takes_the_mapping_form():
    planner = hp.Planner(hp.world_from_dict(base()))
    world = planner.query_world({"x": 2, "y": 3, "yaw_deg": 90}, {"x": 8, "y": 3, "yaw": "free"})
    assert world.start == hp.Pose(2.0, 3.0, math.pi / 2) and world.goal == hp.Pose(8.0, 3.0)


def test_a_yaw_in_degrees_is_accepted_up_to_one_turn():
    for deg in (-360, 360):
        hp.world_from_dict(base(goal={"x": 9, "y": 3, "yaw_deg": deg}))
    for deg in (-360.001, 360.001):
        with pytest.raises(hp.WorldError, match=r"key 'goal.yaw_deg': .* outside the range"):
            hp.world_from_dict(base(goal={"x": 9, "y": 3, "yaw_deg": deg}))


def test_a_path_between_mapping_poses_is_safe_by_the_oracle():
    """A world whose start is written ``{x, y, yaw_deg}`` and whose goal has ``yaw: free``
    is planned, and the independent oracle, reading those forms itself, finds the path
    keeping the clearance, leaving the start along its heading and ending at the goal."""
    from factory import square
    from oracle import assert_safe

    desc = base(
        obstacles=[square(4.0, 2.0, 2.0)],
        start={"x": 1.0, "y": 3.0, "yaw_deg": 90},
        goal={"x": 9.0, "y": 3.0, "yaw": "free"},
    )
    res = hp.solve(desc, {"track": False})
    assert res.status == "ok", res.message
    rep = assert_safe(desc, res.curve)
    assert rep.start_heading_error is not None and rep.start_heading_error <= 1e-5
    assert rep.goal_heading_error is None  # free: nothing to hold
