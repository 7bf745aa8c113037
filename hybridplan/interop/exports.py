"""Exports of a result's timed trajectory.

* ``.csv``: one row per trajectory sample, a header line ``t,x,y,yaw,v,kappa,direction``,
  SI units (s, m, rad, m/s, 1/m); ``direction`` is +1 forward, -1 reverse: the sign of ``v``
  where ``|v| > 0``, else the previous sample's (+1 at the start).
* ``.yaml`` / ``.json``: a ``nav_msgs/Path`` message: ``header.frame_id: map`` and one
  ``geometry_msgs/PoseStamped`` per sample, ``pose.position`` (x, y, z = 0) and
  ``pose.orientation`` as a unit quaternion about z (REP-103: x forward, z up, yaw
  counter-clockwise from the x axis), ``header.stamp`` of each pose the sample's time.

Floats are written with 17 significant digits, so that a file read back
(:func:`read_export`) gives the same numbers.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import HybridPlanError
from ..files import write_atomic

__all__ = ["EXPORT_FORMATS", "trajectory_table", "write_export", "read_export"]

EXPORT_FORMATS = (".csv", ".yaml", ".yml", ".json")
COLUMNS = ("t", "x", "y", "yaw", "v", "kappa", "direction")


def _directions(v: np.ndarray) -> np.ndarray:
    """+1 / -1 per sample: the sign of ``v`` where ``|v| > 0``, else the previous one."""
    s = np.sign(np.asarray(v, dtype=float))
    idx = np.where(s != 0, np.arange(len(s)), -1)
    idx = np.maximum.accumulate(idx) if len(idx) else idx
    out = np.where(idx >= 0, s[np.maximum(idx, 0)], 1.0)
    return out.astype(int)


def trajectory_table(result) -> dict[str, np.ndarray]:
    """The columns :data:`COLUMNS` of ``result.trajectory`` as arrays.

    Raises
    ------
    HybridPlanError
        When the result has no trajectory (not ``ok``, solved without tracking, or read
        without its companion file).
    """
    tr = getattr(result, "trajectory", None)
    if tr is None and "trajectory" in getattr(result, "summaries", {}):
        raise HybridPlanError(
            "the result holds only the summary of its trajectory: it was read without its "
            "companion file (.npz next to result.json; hybridplan.read_result reads both)"
        )
    if tr is None:
        raise HybridPlanError(
            "the result has no trajectory to export (status "
            f"{getattr(result, 'status', '?')!r}; solve with tracking on)"
        )
    cols = {k: np.asarray(getattr(tr, k), dtype=float) for k in COLUMNS[:-1]}
    cols["direction"] = _directions(cols["v"])
    return cols


def _quaternion(yaw: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}


def _stamp(t: float) -> dict[str, int]:
    sec = math.floor(t)
    return {"sec": int(sec), "nanosec": int(round((t - sec) * 1e9)) % 1_000_000_000}


def path_message(cols: dict[str, np.ndarray], frame_id: str = "map") -> dict:
    """A ``nav_msgs/Path`` message (as nested dicts) of the trajectory columns."""
    poses = []
    for t, x, y, yaw in zip(cols["t"], cols["x"], cols["y"], cols["yaw"], strict=True):
        poses.append(
            {
                "header": {"frame_id": frame_id, "stamp": _stamp(float(t))},
                "pose": {
                    "position": {"x": float(x), "y": float(y), "z": 0.0},
                    "orientation": _quaternion(float(yaw)),
                },
            }
        )
    return {"header": {"frame_id": frame_id, "stamp": {"sec": 0, "nanosec": 0}}, "poses": poses}


def write_export(result, path: str | Path, frame_id: str = "map") -> Path:
    """Write ``result``'s trajectory to ``path``; the format follows the suffix
    (:data:`EXPORT_FORMATS`). Returns the path.

    Raises
    ------
    HybridPlanError
        For an unknown suffix or a result without trajectory.
    OSError
        When the file cannot be written.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in EXPORT_FORMATS:
        raise HybridPlanError(
            f"--export {path}: unknown format {suffix or '(none)'!r}; valid: "
            + ", ".join(EXPORT_FORMATS)
        )
    cols = trajectory_table(result)
    if suffix == ".csv":
        lines = [",".join(COLUMNS)]
        for row in zip(*(cols[k] for k in COLUMNS[:-1]), cols["direction"], strict=True):
            lines.append(",".join(f"{v:.17g}" for v in row[:-1]) + f",{int(row[-1])}")
        write_atomic(p, "\n".join(lines) + "\n")
    elif suffix == ".json":
        write_atomic(p, json.dumps(path_message(cols, frame_id), indent=1) + "\n")
    else:
        import yaml

        text = yaml.safe_dump(path_message(cols, frame_id), sort_keys=False, width=100)
        write_atomic(p, text)
    return p


def read_export(path: str | Path) -> dict[str, np.ndarray]:
    """Read a file written by :func:`write_export` back: for CSV the columns
    :data:`COLUMNS`; for ``nav_msgs/Path`` files ``t``, ``x``, ``y``, ``yaw`` (from the
    quaternions) and ``frame_id``."""
    p = Path(path)
    suffix = p.suffix.lower()
    text = p.read_text()
    if suffix == ".csv":
        rows = text.strip().splitlines()
        header = rows[0].split(",")
        data = np.array([[float(v) for v in r.split(",")] for r in rows[1:]]).reshape(
            -1, len(header)
        )
        return {k: data[:, i] for i, k in enumerate(header)}
    if suffix == ".json":
        msg = json.loads(text)
    else:
        from ..world.yamlsafe import load_strict

        msg = load_strict(text)
    poses = msg["poses"]
    q = np.array([[ps["pose"]["orientation"][k] for k in "xyzw"] for ps in poses]).reshape(-1, 4)
    return {
        "frame_id": msg["header"]["frame_id"],
        "t": np.array(
            [ps["header"]["stamp"]["sec"] + 1e-9 * ps["header"]["stamp"]["nanosec"] for ps in poses]
        ),
        "x": np.array([ps["pose"]["position"]["x"] for ps in poses]),
        "y": np.array([ps["pose"]["position"]["y"] for ps in poses]),
        "yaw": 2.0 * np.arctan2(q[:, 2], q[:, 3]),
    }
