"""Speed and curvature profiles of a timed path, and planned-versus-driven paths.

matplotlib is imported inside the functions (Agg backend), never at module import.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..curves import BezierCurve, Polyline
    from ..timing import Trajectory
    from ..tracking.pure_pursuit import Tracking
    from ..world.model import Robot

__all__ = ["plot_profiles", "plot_tracking", "joint_times"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def joint_times(trajectory: Trajectory) -> np.ndarray:
    """Times [s] at which the trajectory passes the joints between segments (the integer
    curve parameters strictly inside its range), interpolated in the samples."""
    s = np.asarray(trajectory.s, dtype=float)
    t = np.asarray(trajectory.t, dtype=float)
    if len(s) < 2:
        return np.zeros(0)
    lo, hi = float(s.min()), float(s.max())
    joints = np.arange(math.floor(lo) + 1, math.ceil(hi))
    order = np.argsort(s, kind="stable")
    return np.interp(joints, s[order], t[order]) if joints.size else np.zeros(0)


def plot_profiles(
    trajectory: Trajectory,
    robot: Robot,
    path: str | Path | None = None,
    *,
    title: str | None = None,
) -> Any:
    """Signed speed [m/s] and curvature [1/m] against time [s], with the robot's limits; the
    curvature panel marks the joints between segments (thin grey lines at :func:`joint_times`).

    The speed is negative on reverse segments (with the reverse speed limit drawn then); the
    stops at cusps are dotted vertical lines. A third panel shows the lateral acceleration
    ``v^2 kappa`` [m/s^2] when the robot has a ``max_lat_accel``.

    Parameters
    ----------
    trajectory : Trajectory
        From :func:`hybridplan.timing.time_parameterize`.
    robot : Robot
        For ``max_speed``, ``kappa_max`` and ``max_lat_accel``.
    path : str or Path, optional
        Where to save the figure (PNG); the figure is then closed.
    title : str, optional
        What the profiles are of (e.g. ``"sparse: pwb"``), put before the duration.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    n = 3 if robot.max_lat_accel is not None else 2
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 2.4 * n), sharex=True)
    t = trajectory.t
    ax = axes[0]
    ax.plot(t, trajectory.v, color="tab:blue", label="speed (signed)")
    ax.axhline(robot.max_speed, color="tab:red", ls="--", lw=1, label="max speed")
    v_lo = float(np.min(trajectory.v))
    if v_lo < 0:
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.axhline(-robot.reverse_speed_limit, color="m", ls="--", lw=1, label="max reverse")
        lo = -1.15 * max(robot.reverse_speed_limit, -v_lo)
    else:
        lo = 0.0
    ax.set_ylabel("v [m/s]")
    ax.set_ylim(lo, 1.15 * max(robot.max_speed, float(np.max(trajectory.v))))
    cusps = tuple(getattr(trajectory, "cusp_times", ()))
    head = f"{title}: " if title else ""
    ax.set_title(
        f"{head}duration {trajectory.duration:.2f} s"
        + (f", {len(cusps)} cusp stop(s)" if cusps else "")
    )
    ax.legend(**_LEGEND)
    ax = axes[1]
    kmax = robot.kappa_max
    ax.plot(t, trajectory.kappa, color="tab:green", label="curvature")
    tj = joint_times(trajectory)
    for k, tt in enumerate(tj):
        ax.axvline(tt, color="0.6", lw=0.6, zorder=0, label="joints" if k == 0 else None)
    for sgn in (1, -1):
        ax.axhline(sgn * kmax, color="tab:red", ls="--", lw=1)
    nv = len(trajectory.curvature_violations)
    label = f"+-kappa_max = {kmax:.2f} 1/m" + (f" ({nv} violations)" if nv else "")
    ax.plot([], [], color="tab:red", ls="--", lw=1, label=label)
    ax.set_ylabel("kappa [1/m]")
    ax.legend(**_LEGEND)
    if n == 3:
        ax = axes[2]
        ax.plot(t, trajectory.v**2 * trajectory.kappa, color="tab:purple", label="v^2 kappa")
        for sgn in (1, -1):
            ax.axhline(sgn * robot.max_lat_accel, color="tab:red", ls="--", lw=1)
        ax.set_ylabel("a_lat [m/s^2]")
        ax.legend(**_LEGEND)
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        for tc in cusps:
            ax.axvline(tc, color="k", ls=":", lw=1)
    fig.tight_layout()
    if path is not None:
        _save(fig, Path(path))
    return fig


#: The profiles' legends: beside the axes, where no curve runs under them.
_LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": 8}


def plot_tracking(ax: Any, curve: BezierCurve | Polyline, tracking: Tracking) -> None:
    """Draw the planned curve and the driven path of ``tracking`` on the axes ``ax`` [m].

    The start is a circle and the end a cross; the end marker is red when the run timed out.
    """
    planned = curve.sample(40) if hasattr(curve, "control_points") else curve.points
    ax.plot(planned[:, 0], planned[:, 1], color="k", lw=1.5, label="planned")
    ax.plot(tracking.x, tracking.y, color="tab:orange", lw=1.2, ls="--", label="driven")
    ax.plot(tracking.x[0], tracking.y[0], "o", color="tab:orange", ms=5)
    end_color = "tab:orange" if tracking.reached_goal else "tab:red"
    ax.plot(tracking.x[-1], tracking.y[-1], "x", color=end_color, ms=7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)


def _save(fig: Any, path: Path) -> None:
    plt = _pyplot()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix or '.png'}")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)
