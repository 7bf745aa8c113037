"""A result's curve as an OMPL ``PathGeometric`` in the caller's own state space."""

from __future__ import annotations

import math

import numpy as np

from ..errors import HybridPlanError

__all__ = ["to_ompl", "curve_poses"]


def curve_poses(curve, spacing: float = 0.05) -> np.ndarray:
    """Poses ``(N, 3)`` (x [m], y [m], heading [rad] in [-pi, pi)) along ``curve``, about
    ``spacing`` [m] apart in arc length, both end points and every joint included.

    The heading is the tangent's angle, turned by pi on reverse segments (``directions``).
    """
    if not (spacing > 0 and math.isfinite(spacing)):
        raise HybridPlanError(f"spacing must be a finite number > 0 [m] (got {spacing})")
    m = curve.n_segments
    fine = np.linspace(0.0, m, 200 * m + 1)
    pts = curve(fine)
    arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    n = max(1, int(math.ceil(arc[-1] / spacing)))
    s = np.interp(np.linspace(0.0, arc[-1], n + 1), arc, fine)
    s = np.unique(np.r_[s, np.arange(m + 1, dtype=float)])
    xy = curve(s)
    d = curve(s, 1)
    # where a tangent vanishes (a zero-length leg), look a little along the curve
    small = np.hypot(d[:, 0], d[:, 1]) < 1e-12
    if small.any():
        d[small] = curve(np.clip(s[small] + 1e-6, 0, m)) - curve(np.clip(s[small] - 1e-6, 0, m))
    yaw = np.arctan2(d[:, 1], d[:, 0])
    dirs = getattr(curve, "directions", None)
    if dirs is not None:
        seg = np.minimum(np.floor(s).astype(int), m - 1)
        yaw = np.where(np.asarray(dirs)[seg] < 0, yaw + math.pi, yaw)
    yaw = np.remainder(yaw + math.pi, 2 * math.pi) - math.pi
    return np.column_stack([xy, yaw])


def to_ompl(result, space_information, spacing: float = 0.05):
    """``result``'s curve as an ``ompl.geometric.PathGeometric`` of ``space_information``.

    Parameters
    ----------
    result : Result
        An ``ok`` result of :func:`hybridplan.solve` or :func:`hybridplan.smooth`.
    space_information : ompl.base.SpaceInformation
        The caller's; its space is SE(2)-like (SE2, Reeds-Shepp, Dubins: states get x, y and
        the curve's heading) or 2-D real-vector (x, y).
    spacing : float
        Distance [m] between consecutive states along the curve.

    Raises
    ------
    HybridPlanError
        When the result has no curve, the space is neither, or ``spacing`` is not > 0.
    """
    from ompl import geometric as og

    if getattr(result, "curve", None) is None:
        raise HybridPlanError(f"the result has no path to convert (status {result.status!r})")
    space = space_information.getStateSpace()
    se2 = _is_se2(space)
    if not se2 and not _is_real2(space):
        raise HybridPlanError(
            "to_ompl needs an SE(2)-like or 2-D real-vector state space, got "
            f"{type(space).__name__}"
        )
    poses = curve_poses(result.curve, spacing)
    path = og.PathGeometric(space_information)
    for x, y, yaw in poses:
        st = space.allocState()
        if se2:
            st.setX(float(x))
            st.setY(float(y))
            st.setYaw(float(yaw))
        else:
            st[0] = float(x)
            st[1] = float(y)
        path.append(st)
    return path


def _is_se2(space) -> bool:
    from ompl import base as ob

    return isinstance(space, ob.SE2StateSpace)


def _is_real2(space) -> bool:
    from ompl import base as ob

    return isinstance(space, ob.RealVectorStateSpace) and space.getDimension() == 2
