"""Evaluation suites: a YAML file of worlds x methods x parameters, expanded into cases.

A suite file (paths relative to the suite file)::

    name: random200                       # optional
    worlds:
      - file: ../../worlds/sparse.yaml     # a world file
      - generator: random                  # or generated worlds, one per seed:
        seeds: 0..49                       #   an inclusive range "first..last" or a list [3, 7]
        n_obstacles: 12                    #   keywords of hybridplan.world.generators.random_world
    methods: [pwb, pwl]                    # pwb, pwl, pwb-nl, pwl-nl
    grid:                                  # each key a value or a list (the Cartesian product)
      route: graph                         # route, planner, space, time_limit, seed, kind,
      margin: [0.1, 0.2]                   # lambda, margin, curvature_limit, track,
      nl_solver: [ipopt, slsqp]            # nl_solver (of pwb-nl / pwl-nl)
      track: true

``grid`` may also be a list of such mappings (their expansions are joined). ``margin``
overrides the world's ``safety_margin`` after loading or generating it (same obstacles, start
and goal); ``lambda`` overrides the world's lambda. Generators: ``random``
(:func:`~hybridplan.world.generators.random_world`) and ``field``
(:func:`~hybridplan.world.generators.field_world`).

:func:`load_suite` validates the file (a :class:`SuiteError` names the file, the key and the
bad value) and returns one :class:`Case` per world x method x parameter set. A case's
``case_id`` is a hash of its content (world content or generator arguments, method,
parameters), so that a rerun of the same suite recognises the cases already done. The cases
are run by :mod:`hybridplan.sweeps.sweep`.
"""

from __future__ import annotations

import hashlib
import inspect
import itertools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from ..errors import HybridPlanError
from ..world.yamlsafe import load_strict

if TYPE_CHECKING:
    from ..world.model import World

__all__ = ["Case", "SuiteError", "load_suite", "build_world", "suite_title"]

#: Suite files larger than this [bytes] are refused; suites expanding to more cases too.
MAX_SUITE_BYTES = 1_000_000
MAX_CASES = 100_000
#: Parameters a grid may set: the options of :func:`hybridplan.solve` (``lambda`` is its
#: ``lam``) and ``margin``, the world's ``safety_margin``. Unset ones take solve's defaults.
PARAMS = (
    "route",
    "planner",
    "space",
    "time_limit",
    "seed",
    "kind",
    "lambda",
    "margin",
    "curvature_limit",
    "track",
    "nl_solver",
)


def _defaults() -> dict[str, Any]:
    """The defaults of the grid parameters: those of :class:`hybridplan.Options`."""
    from ..options import Options

    o = Options()
    return {k: None if k == "margin" else getattr(o, "lam" if k == "lambda" else k) for k in PARAMS}


def _hashed(method: str, params: dict[str, Any]) -> dict[str, Any]:
    """The parameters that identify a case of ``method``: ``nl_solver`` only for the
    nonlinear methods, and only when it is not the default (the ids of suites written
    before the option stay the same)."""
    if method.endswith("-nl") and params.get("nl_solver") != _defaults()["nl_solver"]:
        return params
    return {k: v for k, v in params.items() if k != "nl_solver"}


class SuiteError(HybridPlanError, ValueError):
    """The suite file or the sweep's options are invalid (the message names file, key, value)."""


@dataclass(frozen=True)
class Case:
    """One run of the pipeline: a world (content or generator call), a method, its options."""

    case_id: str
    world: str  # world name
    world_source: str  # the suite's ``file`` entry, or the generator's name
    method: str
    params: dict[str, Any]  # every key of PARAMS, resolved
    world_data: dict[str, Any] | None = field(default=None, repr=False)  # a file's content
    generator: str | None = None
    generator_args: dict[str, Any] = field(default_factory=dict)
    world_seed: int | None = None


# ----------------------------------------------------------------------------- suite loading


def _fail(src: str, key: str, problem: str, value: Any = ...) -> SuiteError:
    got = "" if value is ... else f" (got {value!r})"[:200]
    return SuiteError(f"{src}: key '{key}': {problem}{got}")


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _seeds(src: str, key: str, v: Any) -> list[int]:
    if isinstance(v, str) and ".." in v:
        a, _, b = v.partition("..")
        try:
            lo, hi = int(a), int(b)
        except ValueError:
            lo, hi = 1, 0
        if 0 <= lo <= hi < lo + MAX_CASES:
            return list(range(lo, hi + 1))
    elif isinstance(v, list) and v and all(type(s) is int and s >= 0 for s in v):
        return list(dict.fromkeys(v))
    elif type(v) is int and v >= 0:
        return [v]
    raise _fail(
        src,
        key,
        "expected an integer >= 0, a list of them or an inclusive range "
        f"'first..last' such as '0..49' (at most {MAX_CASES} seeds)",
        v,
    )


