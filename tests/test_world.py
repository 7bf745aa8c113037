"""The world model: bundled worlds, obstacle processing, the bad-input table, generated worlds.

Every bad input is checked twice: through :func:`load_world` (a WorldError naming the file
and the key) and through ``hybridplan validate FILE`` in a subprocess (exit status 2, one line
on stderr, no traceback).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import factory
import numpy as np
import pytest
import yaml
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

import hybridplan.world.model as world_mod
from hybridplan.cells.decomposition import decompose
from hybridplan.errors import HybridPlanError, WorldError
from hybridplan.geometry import is_convex, polygons_of, signed_area
from hybridplan.world.generators import (
    corridor_world,
    field_world,
    random_world,
    start_goal_connected,
    world_to_yaml,
)
from hybridplan.world.model import load_world, world_from_dict

ROOT = factory.ROOT


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("hybridplan")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("hybridplan")
    return [found] if found else [sys.executable, "-m", "hybridplan.cli"]


CLI = _cli()


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HYBRIDPLAN_DEBUG"}
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, timeout=60, cwd=cwd, env=env
    )


def region_of(obstacles) -> object:
    return unary_union([Polygon(o) for o in obstacles]) if len(obstacles) else Polygon()


def same_component(world, region) -> bool:
    s, g = Point(world.start.xy), Point(world.goal.xy)
    for p in polygons_of(region):
        if p.distance(s) <= 1e-9:
            return p.distance(g) <= 1e-9
    return False


# --------------------------------------------------------------------------- bundled worlds


@pytest.mark.parametrize("path", factory.BUNDLED, ids=lambda p: p.stem)
def test_bundled_world_loads_and_admits_a_safe_path(path):
    w = load_world(path)
    assert w.source == str(path)
    assert w.safety_margin == 0.2 and w.lam == 10.0
    assert w.robot.wheelbase == 0.35 and math.isclose(math.degrees(w.robot.max_steering), 35.0)
    assert w.start.yaw is not None and w.goal.yaw is not None
    assert path.read_text().startswith("#"), "every bundled world starts with a comment header"
    # A path keeping safety_margin + circumradius exists: start and goal are connected in the
    # eroded free space that the smoother decomposes.
    dec = decompose(w, "triangular", w.clearance)
    assert same_component(w, dec.region)
    d = w.distance_to_obstacles(np.array([w.start.xy, w.goal.xy]))
    assert np.all(d >= w.clearance)


def test_bundled_set_is_complete():
    names = {p.stem for p in factory.BUNDLED}
    assert {"sparse", "narrow_passage", "office", "field", "slalom", "parking"} <= names
    assert load_world(factory.WORLDS_DIR / "parking.yaml").robot.footprint is not None
    assert 25 <= len(load_world(factory.WORLDS_DIR / "field.yaml").obstacles) <= 40


def test_bundled_worlds_validate_on_the_cli():
    for path in factory.BUNDLED:
        r = run_cli("validate", str(path))
        assert r.returncode == 0, r.stderr
        assert r.stdout.count("\n") == 1 and ": ok: " in r.stdout


def test_narrow_passage_is_narrow():
    """The passages are a bit wider than 2 x margin: open at r = margin, shut at r = 0.35 m."""
    w = load_world(factory.WORLDS_DIR / "narrow_passage.yaml")
    assert same_component(w, decompose(w, "triangular", w.clearance).region)
    assert not same_component(w, decompose(w, "triangular", 0.35).region)


def test_parking_needs_the_footprint_margin():
    """The west aisle is open for a point robot, shut for the footprint's circumradius."""
    w = load_world(factory.WORLDS_DIR / "parking.yaml")
    assert math.isclose(w.clearance, 0.2 + math.hypot(0.45, 0.15))
    pillar_gap = box(0.0, 4.0, 3.0, 5.0)  # between the left wall and the island
    open_point = decompose(w, "triangular", 0.2).region.intersection(pillar_gap)
    shut_robot = decompose(w, "triangular", w.clearance).region.intersection(pillar_gap)
    assert open_point.area > 0.1 and shut_robot.area < 1e-9


