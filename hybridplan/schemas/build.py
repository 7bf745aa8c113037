"""Build the JSON Schemas of hybridplan's files from the code that reads and writes them.

The schemas shipped in this folder (``world.schema.json``, ``result.schema.json``,
``path.schema.json``) are the output of :func:`build`; ``python -m hybridplan.schemas``
writes them again after a change of the world keys (:mod:`hybridplan.world.model`), of the
plausible ranges (:data:`hybridplan.world.ranges.RANGES`, the one table the numeric bounds
come from), of the options (:class:`hybridplan.Options`) or of the result's layout, and
``tests/test_schemas.py`` checks that the shipped files are what :func:`build` gives.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["NAMES", "WORLD_FORMAT_VERSION", "build", "write_all"]

#: The schemas: world file, ``result.json``, the ``nav_msgs/Path`` export (JSON or YAML).
NAMES = ("world", "result", "path")
#: Version of the world-file format the world schema describes (world files carry no version
#: key; the schema's ``format_version`` annotation says which format it is).
WORLD_FORMAT_VERSION = 1
DRAFT = "https://json-schema.org/draft/2020-12/schema"
HERE = Path(__file__).resolve().parent


def _range(key: str, **extra: Any) -> dict[str, Any]:
    """A number schema with the bounds of ``RANGES[key]``."""
    from ..world.ranges import RANGES

    r = RANGES[key]
    out: dict[str, Any] = {"type": "number"}
    out["exclusiveMinimum" if r.low_open else "minimum"] = r.low
    out["exclusiveMaximum" if r.high_open else "maximum"] = r.high
    if r.unit:
        out["description"] = f"[{r.unit}]"
    out.update(extra)
    return out


def _or_null(schema: dict[str, Any]) -> dict[str, Any]:
    return {"anyOf": [schema, {"type": "null"}]}


def _points(key: str, min_items: int, max_items: int | None = None) -> dict[str, Any]:
    """A list of ``[x, y]`` points, each coordinate in ``RANGES[key]``."""
    xy = _range(key)
    out: dict[str, Any] = {
        "type": "array",
        "items": {"type": "array", "items": xy, "minItems": 2, "maxItems": 2},
        "minItems": min_items,
    }
    if max_items is not None:
        out["maxItems"] = max_items
    return out


def _pose(key: str) -> dict[str, Any]:
    """A start or goal: ``[x, y]``, ``[x, y, yaw]``, or a mapping of ``x``, ``y`` and one of
    ``yaw`` (a number or ``free``) and ``yaw_deg`` (:func:`hybridplan.world.values.pose`)."""
    from ..world.values import FREE, POSE_KEYS

    listed = {
        "type": "array",
        "description": "[x, y] (free heading) or [x, y, yaw] [m, m, rad]",
        "prefixItems": [_range(f"{key}[*]"), _range(f"{key}[*]"), _range(f"{key}[2]")],
        "items": False,
        "minItems": 2,
        "maxItems": 3,
    }
    props = {
        "x": _range(f"{key}.x"),
        "y": _range(f"{key}.y"),
        "yaw": {"anyOf": [_range(f"{key}.yaw"), {"const": FREE}]},
        "yaw_deg": _range(f"{key}.yaw_deg"),
    }
    _same_keys(key, props, POSE_KEYS)
    mapping = {
        "type": "object",
        "description": f"x, y [m] and a heading: yaw [rad] or {FREE}, or yaw_deg [deg]",
        "properties": props,
        "additionalProperties": False,
        "required": ["x", "y"],
        "anyOf": [{"required": ["yaw"]}, {"required": ["yaw_deg"]}],
        "not": {"required": ["yaw", "yaw_deg"]},
    }
    return {"anyOf": [listed, mapping]}


def _same_keys(where: str, props: dict[str, Any], keys: set[str]) -> None:
    """Refuse a schema whose keys differ from the loader's (a key added to one only)."""
    if set(props) != keys:
        raise RuntimeError(
            f"world schema, {where}: keys {sorted(set(props) ^ keys)} are known to only one "
            "of the loader (hybridplan.world.model) and the schema: add them to both"
        )