def _param(src: str, key: str, name: str, v: Any) -> Any:
    """Validate one grid value with :class:`hybridplan.Options` (``margin``: a number >= 0 or
    null); returns it normalised (names in lower case, floats as float)."""
    from ..options import Options, OptionsError

    if name == "margin":
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise _fail(src, key, "expected a finite number >= 0", v)
        return float(v)
    attr = "lam" if name == "lambda" else name
    try:
        return getattr(Options(**{attr: v}), attr)
    except OptionsError as e:
        raise _fail(src, key, str(e)) from None


def _grid(src: str, key: str, g: Any) -> list[dict[str, Any]]:
    """Expand one grid mapping into a list of resolved parameter dicts."""
    if g is None:
        g = {}
    if not isinstance(g, dict):
        raise _fail(src, key, "expected a mapping of parameter: value or [values]", g)
    axes = []
    for name, vals in g.items():
        if name not in PARAMS:
            raise _fail(src, f"{key}.{name}", f"unknown parameter; valid: {', '.join(PARAMS)}")
        if name == "seed" and isinstance(vals, str):
            vals = _seeds(src, f"{key}.{name}", vals)
        vals = vals if isinstance(vals, list) else [vals]
        if not vals:
            raise _fail(src, f"{key}.{name}", "empty list of values", vals)
        axes.append([(name, _param(src, f"{key}.{name}", name, v)) for v in vals])
    defaults = _defaults()
    return [{**defaults, **dict(combo)} for combo in itertools.product(*axes)]


def _generator(name: str) -> Callable[..., dict]:
    from ..world import generators as worldgen

    return {"random": worldgen.random_world, "field": worldgen.field_world}[name]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _arg_ok(name: str, v: Any, default: Any) -> bool:
    """Whether ``v`` has the type of a generator keyword whose default is ``default`` (the
    generator checks the value)."""
    if name == "name":
        return isinstance(v, str)
    if isinstance(default, bool):
        return isinstance(v, bool)
    if isinstance(default, int):
        return type(v) is int
    if isinstance(default, tuple):
        return isinstance(v, list) and all(_is_number(x) for x in v)
    return (v is None and default is None) or _is_number(v)


def _world_entries(src: str, base: Path, worlds: Any) -> list[dict[str, Any]]:
    """Validate ``worlds``; one entry per concrete world (a file, or a generator and a seed)."""
    from ..world.model import load_world

    if not isinstance(worlds, list) or not worlds:
        raise _fail(
            src,
            "worlds",
            "expected a non-empty list of {file: ...} or {generator: ..., seeds: ...}",
            worlds,
        )
    out = []
    for i, w in enumerate(worlds):
        key = f"worlds[{i}]"
        if isinstance(w, str):
            w = {"file": w}
        if not isinstance(w, dict) or ("file" in w) == ("generator" in w):
            raise _fail(src, key, "expected a mapping with either 'file' or 'generator'", w)
        if "file" in w:
            extra = set(w) - {"file"}
            if extra:
                raise _fail(
                    src, f"{key}.{sorted(extra)[0]}", "unknown key; a file entry has only 'file'"
                )
            if not isinstance(w["file"], str) or not w["file"]:
                raise _fail(src, f"{key}.file", "expected a path", w["file"])
            path = (base / w["file"]).resolve()
            try:
                world = load_world(path)
            except HybridPlanError as e:
                raise SuiteError(f"{src}: key '{key}.file': {e}") from e
            data = yaml.safe_load(path.read_text())  # load_world refused aliases and dupes
            if isinstance(data.get("map"), str):  # a map world: its map relative to its file
                data["map"] = str((path.parent / data["map"]).resolve())
            out.append(
                {
                    "world": world.name,
                    "source": w["file"],
                    "data": data,
                    "key": {"file": _digest(data)},
                }
            )
            continue
        gen = w["generator"]
        if gen not in ("random", "field"):
            raise _fail(src, f"{key}.generator", "valid: random, field", gen)
        if "seeds" not in w:
            raise _fail(
                src,
                f"{key}.seeds",
                "missing: the seeds of the generated worlds, e.g. '0..49' or [0, 1, 2]",
            )
        seeds = _seeds(src, f"{key}.seeds", w["seeds"])
        sig = inspect.signature(_generator(gen))
        valid = ["name"] + [p for p in sig.parameters if p not in ("seed", "name")]
        for p_name, p in sig.parameters.items():
            if p.default is inspect.Parameter.empty and p_name != "seed" and p_name not in w:
                raise _fail(src, f"{key}.{p_name}", f"missing: the {gen} generator needs it")
        args = {}
        for k, v in w.items():
            if k in ("generator", "seeds"):
                continue
            if k not in valid:
                raise _fail(
                    src,
                    f"{key}.{k}",
                    f"unknown key of the {gen} generator; valid: seeds, {', '.join(valid)}",
                )
            default = sig.parameters[k].default if k in sig.parameters else None
            if not _arg_ok(k, v, default):
                want = type(default).__name__ if default is not None else "number"
                raise _fail(src, f"{key}.{k}", f"expected {want} (default {default!r})", v)
            args[k] = tuple(v) if isinstance(v, list) else v
        prefix = args.pop("name", gen)
        for s in seeds:
            out.append(
                {
                    "world": f"{prefix}-{s}",
                    "source": gen,
                    "generator": gen,
                    "args": args,
                    "seed": s,
                    "key": {"generator": gen, "args": args, "name": prefix, "seed": s},
                }
            )
    return out


