"""JSON Schemas of hybridplan's files: the world file, ``result.json`` and the
``nav_msgs/Path`` export, shipped with the package (``hybridplan/schemas/*.schema.json``).

Any JSON Schema (2020-12) validator reads them; :func:`problems` validates with
``jsonschema`` (``pip install jsonschema``) and names each bad key as the world loader does
(``robot.wheelbase``, ``obstacles[2][0][1]``). The schemas are built from the code
(:mod:`hybridplan.schemas.build`); each carries the ``format_version`` of the files it
describes.

Examples
--------
>>> from hybridplan.schemas import problems
>>> problems({"start": [0, 0], "goal": [1, 1], "bounds": [0, 0, 2, 2], "safety_margn": 0.1})
["unknown key 'safety_margn'"]
>>> problems({"start": [0, 0], "goal": [1, 1], "bounds": [0, 0, 2, 2]})
[]
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from .build import NAMES

__all__ = ["NAMES", "schema", "problems", "key_name"]


@cache
def _text(name: str) -> str:
    if name not in NAMES:
        raise KeyError(f"no schema {name!r}; valid: {', '.join(NAMES)}")
    return resources.files(__name__).joinpath(f"{name}.schema.json").read_text()


def schema(name: str) -> dict[str, Any]:
    """The bundled schema ``name``.

    Parameters
    ----------
    name : {"world", "result", "path"}
        The world file, ``result.json``, or the ``nav_msgs/Path`` export.

    Returns
    -------
    dict
        The schema (a fresh copy).

    Raises
    ------
    KeyError
        For another name (the message lists the valid ones).

    Examples
    --------
    >>> from hybridplan.schemas import schema
    >>> schema("result")["properties"]["format_version"]
    {'const': 3}
    """
    return json.loads(_text(name))


def key_name(path) -> str:
    """A key path as the world loader names it: ``["robot", "wheelbase"]`` ->
    ``robot.wheelbase``, ``["obstacles", 0, 1]`` -> ``obstacles[0][1]``.

    Parameters
    ----------
    path : iterable of str or int
        Keys and list indices from the top of the file.

    Returns
    -------
    str
        The dotted name ("" for the top level).

    Examples
    --------
    >>> key_name(["obstacles", 2, 0, 1])
    'obstacles[2][0][1]'
    """
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _message(error) -> str:
    """One line for a ``jsonschema`` error, naming its key as the loader does."""
    while error.context:  # anyOf / oneOf: the branch that got furthest into the value,
        # one of the value's own type before one that wants another type
        error = max(error.context, key=lambda e: (len(e.absolute_path), e.validator != "type"))
    where = list(error.absolute_path)
    inst, kind = error.instance, error.validator
    if kind == "additionalProperties" and isinstance(inst, dict):
        known = set(error.schema.get("properties", {}))
        bad = [key_name([*where, k]) for k in inst if k not in known]
        return f"unknown key{'s' if len(bad) > 1 else ''} " + ", ".join(f"'{b}'" for b in bad)
    if kind == "required" and isinstance(inst, dict):
        missing = [k for k in error.validator_value if k not in inst]
        return ", ".join(f"key '{key_name([*where, k])}' is missing" for k in missing)
    if kind == "dependentRequired" and isinstance(inst, dict):
        key = next(k for k, need in error.validator_value.items() if k in inst)
        return f"key '{key_name([*where, key])}': only a world with {error.validator_value[key]}"
    named = error.schema.get("x-key") if isinstance(error.schema, dict) else None
    if named:
        return f"key '{key_name([*where, named])}': {error.message}"
    return f"key '{key_name(where)}': {error.message}"


def problems(instance: Any, name: str = "world") -> list[str]:
    """What is wrong with ``instance`` by the bundled schema ``name``, one line per problem.

    Parameters
    ----------
    instance : object
        A parsed file (``yaml.safe_load`` / ``json.load`` output).
    name : {"world", "result", "path"}
        The schema to validate against.

    Returns
    -------
    list of str
        Each names the key as :func:`hybridplan.load_world` names it (``key 'robot.radius':
        ...``, ``unknown key 'robot.wheel_base'``); empty when ``instance`` is valid.

    Raises
    ------
    ImportError
        When ``jsonschema`` is not installed.

    Examples
    --------
    >>> problems({"start": [0, 0], "goal": [1, 1], "bounds": [0, 0, 2, 2],
    ...           "safety_margin": -0.1})
    ["key 'safety_margin': -0.1 is less than the minimum of 0.0"]
    """
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema(name))
    errors = sorted(validator.iter_errors(instance), key=lambda e: list(map(str, e.path)))
    return [_message(e) for e in errors]