def test_infeasible_gap_validates_but_has_no_safe_path():
    path = factory.DATA_DIR / "infeasible_gap.yaml"
    w = load_world(path)
    assert run_cli("validate", str(path)).returncode == 0
    assert same_component(w, decompose(w, "triangular", 0.0).region)
    assert not same_component(w, decompose(w, "triangular", w.clearance).region)


# --------------------------------------------------------------------------- processing


@pytest.mark.parametrize("name", sorted(factory.ALL))
def test_factory_worlds_build(name):
    w = factory.build(factory.ALL[name]())
    for o in w.obstacles:
        assert is_convex(o) and signed_area(o) > 0


def _assert_same_region(a, b, tol=1e-9):
    assert a.symmetric_difference(b).area <= tol * max(1.0, b.area)


def _assert_partition(pieces, target):
    """Convex CCW pieces, pairwise non-overlapping, whose union is ``target``."""
    for o in pieces:
        assert signed_area(o) > 0 and is_convex(o)
        p = Polygon(o)
        assert math.isclose(p.convex_hull.area, p.area, rel_tol=1e-9)
    _assert_same_region(region_of(pieces), target)
    assert math.isclose(sum(Polygon(o).area for o in pieces), target.area, rel_tol=1e-9)


def test_non_convex_polygon_is_split_into_convex_pieces():
    w = factory.build(factory.non_convex())
    assert len(w.obstacles) >= 2
    _assert_partition(w.obstacles, Polygon(factory.U_POLYGON))


def test_overlapping_obstacles_are_merged():
    d = factory.l_shape()
    w = factory.build(d)
    union = unary_union([Polygon(o) for o in d["obstacles"]])
    _assert_partition(w.obstacles, union)
    # The overlap square is counted once.
    assert math.isclose(sum(Polygon(o).area for o in w.obstacles), 3.5 + 3.5 - 1.0)


def test_obstacles_past_the_bounds_are_clipped():
    d = factory.past_bounds()
    w = factory.build(d)
    clipped = Polygon(d["obstacles"][0]).intersection(box(*d["bounds"]))
    _assert_partition(w.obstacles, clipped)
    xmin, ymin, xmax, ymax = w.bounds
    for o in w.obstacles:
        assert np.all(o >= [xmin, ymin]) and np.all(o <= [xmax, ymax])


def test_either_vertex_orientation_is_accepted():
    ccw = factory.one_square()
    cw = factory.one_square()
    cw["obstacles"] = [o[::-1] for o in cw["obstacles"]]
    a, b = factory.build(ccw), factory.build(cw)
    _assert_same_region(a.obstacle_region, b.obstacle_region)
    assert all(signed_area(o) > 0 for o in b.obstacles)


def test_repeated_closing_vertex_is_accepted():
    d = factory.one_square()
    d["obstacles"] = [d["obstacles"][0] + [d["obstacles"][0][0]]]
    w = factory.build(d)
    assert len(w.obstacles) == 1 and len(w.obstacles[0]) == 4


def test_to_dict_round_trips():
    w = factory.build(factory.l_shape())
    w2 = world_from_dict(w.to_dict())
    _assert_same_region(w.obstacle_region, w2.obstacle_region)
    assert w2.start == w.start and w2.goal == w.goal and w2.clearance == w.clearance


# --------------------------------------------------------------------------- bad inputs

_BASE_KEYS = {
    "bounds": "[0, 0, 10, 6]",
    "obstacles": "\n  - [[4, 2], [6, 2], [6, 4], [4, 4]]",
    "start": "[1, 3, 0]",
    "goal": "[9, 3, 0]",
    "safety_margin": "0.2",
    "smoother": "{lambda: 10}",
    "robot": "{radius: 0.0}",
}


def world_text(**over: str | None) -> str:
    """YAML text of a valid world with some keys replaced (value text) or removed (None)."""
    keys = {**_BASE_KEYS, **over}
    return "".join(f"{k}: {v}\n" for k, v in keys.items() if v is not None)


@dataclass
class Bad:
    """One row of the bad-input table.

    ``content`` is the file's text or bytes; the special values ``MISSING``, ``DIRECTORY`` and
    ``OVERSIZED`` make the path a missing file, a directory or a sparse file larger than
    MAX_FILE_BYTES. ``key`` is the key the message must name (None: a whole-file problem);
    ``words`` must appear in the message.
    """

    id: str
    content: str | bytes
    key: str | None
    words: tuple[str, ...]


