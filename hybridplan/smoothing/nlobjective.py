"""The nonlinear baselines' objectives, written once for NumPy arrays and CasADi symbols.

Every function takes the array namespace ``ops`` (:mod:`numpy`, or :mod:`casadi` for exact
derivatives) and works column-wise, with no broadcasting beyond scalars, so that the value
the solvers see and the value reported are the same formula.

* :func:`polyline_length`: Euclidean length of a polyline, ``sum sqrt(|p_{k+1} - p_k|^2 + eps)``.
* :func:`pwb_objective`: the paper's ideal PWB objective
  ``sum (1 - lam) L_i + lam K^2 log(1 + kappa_i^2 / K^2)`` over quadratic Bezier segments,
  with arc length ``L_i`` by 16-point Gauss-Legendre quadrature over [0, 1] and the
  closed-form peak curvature ``kappa_i^2 = (a x b)^2 / (4 min_t |(1 - t) a + t b|^6)``
  (as :func:`hybridplan.curves.quad_bezier_max_curvature`; the minimum in closed form, so
  that no division by the location of the minimum enters the derivatives).
  ``K^2 log(1 + kappa^2 / K^2)`` equals ``kappa^2`` for moderate curvature and stays
  finite, with a non-zero gradient, at a cusp of the warm start.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

__all__ = [
    "polyline_length",
    "pwb_objective",
    "pwb_objective_points",
    "curvature_scale",
    "legs",
    "arc_length",
    "cross",
    "dot",
    "min_speed2",
    "curvature_term",
    "LENGTH_EPS",
    "SPEED_EPS",
]

#: Added to every squared piece length of a polyline [m^2]: a finite gradient at zero length.
LENGTH_EPS = 1e-16
#: Floor of the squared hodograph minimum [m^2] in the peak curvature (a cusp's curvature is
#: then large and finite).
SPEED_EPS = 1e-30
#: Gauss-Legendre nodes of the arc length: on the paths of the bundled worlds (warm starts and
#: optima) 16 nodes agree with 200 to 2e-15 relative (12 nodes: 1e-11).
GL_NODES = 16
#: Gauss-Legendre nodes on [0, 1] and weights (x 2 for the hodograph ``2 (a + t d)``, / 2 for
#: the interval) of the arc length.
_X, _W = np.polynomial.legendre.leggauss(GL_NODES)
GL_T, GL_W = 0.5 * (_X + 1.0), _W


def curvature_scale(kappa_ref: float) -> float:
    """``K^2`` of the objective's curvature term [1/m^2]: ``(10 kappa_ref)^2``."""
    return (10.0 * kappa_ref) ** 2


def polyline_length(ops: ModuleType, x, y):
    """Length [m] of the polyline with vertex coordinates ``x``, ``y`` (columns, in order)."""
    dx = x[1:] - x[:-1]
    dy = y[1:] - y[:-1]
    return _sum(ops, ops.sqrt(dx * dx + dy * dy + LENGTH_EPS))


def _sum(ops: ModuleType, v):
    """Sum of a column: a float with NumPy, a symbol with CasADi."""
    return float(np.sum(v)) if ops is np else ops.sum1(v)


def legs(P0, P1, P2):
    """Legs ``a = P1 - P0``, ``b = P2 - P1`` and ``d = b - a`` as ``(x, y)`` pairs of columns."""
    a = (P1[0] - P0[0], P1[1] - P0[1])
    b = (P2[0] - P1[0], P2[1] - P1[1])
    return a, b, (b[0] - a[0], b[1] - a[1])


def arc_length(ops: ModuleType, a, d):
    """Arc length [m] of each segment with legs ``a`` and ``d = b - a``:
    ``integral over [0, 1] of 2 |a + t d|`` by Gauss-Legendre (smooth away from cusps)."""
    length = 0.0 * a[0]
    for tk, wk in zip(GL_T, GL_W, strict=True):
        vx, vy = a[0] + tk * d[0], a[1] + tk * d[1]
        length = length + wk * ops.sqrt(vx * vx + vy * vy)
    return length


def cross(a, b):
    """``a x b`` of ``(x, y)`` pairs of columns."""
    return a[0] * b[1] - a[1] * b[0]


def dot(a, b):
    """``a . b`` of ``(x, y)`` pairs of columns."""
    return a[0] * b[0] + a[1] * b[1]


def min_speed2(ops: ModuleType, a, b, d):
    """Smallest ``|a + t d|^2`` over ``t`` in [0, 1] (a quarter of the squared speed): at
    ``t = 0`` when ``a . d >= 0``, at ``t = 1`` when ``b . d <= 0``, else ``(a x b)^2 / |d|^2``."""
    c = cross(a, b)
    inner = c * c / ops.fmax(dot(d, d), SPEED_EPS)
    vv = _where(ops, dot(a, d) >= 0.0, dot(a, a), _where(ops, dot(b, d) <= 0.0, dot(b, b), inner))
    return ops.fmax(vv, SPEED_EPS)


def curvature_term(ops: ModuleType, c, vv, lam: float, K2: float):
    """``lam K^2 log(1 + kappa^2 / K^2)`` with ``kappa^2 = c^2 / (4 vv^3)`` (the peak curvature
    of a segment with ``a x b = c`` and smallest ``|a + t d|^2 = vv``)."""
    return lam * K2 * ops.log1p(c * c / (4.0 * K2 * vv * vv * vv))


def _where(ops: ModuleType, cond, yes, no):
    """Element-wise choice (NumPy's ``where``, CasADi's ``if_else``)."""
    return np.where(cond, yes, no) if ops is np else ops.if_else(cond, yes, no)


def pwb_objective(ops: ModuleType, P0, P1, P2, lam: float, K2: float):
    """The paper's ideal PWB objective (see the module's docstring); ``K2`` is ``K^2``.

    ``P0, P1, P2`` are pairs ``(x, y)`` of columns of the segments' control points."""
    a, b, d = legs(P0, P1, P2)
    terms = (1.0 - lam) * arc_length(ops, a, d) + curvature_term(
        ops, cross(a, b), min_speed2(ops, a, b, d), lam, K2
    )
    return _sum(ops, terms)


def pwb_objective_points(P: np.ndarray, lam: float, K2: float) -> float:
    """:func:`pwb_objective` of control points ``P`` ``(S, 3, 2)`` (NumPy)."""
    P = np.asarray(P, dtype=float).reshape(-1, 3, 2)
    return pwb_objective(np, *[(P[:, j, 0], P[:, j, 1]) for j in range(3)], lam, K2)
