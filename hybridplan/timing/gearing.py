"""Joining the timed gear segments of a path into one :class:`~.trajectory.Trajectory`.

Each gear segment is timed from rest to rest (:func:`~.trajectory.time_parameterize`); here
the runs are put on one time axis, the speed gets the sign of the gear, the heading becomes
the body's (tangent turned by pi in reverse) and the curve parameters and curvature
violations are shifted back to the original curve's parameter.
"""

from __future__ import annotations

import math

import numpy as np

from ..curves import GearPiece
from .trajectory import Trajectory

__all__ = ["join_runs"]


def join_runs(runs: list[Trajectory], pieces: list[GearPiece]) -> Trajectory:
    """One trajectory from the timed runs of ``pieces`` (same order, one run per piece).

    The first sample of every run after the first is the cusp itself, at the same time and
    place as the previous run's last sample, and is dropped. ``limit_ratios`` is the largest
    ratio over the runs (each against its own gear's speed limit); with a reverse segment it
    also has ``"reverse_speed"``, the largest reverse speed over the reverse speed limit.

    Parameters
    ----------
    runs : list of Trajectory
        Forward-parametrised timings of each piece's curve (``v >= 0``, tangent yaw).
    pieces : list of GearPiece
        From :func:`hybridplan.curves.split_gears`.

    Returns
    -------
    Trajectory
    """
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "x", "y", "yaw", "v", "kappa", "s")}
    t0 = 0.0
    cusps: list[float] = []
    violations: list[tuple[float, float]] = []
    ratios: dict[str, float] = {}
    for k, (tr, pc) in enumerate(zip(runs, pieces, strict=True)):
        cut = slice(1, None) if k else slice(None)
        if k:
            cusps.append(t0)
        parts["t"].append(tr.t[cut] + t0)
        parts["x"].append(tr.x[cut])
        parts["y"].append(tr.y[cut])
        parts["yaw"].append(tr.yaw[cut] + (math.pi if pc.reverse else 0.0))
        parts["v"].append(pc.direction * tr.v[cut])
        parts["kappa"].append(tr.kappa[cut])
        parts["s"].append(tr.s[cut] + pc.first)
        violations.extend((s + pc.first, kap) for s, kap in tr.curvature_violations)
        for key, r in tr.limit_ratios.items():
            ratios[key] = max(ratios.get(key, 0.0), r)
        if pc.reverse:
            ratios["reverse_speed"] = max(
                ratios.get("reverse_speed", 0.0), tr.limit_ratios["speed"]
            )
        t0 += tr.duration
    arr = {k: np.concatenate(v) for k, v in parts.items()}
    return Trajectory(
        t=arr["t"],
        x=arr["x"],
        y=arr["y"],
        yaw=np.unwrap(arr["yaw"]),
        v=arr["v"],
        kappa=arr["kappa"],
        s=arr["s"],
        duration=t0,
        curvature_violations=sorted(violations),
        limit_ratios=ratios,
        solve_time=sum(tr.solve_time for tr in runs),
        n_gridpoints=sum(tr.n_gridpoints for tr in runs),
        cusp_times=tuple(cusps),
    )
