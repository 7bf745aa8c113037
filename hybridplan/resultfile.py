"""``result.json`` and its companion file: writing them and reading them back.

``result.json`` is :meth:`hybridplan.Result.to_dict`: everything about a plan but the dense
samples of the timed trajectory and of the drive and the coordinates of the cells, the route
and the safe regions, which it summarises. Those go to the companion file next to it, same
name with the suffix ``.npz`` (``out/result.json`` -> ``out/result.npz``): a NumPy ``.npz``
archive (:func:`numpy.load` reads it, no pickle) of float64 arrays named
``trajectory_<field>`` (:data:`hybridplan.timing.trajectory.ARRAYS`), ``tracking_<field>``
(:data:`hybridplan.tracking.pure_pursuit.ARRAYS`), ``route`` ``(N, 2)``, and ``cells_xy`` /
``regions_xy`` ``(K, 2)`` (the polygons' vertices one after the other) with
``cells_offsets`` / ``regions_offsets`` (int64, where each polygon starts, and the total
count last), plus ``format_version`` and ``summaries``, the JSON text of the summaries as
written in ``result.json`` (less their wall-clock ``seconds``), which ties the pair
together. The archive is byte-identical between runs that give the same arrays (fixed entry
dates, no compression). A result without trajectory, cells, route and regions has no
companion file; writing one removes a stale one.

The layout is described in ``docs/results.md``.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .files import write_atomic
from .result import FORMAT_VERSION, TIMING_KEYS, Result, ResultError, _jsonable, _unjson

__all__ = ["write_result", "read_result", "read_arrays", "companion_path", "dumps", "ResultError"]

#: Prefixes of the arrays in the companion file, one per summarised object.
PARTS = ("trajectory", "tracking")
#: The summaries that tie a companion file to its ``result.json``.
TIED = (*PARTS, "geometry")
#: Date of every entry of the companion archive (a fixed one keeps the bytes stable).
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def companion_path(path: str | Path) -> Path:
    """The companion file of the result file ``path``: the same name with suffix ``.npz``.

    Parameters
    ----------
    path : str or pathlib.Path
        A ``result.json`` path.

    Returns
    -------
    pathlib.Path
    """
    return Path(path).with_suffix(".npz")


#: How :func:`hybridplan.result._jsonable` writes the floats that JSON has no number for.
_SPECIAL = {"inf": '"inf"', "-inf": '"-inf"', "nan": "null"}
_G12 = "{:.12g}".format


def _floats(values: list[float]) -> list[str]:
    """JSON texts of ``values`` rounded to 12 significant digits, as
    :func:`hybridplan.result._jsonable` rounds them (``2.0`` stays a float: ``2.0``)."""
    return [t if "." in t or "e" in t else _SPECIAL.get(t, t + ".0") for t in map(_G12, values)]


def _nest(texts: list[str], shape: tuple[int, ...]) -> str:
    if len(shape) == 1:
        return "[" + ",".join(texts) + "]"
    if not shape[0]:
        return "[]"
    step = len(texts) // shape[0]
    rows = (_nest(texts[i : i + step], shape[1:]) for i in range(0, len(texts), step))
    return "[" + ",".join(rows) + "]"


def _compact(x: Any) -> str:
    """``x`` on one line: number arrays and lists without spaces."""
    if isinstance(x, (list, tuple)) and x and not isinstance(x[0], (dict, str)):
        try:
            a = np.asarray(x)
        except ValueError:  # ragged (cell polygons of different sizes)
            a = None
        if a is not None and a.dtype.kind in "fiub":
            x = a
    if isinstance(x, np.ndarray):
        if x.dtype.kind == "f":
            return _nest(_floats(x.ravel().tolist()), x.shape) if x.size else _compact(x.tolist())
        return json.dumps(x.tolist(), separators=(",", ":"))
    if isinstance(x, (list, tuple)):
        return "[" + ",".join(map(_compact, x)) + "]"
    if isinstance(x, (float, np.floating)):
        return _floats([float(x)])[0]
    return json.dumps(_jsonable(x), separators=(",", ":"), allow_nan=False)


def _dump(x: Any, level: int) -> str:
    """Objects one key a line, indented by one space a level; lists of objects one item a
    line; every other list on one line without spaces."""
    pad = " " * (level + 1)
    if isinstance(x, dict) and x:
        items = (f"{pad}{json.dumps(str(k))}: {_dump(v, level + 1)}" for k, v in x.items())
        return "{\n" + ",\n".join(items) + "\n" + " " * level + "}"
    if isinstance(x, list) and x and all(isinstance(v, dict) for v in x):
        one = (json.dumps(_jsonable(v), separators=(", ", ": "), allow_nan=False) for v in x)
        return "[\n" + ",\n".join(pad + v for v in one) + "\n" + " " * level + "]"
    return _compact(x)


def dumps(d: dict) -> str:
    """The text of ``result.json`` for its content ``d`` (:meth:`hybridplan.Result.to_dict`,
    or :meth:`~hybridplan.Result.content`, the same text faster): keys one a line, number
    lists on one line each, floats with 12 significant digits; ends with a newline.

    Parameters
    ----------
    d : dict
        The content.

    Returns
    -------
    str
        ``json.loads`` of it equals ``_jsonable(d)`` (``Result.to_dict()``).
    """
    return _dump(d, 0) + "\n"


def _summaries_text(d: dict) -> str:
    """The summaries of ``result.json`` content ``d`` without their wall-clock times, as
    JSON: what ties a companion file to its ``result.json``."""
    parts = {k: {n: v for n, v in d[k].items() if n not in TIMING_KEYS} for k in TIED if k in d}
    return json.dumps(parts, sort_keys=True, allow_nan=False)


def _polygons(name: str, polygons: list) -> dict[str, np.ndarray]:
    """``<name>_xy`` (the vertices one after the other) and ``<name>_offsets``."""
    xy = [np.asarray(p, dtype=float).reshape(-1, 2) for p in polygons]
    offsets = np.cumsum([0] + [len(p) for p in xy]).astype(np.int64)
    return {f"{name}_xy": np.vstack(xy) if xy else np.zeros((0, 2)), f"{name}_offsets": offsets}


def _unpolygons(arrays: dict, name: str, p: Path) -> list[np.ndarray]:
    xy, off = arrays.get(f"{name}_xy"), arrays.get(f"{name}_offsets")
    if xy is None or off is None:
        raise ResultError(f"{p}: missing array(s) {name}_xy / {name}_offsets")
    if xy.ndim != 2 or xy.shape[1] != 2 or off.ndim != 1 or int(off[-1]) != len(xy):
        raise ResultError(f"{p}: {name}_xy / {name}_offsets do not describe polygons")
    return [xy[a:b] for a, b in zip(off[:-1].tolist(), off[1:].tolist(), strict=True)]


def _geometry_arrays(result: Result) -> dict[str, np.ndarray]:
    """The companion's arrays of the cells, the route and the regions (none when all three
    are empty)."""
    if not any(result.geometry_counts().values()) or "geometry" in result.summaries:
        return {}
    route = np.zeros((0, 2)) if result.route is None else np.asarray(result.route, dtype=float)
    return {
        **_polygons("cells", result.cell_polygons),
        "route": route.reshape(-1, 2),
        **_polygons("regions", result.regions),
    }


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An uncompressed ``.npz`` archive of ``arrays`` with fixed entry dates."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for name, a in arrays.items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, np.asarray(a), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.external_attr = 0o644 << 16
            z.writestr(info, entry.getvalue())
    return buf.getvalue()


def write_result(
    result: Result, path: str | Path, content: dict | None = None
) -> tuple[Path, Path | None]:
    """Write ``result.json`` (at ``path``) and, when the result has a trajectory, a drive,
    cells, a route or safe regions, its companion file (:func:`companion_path`); each
    through a temporary file and a rename.

    Parameters
    ----------
    result : Result
    path : str or pathlib.Path
        Where ``result.json`` goes; its folder is created if needed.
    content : dict, optional
        ``result.content()`` (or ``result.to_dict()``) when the caller has it already.

    Returns
    -------
    tuple of pathlib.Path
        The result file and the companion file (None when there is none; a stale one at
        that place is removed).

    Raises
    ------
    OSError
        When a file cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> import hybridplan as hp
    >>> res = hp.solve(hp.load_world("worlds/sparse.yaml"), route="graph", track=False)
    >>> json_file, npz_file = hp.write_result(res, f"{tempfile.mkdtemp()}/result.json")
    >>> json_file.name, npz_file.name  # no trajectory, no drive; the cells and the route
    ('result.json', 'result.npz')
    """
    path = Path(path)
    raw = result.content() if content is None else content
    d = {k: _jsonable(raw[k]) for k in TIED if k in raw}  # the summaries, as in the file
    companion = companion_path(path)
    arrays: dict[str, np.ndarray] = _geometry_arrays(result)
    for part in PARTS:
        obj = getattr(result, part)
        if obj is not None:
            arrays.update({f"{part}_{k}": np.asarray(v) for k, v in obj.arrays().items()})
    if result.trajectory is not None:
        arrays["trajectory_duration"] = np.array(float(result.trajectory.duration))
    if arrays:
        arrays["format_version"] = np.array(FORMAT_VERSION)
        arrays["summaries"] = np.array(_summaries_text(d))
        write_atomic(companion, _npz_bytes(arrays))
    elif companion.exists():
        companion.unlink()
    write_atomic(path, dumps(raw))
    return path, (companion if arrays else None)


def read_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a companion file (or of the companion of a ``result.json`` path).

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.npz`` file, or the ``result.json`` it belongs to.

    Returns
    -------
    dict of str to numpy.ndarray
        ``trajectory_t`` [s], ``trajectory_x`` [m], ..., ``tracking_reference`` ``(K, 2)``
        [m], ``route``, ``cells_xy``, ``cells_offsets``, ``regions_xy``, ``regions_offsets``
        (see ``docs/results.md``), ``format_version`` and ``summaries``.

    Raises
    ------
    ResultError
        When the file is missing or not a companion file of this format.
    """
    p = Path(path)
    if p.suffix.lower() != ".npz":
        p = companion_path(p)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError as e:
        raise ResultError(f"{p}: no such companion file") from e
    except (OSError, ValueError, zipfile.BadZipFile) as e:
        raise ResultError(f"{p}: not a result companion file (.npz): {e}") from e
    got = arrays.get("format_version")
    if got is None or got.shape != () or int(got) != FORMAT_VERSION:
        shown = "none" if got is None else got.tolist()
        raise ResultError(f"{p}: format_version {shown!r}; valid: {FORMAT_VERSION}")
    return arrays