def world_schema() -> dict[str, Any]:
    """The schema of a world file (``docs/world-format.md``)."""
    from ..world import model
    from ..world.values import MAX_VERTICES

    robot_props: dict[str, Any] = {
        "radius": _range("robot.radius", description="disc robot radius [m]"),
        "footprint": _points("robot.footprint[*][*]", 3, MAX_VERTICES)
        | {"description": "convex polygon [m] in the body frame (x forward)"},
        "wheelbase": _range("robot.wheelbase"),
        "max_speed": _range("robot.max_speed"),
        "max_steering_deg": _range("robot.max_steering_deg"),
        "max_accel": _or_null(_range("robot.max_accel")) | {"description": "null: no limit"},
        "max_lat_accel": _or_null(_range("robot.max_lat_accel")),
        "max_steering_rate_deg": _or_null(_range("robot.max_steering_rate_deg")),
        "reverse": {"type": "boolean"},
        "max_reverse_speed": _or_null(_range("robot.max_reverse_speed")),
    }
    smoother_props: dict[str, Any] = {
        "lambda": _range("smoother.lambda"),
        "objective": {"enum": list(model.OBJECTIVES)},
        "smoothness": _range("smoother.smoothness"),
    }
    top: dict[str, Any] = {
        "name": {"type": "string"},
        "bounds": {
            "type": "array",
            "description": "[xmin, ymin, xmax, ymax] [m]",
            "items": _range("bounds[*]"),
            "minItems": 4,
            "maxItems": 4,
        },
        "obstacles": _or_null(
            {
                "type": "array",
                "items": _points("obstacles[*][*][*]", 3, MAX_VERTICES),
                "maxItems": model.MAX_OBSTACLES,
            }
        ),
        "start": _pose("start"),
        "goal": _pose("goal"),
        "robot": _or_null(
            {
                "type": "object",
                "properties": robot_props,
                "additionalProperties": False,
                "not": {"required": ["radius", "footprint"]},
            }
        ),
        "safety_margin": _range("safety_margin"),
        "smoother": _or_null(
            {"type": "object", "properties": smoother_props, "additionalProperties": False}
        ),
        "map": {
            "type": "string",
            "pattern": r"\S",
            "description": "a map_server YAML file, relative to the world file",
        },
        "unknown": {"enum": ["blocked", "free"]},
    }
    _same_keys("top level", top, model._TOP_KEYS)
    _same_keys("robot", robot_props, model._ROBOT_KEYS)
    _same_keys("smoother", smoother_props, model._SMOOTHER_KEYS)
    return {
        "$schema": DRAFT,
        "$id": f"urn:hybridplan:schema:world:{WORLD_FORMAT_VERSION}",
        "title": "hybridplan world file",
        "description": "A planning problem: bounds and obstacles (or a ROS map), start, goal, "
        "robot, safety margin (docs/world-format.md). Numeric bounds are the plausible ranges "
        "of hybridplan.world.ranges. Not expressible here, checked by the loader only: "
        "xmin < xmax and ymin < ymax, world width and height, polygons simple and with area, "
        "a convex footprint, start and goal inside the bounds, clear of obstacles and apart, "
        "and a turning circle that fits in the world.",
        "format_version": WORLD_FORMAT_VERSION,
        "type": "object",
        "properties": top,
        "additionalProperties": False,
        "required": ["start", "goal"],
        "allOf": [
            {"anyOf": [{"required": ["bounds"]}, {"required": ["map"]}], "x-key": "bounds"},
        ],
        "dependentRequired": {"unknown": ["map"]},
        "dependentSchemas": {"map": {"not": {"required": ["obstacles"]}, "x-key": "obstacles"}},
    }


# --------------------------------------------------------------------------- result.json

FLOAT = {"$ref": "#/$defs/float"}
POINT = {"type": "array", "items": FLOAT, "minItems": 2, "maxItems": 2}
POINTS = {"type": "array", "items": POINT}


@dataclass
class _StubWorld:
    lam: float = 10.0