MISSING, DIRECTORY, OVERSIZED = "<missing>", "<directory>", "<oversized>"
SENTINEL = "PWNED_SENTINEL"

BAD = [
    Bad(
        "malformed_yaml", "bounds: [0, 0, 10, 6\nstart: [1, 3]\n", None, ("malformed YAML", "line")
    ),
    Bad("malformed_indent", "bounds: [0, 0, 10, 6]\n  start: [1, 3]\n", None, ("malformed",)),
    Bad("empty_file", b"", None, ("empty",)),
    Bad("whitespace_only", b"  \n\t\n   \n", None, ("empty",)),
    Bad("comments_only", "# nothing here\n", None, ("empty",)),
    Bad("binary_file", bytes(range(256)) * 4, None, ("binary",)),
    Bad("non_utf8", world_text(name="caf\xe9").encode("latin-1"), None, ("UTF-8",)),
    Bad("top_level_list", "- 1\n- 2\n", None, ("mapping",)),
    Bad("missing_bounds", world_text(bounds=None), "bounds", ("missing",)),
    Bad("missing_start", world_text(start=None), "start", ("missing",)),
    Bad("missing_goal", world_text(goal=None), "goal", ("missing",)),
    Bad("unknown_top_key", world_text(obstacels="[]"), "obstacels", ("unknown key", "obstacles")),
    Bad(
        "unknown_robot_key",
        world_text(robot="{radius: 0, wheel_base: 0.35}"),
        "robot.wheel_base",
        ("unknown key", "wheelbase"),
    ),
    Bad("robot_not_mapping", world_text(robot="[1, 2]"), "robot", ("mapping",)),
    Bad(
        "string_for_number",
        world_text(bounds="[0, 0, ten, 6]"),
        "bounds[2]",
        ("expected a number",),
    ),
    Bad(
        "bool_for_number", world_text(safety_margin="true"), "safety_margin", ("expected a number",)
    ),
    Bad("mapping_without_yaw", world_text(start="{x: 1, y: 3}"), "start.yaw", ("yaw: free",)),
    Bad("text_for_pose", world_text(start="here"), "start", ("expected [x, y], [x, y, yaw]",)),
    Bad("wrong_length_list", world_text(goal="[9, 3, 0, 1]"), "goal", ("2 or 3",)),
    Bad("nan", world_text(safety_margin=".nan"), "safety_margin", ("finite",)),
    Bad("inf", world_text(bounds="[0, 0, .inf, 6]"), "bounds[2]", ("finite",)),
    Bad("negative_inf_start", world_text(start="[-.inf, 3]"), "start[0]", ("finite",)),
    Bad("inverted_bounds", world_text(bounds="[10, 0, 0, 6]"), "bounds", ("xmin < xmax",)),
    Bad(
        "too_few_vertices",
        world_text(obstacles="[[[1, 1], [2, 2], [1, 1]]]"),
        "obstacles[0]",
        ("3 distinct",),
    ),
    Bad(
        "two_vertices", world_text(obstacles="[[[1, 1], [2, 2]]]"), "obstacles[0]", ("3 distinct",)
    ),
    Bad(
        "zero_area",
        world_text(obstacles="[[[1, 1], [2, 2], [3, 3]]]"),
        "obstacles[0]",
        ("zero area",),
    ),
    Bad(
        "bow_tie",
        world_text(obstacles="[[[4, 1], [6, 3], [6, 1], [4, 2]]]"),
        "obstacles[0]",
        ("not simple", "self-intersection"),
    ),
    # A symmetric bow-tie: its shoelace area is 0, but it is self-intersecting, not degenerate.
    Bad(
        "bow_tie_symmetric",
        world_text(obstacles="[[[4, 1], [6, 3], [6, 1], [4, 3]]]"),
        "obstacles[0]",
        ("not simple", "self-intersection"),
    ),
    Bad(
        "vertex_not_a_pair",
        world_text(obstacles="[[[1, 1], [2, 2, 3], [1, 2]]]"),
        "obstacles[0][1]",
        ("expected a list of 2",),
    ),
    Bad("start_outside_bounds", world_text(start="[-1, 3]"), "start", ("outside the bounds",)),
    Bad("goal_outside_bounds", world_text(goal="[11, 3]"), "goal", ("outside the bounds",)),
    Bad("start_in_obstacle", world_text(start="[5, 3]"), "start", ("inside an obstacle",)),
    Bad("goal_in_obstacle", world_text(goal="[5.5, 2.5]"), "goal", ("inside an obstacle",)),
    Bad("start_in_margin_zone", world_text(start="[3.9, 3]"), "start", ("closer than",)),
    Bad("goal_in_margin_zone_of_bounds", world_text(goal="[9.9, 3]"), "goal", ("closer than",)),
    Bad(
        "start_in_margin_zone_of_robot",
        world_text(start="[3.6, 3]", robot="{radius: 0.3}"),
        "start",
        ("closer than", "0.500"),
    ),
    Bad("negative_margin", world_text(safety_margin="-0.1"), "safety_margin", (">= 0",)),
    Bad("negative_lambda", world_text(smoother="{lambda: -1}"), "smoother.lambda", (">= 0",)),
    Bad(
        "python_tag",
        world_text(name=f'!!python/object/apply:os.system ["echo hi > {SENTINEL}"]'),
        None,
        ("malformed YAML", "python/object"),
    ),
    Bad(
        "python_tag_top_level",
        f'!!python/object/apply:os.system ["echo hi > {SENTINEL}"]\n',
        None,
        ("malformed YAML", "python/object"),
    ),
    Bad("file_does_not_exist", MISSING, None, ("cannot read", "No such file")),
    Bad("directory", DIRECTORY, None, ("not a regular file",)),
    Bad("oversized_file", OVERSIZED, None, ("larger than the limit",)),
]