def _part(arrays: dict, part: str, fields: tuple[str, ...], p: Path) -> dict[str, np.ndarray]:
    names = [f"{part}_{k}" for k in fields]
    missing = [n for n in names if n not in arrays]
    if missing:
        raise ResultError(f"{p}: missing array(s) {', '.join(missing)}")
    return {k: arrays[n] for k, n in zip(fields, names, strict=True)}


def _trajectory(s: dict, a: dict[str, np.ndarray], duration: np.ndarray):
    from .timing.trajectory import Trajectory

    return Trajectory(
        **a,
        duration=float(duration),
        curvature_violations=[(float(v[0]), float(v[1])) for v in s["curvature_violations"]],
        limit_ratios=dict(s["limit_ratios"]),
        solve_time=float(s.get("seconds", 0.0)),
        n_gridpoints=int(s["n_gridpoints"]),
        cusp_times=tuple(float(t) for t in s["cusp_times"]),
    )


def _tracking(s: dict, a: dict[str, np.ndarray]):
    from .tracking.pure_pursuit import Tracking

    return Tracking(
        **a,
        reached_goal=bool(s["reached_goal"]),
        timed_out=bool(s["timed_out"]),
        wall_time=float(s.get("seconds", 0.0)),
        stop_times=tuple(float(t) for t in s["stop_times"]),
    )