def suite_title(path: str | Path) -> str:
    """The suite's ``name`` (for figures and summaries); the file's stem when it has none or
    the file cannot be read."""
    try:
        d = load_strict(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, yaml.YAMLError):
        d = None
    name = d.get("name") if isinstance(d, dict) else None
    return name if isinstance(name, str) and name.strip() else Path(path).stem


def load_suite(path: str | Path) -> list[Case]:
    """Read and validate a suite file; returns its cases (duplicates removed, suite order).

    Parameters
    ----------
    path : path
        Suite file (YAML, see the module docstring; at most ``MAX_SUITE_BYTES`` bytes).
        World files named in it are relative to its folder.

    Returns
    -------
    list of Case
        One case per world x method x parameter set, in suite order, at most ``MAX_CASES``;
        cases with the same ``case_id`` appear once.

    Raises
    ------
    SuiteError
        When the file is unreadable, malformed or invalid (the message names file, key, value).
    """
    from ..pipeline import METHODS

    p = Path(path)
    src = str(path)
    try:
        if p.stat().st_size > MAX_SUITE_BYTES:
            raise SuiteError(f"{src}: larger than the limit of {MAX_SUITE_BYTES} bytes")
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SuiteError(f"{src}: cannot read the suite file ({e})") from e
    try:
        d = load_strict(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise SuiteError(
            f"{src}: malformed YAML{where}: {getattr(e, 'problem', None) or e}"
        ) from None
    if not isinstance(d, dict):
        raise SuiteError(
            f"{src}: expected a mapping with keys worlds, methods, grid (got {type(d).__name__})"
        )
    allowed = {"name", "description", "worlds", "methods", "grid"}
    for k in d:
        if k not in allowed:
            raise _fail(src, str(k), f"unknown key; valid: {', '.join(sorted(allowed))}")
    worlds = _world_entries(src, p.resolve().parent, d.get("worlds"))
    methods = d.get("methods", ["pwb"])
    methods = [methods] if isinstance(methods, str) else methods
    if not isinstance(methods, list) or not methods:
        raise _fail(src, "methods", f"expected a non-empty list of: {', '.join(METHODS)}", methods)
    for i, m in enumerate(methods):
        if m not in METHODS:
            raise _fail(src, f"methods[{i}]", f"valid: {', '.join(METHODS)}", m)
    grids = d.get("grid")
    grids = grids if isinstance(grids, list) else [grids]
    params = [
        q
        for i, g in enumerate(grids)
        for q in _grid(src, "grid" if len(grids) == 1 else f"grid[{i}]", g)
    ]
    n = len(worlds) * len(methods) * len(params)
    if n > MAX_CASES:
        raise SuiteError(f"{src}: the suite expands to {n} cases, more than {MAX_CASES}")
    cases: dict[str, Case] = {}
    for w, m, q in itertools.product(worlds, dict.fromkeys(methods), params):
        cid = _digest({"world": w["key"], "method": m, "params": _hashed(m, q)})[:16]
        cases.setdefault(
            cid,
            Case(
                cid,
                w["world"],
                w["source"],
                m,
                q,
                w.get("data"),
                w.get("generator"),
                w.get("args", {}),
                w.get("seed"),
            ),
        )
    return list(cases.values())


# ----------------------------------------------------------------------------- a case's world


def build_world(case: Case) -> World:
    """The world of ``case``: its file's content, or its generator called with its seed.

    Parameters
    ----------
    case : Case
        A case from :func:`load_suite`.

    Returns
    -------
    World
        The world, with ``safety_margin`` overridden by the case's ``margin`` parameter when
        that is set.

    Raises
    ------
    WorldError
        When the generator cannot draw the world, or the data is not a valid world.
    """
    from ..world.model import world_from_dict

    if case.world_data is not None:
        data = dict(case.world_data)
    else:
        data = _generator(case.generator)(seed=case.world_seed, **case.generator_args)
        data["name"] = case.world
    if case.params.get("margin") is not None:
        data["safety_margin"] = case.params["margin"]
    return world_from_dict(data, source=case.world_source)
