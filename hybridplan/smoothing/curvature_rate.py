"""The curvature rate a steering-rate limit allows, and the curvature rate of a path.

An Ackermann robot of wheelbase ``L`` steers ``delta = atan(L kappa)``, so at speed ``v``

    d delta / dt = L v (d kappa / ds) / (1 + (L kappa)^2),   |d delta / dt| <= L v |d kappa / ds|.

A path whose ``|d kappa / ds|`` stays within ``sigma = max_steering_rate / (L v_max)``
(:func:`curvature_rate_limit`, ``v_max`` the larger of the forward and reverse speed limits)
can therefore be driven at any speed up to ``v_max`` without exceeding the steering rate: the
path holds the limit. Where it does not (a quadratic path's curvature jumps at its joints, so
its rate is unbounded there; a tight turn entered quickly), the time law holds it instead by
slowing down (TOPPRA's steering-rate constraint within segments and the spread of each jump
over a blend zone, :mod:`hybridplan.timing.constraints`).

:func:`max_curvature_rate` measures ``max |d kappa / ds|`` on the returned curve: within
quadratic segments exactly (closed form below), within higher-degree segments by a rigorous
upper bound (Bernstein coefficients on sub-intervals, as
:func:`~hybridplan.curves.bezier_curvature_bound`), and infinite across a joint where the
gear stays and the curvature jumps. With ``w = |B'|^2``, ``c = B' x B''``:

    d kappa / ds = (c' w - 3/2 c w') / w^3.

For a quadratic segment ``c`` is constant and ``w`` a quadratic in ``t``: the extrema of
``w' / w^3`` lie where ``w'' w - 3 w'^2 = 0``, a quadratic equation, so the maximum is taken
over the two ends and its roots in ``[0, 1]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curves import (
    BezierCurve,
    _bernstein_on_pieces,
    _polymul,
    _power,
    bezier_derivative_points,
)

__all__ = [
    "CurvatureRate",
    "curvature_rate_limit",
    "segment_curvature_rates",
    "max_curvature_rate",
    "curvature_rate_report",
    "JUMP_TOL",
]

#: A curvature jump [1/m] at a joint above which the path's rate counts as unbounded there.
JUMP_TOL = 1e-6


def curvature_rate_limit(robot) -> float | None:
    """``sigma = max_steering_rate / (wheelbase * v_max)`` [1/m^2], or None without a
    steering-rate limit. ``v_max`` is the larger of ``max_speed`` and the reverse speed limit."""
    rate = getattr(robot, "max_steering_rate", None)
    if rate is None:
        return None
    v = max(float(robot.max_speed), float(getattr(robot, "reverse_speed_limit", None) or 0.0))
    return float(rate) / (float(robot.wheelbase) * v)


def _poly_derivative(p: np.ndarray) -> np.ndarray:
    """Row-wise derivative of power-basis polynomials ``(M, d + 1)`` (lowest degree first)."""
    if p.shape[1] == 1:
        return np.zeros_like(p)
    return p[:, 1:] * np.arange(1, p.shape[1])[None, :]


def segment_curvature_rates(P: np.ndarray, pieces: int = 256) -> np.ndarray:
    """``max |d kappa / ds|`` [1/m^2] over each segment of ``P`` ``(M, n + 1, 2)``: exact for
    quadratic segments, a rigorous upper bound on ``pieces`` parts for higher degrees
    (``inf`` where the speed may vanish)."""
    P = np.asarray(P, dtype=float)
    if P.shape[1] == 3:
        return _quadratic_rates(P)
    d1 = _power(bezier_derivative_points(P, 1))
    d2 = _power(bezier_derivative_points(P, 2))
    c = _polymul(d1[..., 0], d2[..., 1]) - _polymul(d1[..., 1], d2[..., 0])
    w = _polymul(d1[..., 0], d1[..., 0]) + _polymul(d1[..., 1], d1[..., 1])
    N = _pad_sub(_polymul(_poly_derivative(c), w), 1.5 * _polymul(c, _poly_derivative(w)))
    nb = np.abs(_bernstein_on_pieces(N, pieces)).max(axis=2)
    wb = _bernstein_on_pieces(w, pieces).min(axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(wb > 0.0, nb / np.maximum(wb, 1e-300) ** 3, np.inf)
    r = np.where(nb <= 1e-300, 0.0, r)
    return r.max(axis=1)


def _pad_sub(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a - b`` for power-basis rows of possibly different lengths."""
    n = max(a.shape[1], b.shape[1])
    out = np.zeros((len(a), n))
    out[:, : a.shape[1]] += a
    out[:, : b.shape[1]] -= b
    return out