def read_result(path: str | Path, arrays: bool = True) -> Result:
    """Read ``result.json`` back and, if present (and ``arrays``), its companion file.

    With the companion file the result's ``trajectory`` and ``tracking`` are the
    :class:`~hybridplan.timing.Trajectory` and
    :class:`~hybridplan.tracking.pure_pursuit.Tracking` that were written (the same arrays),
    and its ``cell_polygons``, ``route`` and ``regions`` those of the plan (float64, not
    rounded); without it they are None or empty and their summaries are in
    ``Result.summaries``. Either way
    ``read_result(path).to_dict()`` equals the file's content, and ``curve`` is a
    :class:`~hybridplan.curves.BezierCurve` / :class:`~hybridplan.curves.Polyline`, so
    ``to_ompl`` and the exporters work on it.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``result.json`` file.
    arrays : bool
        Read the companion file when it exists (default); False reads ``result.json`` only.

    Returns
    -------
    Result

    Raises
    ------
    ResultError
        When a file is missing, is not valid JSON or not a result of this format, or the
        companion file does not belong to this ``result.json`` (the message names the file).

    Examples
    --------
    >>> import tempfile
    >>> import hybridplan as hp
    >>> res = hp.solve(hp.load_world("worlds/sparse.yaml"), route="graph")
    >>> folder = tempfile.mkdtemp()
    >>> json_file, npz_file = hp.write_result(res, f"{folder}/result.json")
    >>> back = hp.read_result(json_file)
    >>> back.status, back.to_dict() == res.to_dict(), len(back.trajectory.t) > 0
    ('ok', True, True)
    """
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except FileNotFoundError as e:
        raise ResultError(f"{p}: no such result file") from e
    except (OSError, UnicodeDecodeError) as e:
        raise ResultError(f"{p}: cannot read: {e}") from e
    except json.JSONDecodeError as e:
        raise ResultError(f"{p}: not JSON: {e.msg} at line {e.lineno}, column {e.colno}") from e
    try:
        Result.from_dict(d)  # the content is checked before the companion file is read
    except ResultError as e:
        raise ResultError(f"{p}: {e}") from None
    companion = companion_path(p)
    if not (arrays and companion.exists()):
        return Result.from_dict(d)
    a = read_arrays(companion)
    if str(a.get("summaries", "")) != _summaries_text(d):
        raise ResultError(
            f"{companion} does not belong to {p} (their trajectory / tracking / geometry "
            "summaries differ: one of them was overwritten by another run)"
        )
    from .timing.trajectory import ARRAYS as TRAJECTORY
    from .tracking.pure_pursuit import ARRAYS as TRACKING

    objects = {}
    try:
        if "trajectory" in d:
            part = _part(a, "trajectory", (*TRAJECTORY, "duration"), companion)
            duration = part.pop("duration")
            objects["trajectory"] = _trajectory(_unjson(d["trajectory"]), part, duration)
        if "tracking" in d:
            part = _part(a, "tracking", TRACKING, companion)
            objects["tracking"] = _tracking(_unjson(d["tracking"]), part)
    except (KeyError, TypeError, ValueError) as e:
        raise ResultError(f"{p}: a trajectory / tracking summary is incomplete: {e!r}") from e
    if "route" in a:
        route = a["route"] if len(a["route"]) else None
        cells, regions = _unpolygons(a, "cells", companion), _unpolygons(a, "regions", companion)
        objects["geometry"] = (cells, route, regions)
    return Result.from_dict(d, **objects)
