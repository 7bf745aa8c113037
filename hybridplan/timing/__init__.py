"""Time-parameterisation of a planned path with TOPPRA under the robot's limits.

The stage follows toppra's own layout:

* :mod:`~hybridplan.timing.paths`: the geometric path handed to TOPPRA, an adapter of a
  :class:`~hybridplan.curves.BezierCurve` or :class:`~hybridplan.curves.Polyline` implementing
  toppra's path interface (``path(s, order)``, ``path_interval``, ``dof``, ``waypoints``), and
  the grid along it;
* :mod:`~hybridplan.timing.constraints`: the robot's limits (speed norm, lateral and
  longitudinal acceleration, steering rate) as bounds on ``sdot^2`` and as toppra constraint
  objects;
* :mod:`~hybridplan.timing.trajectory`: :func:`time_parameterize`, the driver, and its result
  :class:`Trajectory`, sampled uniformly in time with its limit checks and curvature
  violations;
* :mod:`~hybridplan.timing.short`: the closed-form rest-to-rest timing of a gear run too short
  for TOPPRA (under 5 cm), under the same limits.

toppra is imported only when a path is timed: importing this package does not load it.
"""

from __future__ import annotations

from .paths import BezierPath, PolylinePath, gridpoints, toppra_path
from .trajectory import Trajectory, time_parameterize

__all__ = [
    "BezierPath",
    "PolylinePath",
    "Trajectory",
    "gridpoints",
    "time_parameterize",
    "toppra_path",
]