def _quadratic_rates(P: np.ndarray) -> np.ndarray:
    """Exact ``max |d kappa / ds|`` of quadratic segments (see the module doc)."""
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1]
    u0, du = 2.0 * a, 2.0 * (b - a)  # B'(t) = u0 + t du, B'' = du
    c = u0[:, 0] * du[:, 1] - u0[:, 1] * du[:, 0]
    # w = A t^2 + B t + C
    A = np.einsum("ij,ij->i", du, du)
    B = 2.0 * np.einsum("ij,ij->i", u0, du)
    C = np.einsum("ij,ij->i", u0, u0)
    # w'' w - 3 w'^2 = 2A (A t^2 + B t + C) - 3 (2 A t + B)^2 = 0
    qa, qb, qc = 2 * A * A - 12 * A * A, 2 * A * B - 12 * A * B, 2 * A * C - 3 * B * B
    cand = [np.zeros(len(P)), np.ones(len(P))]
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(qb * qb - 4 * qa * qc, 0.0))
        for sgn in (-1.0, 1.0):
            t = np.where(np.abs(qa) > 1e-300, (-qb + sgn * disc) / (2 * qa), 0.0)
            cand.append(np.clip(np.nan_to_num(t), 0.0, 1.0))
    T = np.stack(cand, axis=1)  # (M, 4)
    w = A[:, None] * T**2 + B[:, None] * T + C[:, None]
    dw = 2 * A[:, None] * T + B[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.abs(1.5 * c[:, None] * dw) / w**3
    r = np.where(np.abs(c)[:, None] <= 1e-300, 0.0, np.where(w > 0, r, np.inf))
    return r.max(axis=1)


def max_curvature_rate(curve: BezierCurve) -> tuple[float, int]:
    """``(max |d kappa / ds| [1/m^2] within the segments, joints where the gear stays and the
    curvature jumps by more than :data:`JUMP_TOL`)``: with such a joint the path's rate is
    unbounded there."""
    rate = float(segment_curvature_rates(curve.control_points).max())
    if curve.n_segments < 2:
        return rate, 0
    same = curve.directions[:-1] == curve.directions[1:]
    jumps = int(np.count_nonzero(curve.curvature_jumps()[same] > JUMP_TOL))
    return rate, jumps


@dataclass(frozen=True)
class CurvatureRate:
    """Who holds the steering-rate limit on a path (:func:`curvature_rate_report`).

    Attributes
    ----------
    limit : float
        ``sigma`` [1/m^2] of :func:`curvature_rate_limit`.
    max_rate : float
        ``max |d kappa / ds|`` [1/m^2] within the segments (exact for quadratic segments, a
        rigorous bound for higher degrees).
    jumps : int
        Joints where the gear stays and the curvature jumps.
    held_by : {"path", "time law"}
        ``"path"`` when ``max_rate <= limit`` and there is no jump: any speed up to the limit
        keeps the steering rate; else the time law must slow down.
    """

    limit: float
    max_rate: float
    jumps: int
    held_by: str

    def to_metrics(self) -> dict:
        """The ``metrics`` keys of ``result.json``."""
        return {
            "curvature_rate_limit": self.limit,
            "max_curvature_rate": self.max_rate if np.isfinite(self.max_rate) else None,
            "curvature_rate_jumps": self.jumps,
            "curvature_rate_held_by": self.held_by,
        }


def curvature_rate_report(curve, robot) -> CurvatureRate | None:
    """Who holds the steering-rate limit on ``curve`` (a :class:`BezierCurve`), or None
    without a steering-rate limit or for another kind of curve."""
    sigma = curvature_rate_limit(robot)
    if sigma is None or not isinstance(curve, BezierCurve):
        return None
    rate, jumps = max_curvature_rate(curve)
    held = "path" if jumps == 0 and rate <= sigma * (1.0 + 1e-9) else "time law"
    return CurvatureRate(sigma, rate, jumps, held)