def make_bad(tmp_path: Path, case: Bad) -> Path:
    path = tmp_path / f"{case.id}.yaml"
    if case.content == MISSING:
        return path
    if case.content == DIRECTORY:
        path.mkdir()
        return path
    if case.content == OVERSIZED:
        with open(path, "wb") as f:  # sparse: no disk space is used
            f.write(b"bounds: [0, 0, 1, 1]\n")
            f.truncate(world_mod.MAX_FILE_BYTES + 1)
        return path
    data = case.content
    if isinstance(data, str):
        data = data.replace(SENTINEL, str(tmp_path / SENTINEL)).encode("utf-8")
    path.write_bytes(data)
    return path


def _check_message(msg: str, path: Path, case: Bad) -> None:
    assert str(path) in msg, f"message does not name the file: {msg}"
    if case.key is not None:
        assert f"'{case.key}'" in msg, f"message does not name key {case.key!r}: {msg}"
    for w in case.words:
        assert w.lower() in msg.lower(), f"{w!r} not in: {msg}"
    assert "\n" not in msg


def _ids(c) -> str:
    return c.id


@pytest.mark.parametrize("case", BAD, ids=_ids)
def test_bad_input_load_world(tmp_path, case):
    path = make_bad(tmp_path, case)
    with pytest.raises(WorldError) as info:
        load_world(path)
    assert isinstance(info.value, HybridPlanError)
    _check_message(str(info.value), path, case)
    assert not (tmp_path / SENTINEL).exists(), "a YAML tag ran a command"


