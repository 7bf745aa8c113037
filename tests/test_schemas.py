"""The JSON Schemas shipped in ``hybridplan/schemas/`` agree with the code.

* the shipped files are what :func:`hybridplan.schemas.build.build` makes from the code (the
  world keys, the one ranges table, the options, the result's layout), and are valid schemas;
* every bundled world validates, and so do the results of solving them (with and without
  the drive) and the ``nav_msgs/Path`` exports;
* an invalid world is refused by the schema and by :func:`hybridplan.load_world`, both naming
  the same key.
"""

from __future__ import annotations

import doctest
import json
import re
from pathlib import Path

import pytest
import yaml

import hybridplan as hp
import hybridplan.schemas
from hybridplan.schemas import build, problems, schema
from hybridplan.world.ranges import RANGES
from tests import factory

jsonschema = pytest.importorskip("jsonschema", reason="the schema tests need jsonschema")

ROOT = Path(__file__).resolve().parents[1]
WORLDS = sorted((ROOT / "worlds").glob("*.yaml")) + sorted((ROOT / "worlds").glob("*/*.yaml"))
#: map_server files, which are not worlds
WORLDS = [p for p in WORLDS if p.parent.name != "maps"]


@pytest.mark.parametrize("name", build.NAMES)
def test_shipped_schema_is_built_from_the_code(name):
    shipped = (ROOT / "hybridplan" / "schemas" / f"{name}.schema.json").read_text()
    assert shipped == build.dumps(build.build(name)), (
        f"{name}.schema.json is stale: run python -m hybridplan.schemas"
    )
    jsonschema.Draft202012Validator.check_schema(schema(name))
    assert "format_version" in schema(name)


def test_result_schema_names_the_format_version():
    from hybridplan.result import FORMAT_VERSION

    s = schema("result")
    assert s["properties"]["format_version"] == {"const": FORMAT_VERSION}
    assert s["format_version"] == FORMAT_VERSION


def _node(key: str) -> dict:
    """The schema of a key of :data:`RANGES` (``robot.wheelbase``, ``obstacles[*][*][*]``)."""
    node = schema("world")
    head, *indices = key.split("[")
    parts = head.split(".")
    for k, part in enumerate(parts):
        node = node["properties"][part]
        if "anyOf" in node:  # the branch that goes on: a mapping for a named key, else the first
            inner = parts[k + 1] if k + 1 < len(parts) else None
            node = next(
                b for b in node["anyOf"] if inner is None or inner in b.get("properties", {})
            )
    for index in indices:
        i = index.rstrip("]")
        node = node["items"] if i == "*" and "items" in node and node["items"] else node
        if "prefixItems" in node:
            node = node["prefixItems"][0 if i == "*" else int(i)]
        elif i != "*":
            raise KeyError(key)
        node = node["anyOf"][0] if "anyOf" in node else node
    return node


WORLD_RANGES = [k for k in RANGES if not k.startswith("options.") and k != "world_size"]


@pytest.mark.parametrize("key", WORLD_RANGES)
def test_numeric_bounds_are_the_ranges_table(key):
    r, node = RANGES[key], _node(key)
    assert node["type"] == "number"
    assert node["exclusiveMinimum" if r.low_open else "minimum"] == r.low
    assert node["exclusiveMaximum" if r.high_open else "maximum"] == r.high


@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.name)
def test_bundled_world_validates(path):
    data = yaml.safe_load(path.read_text())
    assert problems(data) == []
    world = hp.load_world(path)
    if world.grid is None:  # the processed description is a world file too
        assert problems(json.loads(json.dumps(world.to_dict()))) == []


def _result_problems(res) -> list[str]:
    return problems(json.loads(json.dumps(res.to_dict())), "result")


@pytest.mark.parametrize(
    "path", [p for p in WORLDS if p.parent.name == "worlds"], ids=lambda p: p.name
)
def test_result_of_a_bundled_world_validates(path):
    res = hp.solve(hp.load_world(path), route="graph", track=False)
    assert _result_problems(res) == [], res.status


def test_result_with_the_drive_and_its_exports_validate(tmp_path):
    res = hp.solve(hp.load_world(ROOT / "worlds" / "sparse.yaml"), route="graph")
    assert res.ok and "tracking" in res.to_dict()
    assert _result_problems(res) == []
    hp.write_result(res, tmp_path / "result.json")
    assert problems(json.loads((tmp_path / "result.json").read_text()), "result") == []
    from hybridplan.interop.exports import write_export

    for ext in (".json", ".yaml"):
        out = write_export(res, tmp_path / f"path{ext}")
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        assert problems(yaml.load(out.read_text(), Loader=loader), "path") == []


def test_results_that_are_not_ok_validate():
    wall = [factory.rect(4.0, 0.0, 6.0, 2.85), factory.rect(4.0, 3.15, 6.0, 6.0)]
    infeasible = hp.solve(factory.build(factory.base(obstacles=wall)), route="graph", track=False)
    assert infeasible.status == "infeasible"  # a 0.3 m gap, a 0.2 m margin on either side
    assert _result_problems(infeasible) == []
    user = hp.smooth([(1.0, 3.0), (9.0, 3.0)], factory.build(factory.empty_box()), track=False)
    assert user.to_dict()["options"]["route"] == "user"
    assert _result_problems(user) == []