def _options_schema() -> dict[str, Any]:
    from ..options import _CHOICES, Options

    ranges = {
        "time_limit": "options.time_limit",
        "lookahead_distance": "options.lookahead_distance",
        "lambda": "options.lambda",
        "deadline": "options.deadline",
    }
    sample = Options().to_dict(_StubWorld())
    props: dict[str, Any] = {}
    for key, value in sample.items():
        if key in _CHOICES:
            valid = list(_CHOICES[key]) + (["user"] if key == "route" else [])
            props[key] = {"enum": valid}
        elif key in ranges:
            num = _range(ranges[key])
            props[key] = _or_null(num) if key == "lookahead_distance" else num
        elif key == "seed":
            props[key] = _range("options.seed") | {"type": "integer"}
        elif isinstance(value, bool):
            props[key] = {"type": "boolean"}
        else:  # a new option: the schema must say what it is
            raise TypeError(f"option {key!r}: add it to the result schema")
    user_only = set(sample) - set(Options().to_dict(_StubWorld(), user_route=True))
    return {
        "type": "object",
        "description": "the planning fields of hybridplan.Options, lambda resolved; a "
        f"smoothed user route (route: user) leaves out {', '.join(sorted(user_only))}",
        "properties": props,
        "required": sorted(set(sample) - user_only),
        "additionalProperties": False,
    }


def _summary(props: dict[str, Any], what: str) -> dict[str, Any]:
    return {
        "type": "object",
        "description": f"summary of the {what}; its samples are in the companion result.npz",
        "properties": props,
        "required": sorted(props),
    }


def result_schema() -> dict[str, Any]:
    """The schema of ``result.json`` (``docs/results.md``)."""
    from ..result import FORMAT_VERSION, GEOMETRY, REQUIRED_KEYS, STATUSES

    floats = {"type": "array", "items": FLOAT}
    count = {"type": "integer", "minimum": 0}
    directions = {"type": "array", "items": {"enum": [1, -1]}}
    pwb = {
        "type": "object",
        "properties": {
            "type": {"const": "pwb"},
            "control_points": {
                "type": "array",
                "items": {"type": "array", "items": POINT, "minItems": 3, "maxItems": 3},
                "description": "(M, 3, 2) quadratic Bezier control points [m]",
            },
            "directions": directions,
        },
        "required": ["type", "control_points", "directions"],
        "additionalProperties": False,
    }
    pwl = {
        "type": "object",
        "properties": {
            "type": {"const": "pwl"},
            "points": POINTS | {"description": "(N, 2) vertices [m]"},
            "directions": directions,
        },
        "required": ["type", "points", "directions"],
        "additionalProperties": False,
    }
    metrics = {
        "type": "object",
        "description": "path, QP and drive metrics (docs/result-json.md); keys that do not "
        "apply are absent",
        "properties": {
            "path_length": FLOAT,
            "max_curvature": FLOAT,
            "kappa_limit": FLOAT,
            "min_clearance": FLOAT,
            "required_clearance": FLOAT,
            "n_variables": count,
            "n_constraints": count,
            "n_segments": count,
            "n_cells": count,
            "qp_solver": {"type": "string"},
            "reached_goal": {"type": "boolean"},
            "timed_out": {"type": "boolean"},
            "timings": {
                "type": "object",
                "description": "wall-clock time of each stage [s]",
                "additionalProperties": FLOAT,
            },
        },
    }
    attempt = {
        "type": "object",
        "properties": {
            "stage": {"type": "string"},
            "what": {"type": "string"},
            "outcome": {"type": "string"},
            "reason": {"type": "string"},
            "seconds": FLOAT,
        },
        "required": ["stage", "what", "outcome", "reason", "seconds"],
        "additionalProperties": False,
    }
    trajectory = _summary(
        {
            "duration": FLOAT,
            "samples": count,
            "sample_period": FLOAT,
            "peak_speed": FLOAT,
            "peak_accel": FLOAT,
            "peak_curvature": FLOAT,
            "limit_ratios": {"type": "object", "additionalProperties": FLOAT},
            "curvature_violations": {"type": "array", "items": POINT},
            "n_gridpoints": count,
            "cusp_times": floats,
            "seconds": FLOAT,
        },
        "timed trajectory (TOPPRA)",
    )
    tracking = _summary(
        {
            "execution_time": FLOAT,
            "samples": count,
            "reached_goal": {"type": "boolean"},
            "timed_out": {"type": "boolean"},
            "peak_speed": FLOAT,
            "peak_steering": FLOAT,
            "peak_steering_rate": FLOAT,
            "stop_times": floats,
            "reference_samples": count,
            "seconds": FLOAT,
        },
        "simulated drive (pure pursuit)",
    )
    props: dict[str, Any] = {
        "format_version": {"const": FORMAT_VERSION},
        "version": {"type": "string", "description": "hybridplan.__version__ of the writer"},
        "status": {"enum": list(STATUSES)},
        "message": {"type": "string"},
        "method": {"type": "string"},
        "world": {"type": "string"},
        "options": _options_schema(),
        "curve": {"oneOf": [pwb, pwl, {"type": "null"}]},
        "cell_indices": {"type": "array", "items": count},
        "geometry": {
            "type": "object",
            "description": "counts of the cell polygons, the route's points and the safe "
            "regions, whose coordinates are in the companion file DIR/result.npz",
            "properties": {k: count for k in GEOMETRY},
            "required": list(GEOMETRY),
            "additionalProperties": False,
        },
        "metrics": metrics,
        "attempts": {"type": "array", "items": attempt},
        "warnings": {"type": "array", "items": {"type": "string"}},
        "trajectory": trajectory,
        "tracking": tracking,
    }
    return {
        "$schema": DRAFT,
        "$id": f"urn:hybridplan:schema:result:{FORMAT_VERSION}",
        "title": "hybridplan result.json",
        "description": "What hybridplan solve writes to DIR/result.json and "
        "hybridplan.Result.to_dict() returns (docs/results.md). Floats have 12 significant "
        'digits; infinities are "inf" / "-inf", NaN is null.',
        "format_version": FORMAT_VERSION,
        "type": "object",
        "properties": props,
        "required": sorted(set(props) - {"trajectory", "tracking"} | set(REQUIRED_KEYS)),
        "additionalProperties": False,
        "$defs": {
            "float": {
                "description": 'a number; "inf" / "-inf" for infinities, null for NaN',
                "anyOf": [{"type": "number"}, {"enum": ["inf", "-inf", None]}],
            }
        },
    }


