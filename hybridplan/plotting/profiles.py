"""Speed and curvature profiles of a timed path, and planned-versus-driven paths.

matplotlib is imported inside the functions (Agg backend), never at module import.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..curves import BezierCurve, Polyline
    from ..timing import Trajectory
    from ..tracking.pure_pursuit import Tracking
    from ..world.model import Robot

__all__ = ["plot_profiles", "plot_tracking"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_profiles(
    trajectory: Trajectory,
    robot: Robot,
    path: str | Path | None = None,
    *,
    title: str | None = None,
) -> Any:
    """Speed [m/s] and curvature [1/m] against time [s], with the robot's limits.

    A third panel shows the lateral acceleration ``v^2 kappa`` [m/s^2] when the robot has a
    ``max_lat_accel``.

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
    ax.plot(t, trajectory.v, color="tab:blue", label="speed")
    ax.axhline(robot.max_speed, color="tab:red", ls="--", lw=1, label="max speed")
    ax.set_ylabel("v [m/s]")
    ax.set_ylim(0.0, 1.15 * max(robot.max_speed, float(np.max(trajectory.v))))
    head = f"{title}: " if title else ""
    ax.set_title(f"{head}duration {trajectory.duration:.2f} s")
    ax.legend(loc="lower right", fontsize=8)
    ax = axes[1]
    kmax = robot.kappa_max
    ax.plot(t, trajectory.kappa, color="tab:green", label="curvature")
    for sgn in (1, -1):
        ax.axhline(sgn * kmax, color="tab:red", ls="--", lw=1)
    nv = len(trajectory.curvature_violations)
    label = f"+-kappa_max = {kmax:.2f} 1/m" + (f" ({nv} violations)" if nv else "")
    ax.plot([], [], color="tab:red", ls="--", lw=1, label=label)
    ax.set_ylabel("kappa [1/m]")
    ax.legend(loc="lower right", fontsize=8)
    if n == 3:
        ax = axes[2]
        ax.plot(t, trajectory.v**2 * trajectory.kappa, color="tab:purple", label="v^2 kappa")
        for sgn in (1, -1):
            ax.axhline(sgn * robot.max_lat_accel, color="tab:red", ls="--", lw=1)
        ax.set_ylabel("a_lat [m/s^2]")
        ax.legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    if path is not None:
        _save(fig, Path(path))
    return fig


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