def test_a_result_with_a_bad_value_is_refused():
    d = hp.solve(hp.load_world(ROOT / "worlds" / "sparse.yaml"), route="graph", track=False)
    d = json.loads(json.dumps(d.to_dict()))
    d["status"] = "fine"
    d["options"]["method"] = "spline"
    del d["format_version"]
    found = problems(d, "result")
    assert any("key 'status'" in p for p in found)
    assert any("key 'options.method'" in p for p in found)
    assert any("key 'format_version' is missing" in p for p in found)


def _loader_key(data: dict) -> str:
    with pytest.raises(hp.WorldError) as e:
        hp.world_from_dict(data)
    return re.search(r"key '([^']+)'", str(e.value)).group(1)


def _robot(**kw):
    return factory.base(robot=kw)


BAD_WORLDS = {
    "unknown top-level key": factory.base(safety_margn=0.1),
    "unknown robot key": _robot(wheel_base=0.4),
    "negative margin": factory.base(safety_margin=-0.1),
    "start beyond any plausible coordinate": factory.base(start=[2e5, 3.0]),
    "yaw in degrees": factory.base(goal=[9.0, 3.0, 90.0]),
    "start of four numbers": factory.base(start=[1.0, 3.0, 0.0, 1.0]),
    "pose mapping without a heading": factory.base(start={"x": 1.0, "y": 3.0}),
    "pose mapping without y": factory.base(start={"x": 1.0, "yaw": 0.0}),
    "pose mapping with both headings": factory.base(goal={"x": 9, "y": 3, "yaw": 0, "yaw_deg": 0}),
    "yaw neither a number nor free": factory.base(goal={"x": 9.0, "y": 3.0, "yaw": "any"}),
    "yaw null": factory.base(goal={"x": 9.0, "y": 3.0, "yaw": None}),
    "yaw_deg free": factory.base(goal={"x": 9.0, "y": 3.0, "yaw_deg": "free"}),
    "yaw_deg beyond one turn": factory.base(goal={"x": 9.0, "y": 3.0, "yaw_deg": 400}),
    "yaw in radians beyond one turn": factory.base(goal={"x": 9.0, "y": 3.0, "yaw": 7.0}),
    "misspelt pose key": factory.base(start={"x": 1.0, "y": 3.0, "yaw_degs": 0}),
    "free in the list form": factory.base(start=[1.0, 3.0, "free"]),
    "pose x far away": factory.base(start={"x": 2e5, "y": 3.0, "yaw": 0.0}),
    "steering of 90 degrees": _robot(max_steering_deg=90),
    "zero wheelbase": _robot(wheelbase=0),
    "radius and footprint": _robot(radius=0.2, footprint=factory.rect(-0.2, -0.2, 0.2, 0.2)),
    "reverse not a boolean": _robot(reverse="yes"),
    "obstacle vertex far away": factory.base(obstacles=[[[1, 1], [2, 1], [2e5, 2]]]),
    "obstacle of two vertices": factory.base(obstacles=[[[1, 1], [2, 1]]]),
    "unknown objective": factory.base(smoother={"objective": "fast"}),
    "negative lambda": factory.base(smoother={"lambda": -1}),
    "no goal": {k: v for k, v in factory.base().items() if k != "goal"},
    "no bounds": {k: v for k, v in factory.base().items() if k != "bounds"},
    "unknown pixels without a map": factory.base(unknown="free"),
    "a name that is not text": factory.base(name=3),
}


@pytest.mark.parametrize("case", BAD_WORLDS, ids=str)
def test_invalid_world_is_refused_naming_the_loaders_key(case):
    data = BAD_WORLDS[case]
    key = _loader_key(data)
    found = problems(data)
    assert found, f"{case}: the schema accepts it"
    named = {m for p in found for m in re.findall(r"key '([^']+)'", p)}
    assert key in named, f"{case}: the loader names {key!r}, the schema {found}"


def test_map_world_with_obstacles_is_refused_naming_obstacles():
    data = yaml.safe_load((ROOT / "worlds" / "warehouse_map.yaml").read_text())
    data["obstacles"] = [factory.square(1, 1, 1)]
    with pytest.raises(hp.WorldError, match="key 'obstacles'"):
        hp.world_from_dict(data, str(ROOT / "worlds" / "warehouse_map.yaml"))
    assert any("key 'obstacles'" in p for p in problems(data))


def test_what_only_the_loader_checks():
    """Relations between values are beyond a JSON Schema: the loader refuses them alone."""
    for data in (factory.base(start=[11.0, 3.0]), factory.base(bounds=[10, 0, 0, 6])):
        assert problems(data) == []
        with pytest.raises(hp.WorldError):
            hp.world_from_dict(data)


def test_examples_in_the_docstrings_run():
    assert doctest.testmod(hybridplan.schemas, raise_on_error=False).failed == 0