# --------------------------------------------------------------------------- exports


def path_schema() -> dict[str, Any]:
    """The schema of the ``nav_msgs/Path`` export (``--export FILE.json`` or ``.yaml``)."""
    stamp = {
        "type": "object",
        "properties": {
            "sec": {"type": "integer"},
            "nanosec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "required": ["sec", "nanosec"],
        "additionalProperties": False,
    }
    header = {
        "type": "object",
        "properties": {"frame_id": {"type": "string"}, "stamp": stamp},
        "required": ["frame_id", "stamp"],
        "additionalProperties": False,
    }

    def xyz(keys: str) -> dict[str, Any]:
        return {
            "type": "object",
            "properties": {k: {"type": "number"} for k in keys},
            "required": list(keys),
            "additionalProperties": False,
        }

    pose = {
        "type": "object",
        "description": "geometry_msgs/PoseStamped: a trajectory sample, stamped with its time",
        "properties": {
            "header": header,
            "pose": {
                "type": "object",
                "properties": {"position": xyz("xyz"), "orientation": xyz("xyzw")},
                "required": ["position", "orientation"],
                "additionalProperties": False,
            },
        },
        "required": ["header", "pose"],
        "additionalProperties": False,
    }
    return {
        "$schema": DRAFT,
        "$id": "urn:hybridplan:schema:path:1",
        "title": "hybridplan nav_msgs/Path export",
        "description": "The timed trajectory as a nav_msgs/Path message (solve --export "
        "FILE.json or FILE.yaml): positions [m], orientations as unit quaternions about z "
        "(REP-103), stamps [s, ns] from the trajectory's start.",
        "format_version": 1,
        "type": "object",
        "properties": {"header": header, "poses": {"type": "array", "items": pose}},
        "required": ["header", "poses"],
        "additionalProperties": False,
    }


def build(name: str) -> dict[str, Any]:
    """The schema ``name`` (one of :data:`NAMES`) as built from the code."""
    makers = {"world": world_schema, "result": result_schema, "path": path_schema}
    if name not in makers:
        raise KeyError(f"no schema {name!r}; valid: {', '.join(NAMES)}")
    return makers[name]()


def dumps(schema: dict[str, Any]) -> str:
    """The text of a schema file: indented, keys in the order built, a final newline."""
    return json.dumps(schema, indent=2) + "\n"


def write_all(folder: Path = HERE) -> list[Path]:
    """Write every schema of :data:`NAMES` to ``folder/<name>.schema.json``."""
    out = []
    for name in NAMES:
        path = folder / f"{name}.schema.json"
        path.write_text(dumps(build(name)))
        out.append(path)
    return out