@pytest.mark.parametrize("case", BAD, ids=_ids)
def test_bad_input_cli(tmp_path, case):
    path = make_bad(tmp_path, case)
    r = run_cli("validate", str(path), cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stdout + r.stderr
    lines = r.stderr.strip("\n").split("\n")
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("hybridplan: error: ")
    _check_message(lines[0], path, case)
    assert r.stdout == ""
    assert not (tmp_path / SENTINEL).exists(), "a YAML tag ran a command"


def test_file_size_limit_is_checked_before_reading(tmp_path, monkeypatch):
    path = factory.write(tmp_path / "w.yaml", factory.one_square())
    load_world(path)
    monkeypatch.setattr(world_mod, "MAX_FILE_BYTES", 16)
    with pytest.raises(WorldError, match="larger than the limit of 16"):
        load_world(path)


# --------------------------------------------------------------------------- generated worlds


def test_random_world_is_deterministic_and_valid():
    a, b = random_world(3), random_world(3)
    assert a == b
    assert random_world(4) != a
    w = world_from_dict(a)
    assert start_goal_connected(w)
    d = w.distance_to_obstacles(np.array([w.start.xy, w.goal.xy]))
    assert np.all(d >= w.clearance + 0.1 - 1e-9)


def test_random_world_separation_and_radius():
    d = random_world(11, n_obstacles=15, separation=0.8, robot_radius=0.25)
    w = world_from_dict(d)
    assert len(w.obstacles) == 15 and w.clearance == 0.45
    polys = [Polygon(o) for o in d["obstacles"]]
    for i, p in enumerate(polys):
        assert all(p.distance(q) >= 0.8 - 1e-9 for q in polys[i + 1 :])
    assert start_goal_connected(w)


def test_random_world_refuses_bad_parameters():
    with pytest.raises(WorldError, match="n_obstacles"):
        random_world(0, n_obstacles=-1)
    with pytest.raises(WorldError, match="margin"):
        random_world(0, margin=float("nan"))
    with pytest.raises(WorldError, match="attempts"):
        random_world(0, n_obstacles=0, bounds=(0, 0, 1, 1), margin=0.45, max_attempts=2)


def test_world_yaml_round_trips(tmp_path):
    d = random_world(5, n_obstacles=6)
    text = world_to_yaml(d, "a header\nsecond line")
    assert text.startswith("# a header\n# second line\n")
    assert yaml.safe_load(text) == d
    w = load_world(factory.write(tmp_path / "x.yaml", yaml.safe_load(text)))
    assert len(w.obstacles) >= 1


@pytest.mark.parametrize("n", [10, 50])
def test_benchmark_generators_scale(n):
    w = world_from_dict(corridor_world(n))
    assert abs(len(decompose(w, "triangular").cells) - n) <= 4
    assert start_goal_connected(w)
    w = world_from_dict(field_world(n))
    assert len(w.obstacles) == n
    assert 5 * n <= len(decompose(w, "triangular").cells) <= 11 * n + 2
    assert start_goal_connected(w)


def test_random_world_script(tmp_path):
    out = tmp_path / "w.yaml"
    script = ROOT / "scripts" / "random_world.py"
    r = subprocess.run(
        [sys.executable, str(script), "5", "--obstacles", "7", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith("# ")
    assert yaml.safe_load(out.read_text()) == random_world(5, n_obstacles=7)
    assert run_cli("validate", str(out)).returncode == 0
    r = subprocess.run(
        [sys.executable, str(script), "5", "--margin", "-1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "text, needle",
    [
        ("bounds: [0, 0, 1" + "0" * 400 + ", 6]\nstart: [1, 1]\ngoal: [5, 5]\n", "too large"),
        (
            "bounds: [0, 0, 10, 6]\nstart: [1, 1]\ngoal: [5, 5]\nsafety_margin: 2001-02-30\n",
            "malformed",
        ),
        ("[" * 50000, "malformed"),
        ("bounds: &b [0, 0, 10, 6]\nstart: [1, 1]\ngoal: [5, 5]\nobstacles: [*b]\n", "alias"),
        ("bounds: [0, 0, 10, 6]\nstart: [1, 1]\ngoal: [5, 5]\ngoal: [6, 5]\n", "duplicate"),
        ("bounds: [0, 0, 10, 6]\nstart: [1, 1]\ngoal: [5, 5]\nobstacles: 0\n", "obstacles"),
        ("bounds: [0, 0, 10, 6]\nstart: [1, 1]\ngoal: [5, 5]\nsmoother: []\n", "smoother"),
    ],
    ids=[
        "huge_int",
        "bad_date",
        "deep_nesting",
        "alias",
        "duplicate_key",
        "obstacles_zero",
        "smoother_list",
    ],
)
def test_hostile_yaml_is_refused_cleanly(tmp_path, text, needle):
    f = tmp_path / "w.yaml"
    f.write_text(text)
    with pytest.raises(WorldError) as e:
        load_world(f)
    assert needle in str(e.value).lower()
    p = subprocess.run(
        [sys.executable, "-m", "hybridplan.cli", "validate", str(f)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_goal_on_the_start_is_refused(tmp_path):
    f = tmp_path / "same.yaml"
    f.write_text("bounds: [0, 0, 10, 10]\nstart: [5, 5, 0]\ngoal: [5, 5, 1]\n")
    with pytest.raises(WorldError, match="goal.*coincides with the start"):
        load_world(f)
