"""Curvature the robot can drive: a short sequence of QPs whose accepted solution keeps
``kappa <= kappa_max`` on every segment, with clearance and C1 unchanged.

For a quadratic Bezier segment with legs ``a = P1 - P0`` and ``b = P2 - P1`` the hodograph is
``B'(t) = 2((1 - t) a + t b)`` and ``B'' = 2 (b - a)``. If some unit direction ``d`` has
``d . a >= l`` and ``d . b >= l`` with ``l > 0``, then ``|B'(t)| >= d . B'(t) >= 2 l`` for all
``t``, so

    kappa(t) = |B' x B''| / |B'|^3 <= |B''| / |B'|^2 <= |b - a| / (2 l^2).

Hence ``|b - a| <= 2 kappa_max l^2`` is sufficient. With ``d`` fixed (the segment's chord
direction from the previous iterate) everything is linear except ``l^2`` on the larger side,
which is replaced by its tangent ``2 l0 l - l0^2 <= l^2`` (a convex restriction; the norm
bound is a second-order cone per segment): a convex-concave procedure. Each iteration is a
second-order-cone program (Clarabel) with the same safe-region and C1 constraints as the plain
QP. The cones replaced an inscribed 8-gon of linear rows, whose bound was cos(pi/8), 8 %,
tighter, with 8 rows per segment instead of 3 (office: 570 rows down to 330 plus 30 cones,
Clarabel about 20 % faster). Penalised slacks let
it start from the plain optimum (which usually violates the bound); an iterate is accepted only
when every slack is zero *and* its exact peak curvature (closed form) is within the limit.
"""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

from ..curves import BezierCurve
from .corridor import Corridor
from .pwb import Assembly, PWBProblem, build_pwb, solve_pwb
from .qp import QSolution

__all__ = [
    "CurvatureOutcome",
    "limit_curvature",
    "kept_outcomes",
    "chord_terms",
    "PENALTY",
    "KEPT_OUTCOMES",
]

#: Weight of the slacks of the curvature rows (times the start-goal distance in metres, at
#: least 1): large, so that an iterate with slack is never preferred to an admissible one.
PENALTY = 1e3
#: Outcomes of :func:`limit_curvature` kept within one solve (:func:`kept_outcomes`), by the
#: digest of all their inputs: the pipeline's next attempt often smooths the same corridor
#: from the same start point again (the graph route's cells are the OMPL route's ones;
#: measured on random-heading worlds: in 19 of the 20 queries with a failed attempt out of
#: 100), and the outcome is a function of its inputs. None outside a solve: nothing is kept.
_KEPT: ContextVar[OrderedDict | None] = ContextVar("kept_curvature_outcomes", default=None)
#: Outcomes kept at most.
KEPT_OUTCOMES = 8


@contextmanager
def kept_outcomes() -> Iterator[OrderedDict]:
    """Within this context (one solve, in this thread), :func:`limit_curvature` keeps its
    outcomes and returns a kept one for the same inputs; nothing outlives the context."""
    kept: OrderedDict = OrderedDict()
    token = _KEPT.set(kept)
    try:
        yield kept
    finally:
        _KEPT.reset(token)


@dataclass(frozen=True, eq=False)
class CurvatureOutcome:
    """Result of :func:`limit_curvature`: the best admissible iterate (or None)."""

    curve: BezierCurve | None
    solution: QSolution | None
    problem: PWBProblem | None
    iterations: int
    feasible_iterations: int
    max_curvature: float
    where: tuple[float, float] | None = None
    #: Without an admissible iterate: whether the last iterate's worst segment (largest
    #: curvature slack) is a first or last segment leaving a given heading along a leg held
    #: at its smallest length (``heading_min``): the pose's own room, not the route's, bounds it.
    held_heading: bool = False


def chord_terms(P: np.ndarray, kappa: float, D_prev: np.ndarray | None = None):
    """Directions ``(S, 2)`` (unit chords ``P2 - P0``) and linearisation lengths ``(S,)``.

    The length is the current ``min(d . a, d . b)`` where positive (the tangent at the current
    point keeps it feasible), else the length that would make the current ``|b - a|`` admissible.
    """
    a = P[:, 1] - P[:, 0]
    b = P[:, 2] - P[:, 1]
    ch = a + b
    n = np.linalg.norm(ch, axis=1, keepdims=True)
    D = np.where(n > 1e-9, ch / np.maximum(n, 1e-300), 0.0)
    if D_prev is not None:
        D = np.where(n > 1e-9, D, D_prev)
    ell = np.minimum(np.einsum("ij,ij->i", a, D), np.einsum("ij,ij->i", b, D))
    need = np.sqrt(np.linalg.norm(b - a, axis=1) / (2.0 * kappa))
    ell0 = np.where(ell > 1e-6, ell, np.maximum(need, 1e-3))
    return D, ell0


def limit_curvature(
    corridor: Corridor,
    start: np.ndarray,
    goal: np.ndarray,
    lam: float,
    per_cell,
    yaws: tuple[float | None, float | None],
    kappa_max: float,
    P_init: np.ndarray,
    iterations: int = 12,
    heading_min: float = 0.0,
    smoothness: float = 0.0,
    until: float | None = None,
    **solve_kw,
) -> CurvatureOutcome:
    """Convex-concave sequence of QPs bounding every segment's curvature by ``kappa_max``
    [1/m], started from the control points ``P_init`` (the plain QP's optimum).

    The sub-problems (second-order-cone programs) are solved with Clarabel; even as linear
    8-gon rows, ProxSuite needed 150 to 1700 iterations (0.2 to 1.1 s) on them against
    Clarabel's 20 (6 to 8 ms), measured on the bundled worlds. Returns the admissible iterate of
    lowest objective, or ``curve=None`` when none was found within ``iterations``.
    ``smoothness`` is the weight of the smoothness term of the objective (see
    :func:`~hybridplan.smoothing.pwb.build_pwb`; 0: the paper's objective), the same as the
    plain QP's so that the bounded path is smooth too. ``until`` (a ``time.perf_counter()``
    deadline) stops the iterations after the one running then.

    Within :func:`kept_outcomes` (every solve of the pipeline), an outcome reached without
    the deadline stopping it is kept (:data:`KEPT_OUTCOMES`, by a digest of every input) and
    returned again for the same inputs.
    """
    kept = _KEPT.get()
    key = None
    if kept is not None:
        key = _digest(
            corridor, start, goal, lam, per_cell, yaws, kappa_max, P_init, iterations,
            heading_min, smoothness, solve_kw,
        )  # fmt: skip
        if key in kept:
            kept.move_to_end(key)
            return kept[key]
    out, stopped = _limit_curvature(
        corridor, start, goal, lam, per_cell, yaws, kappa_max, P_init, iterations,
        heading_min, smoothness, until, solve_kw,
    )  # fmt: skip
    if kept is not None and not stopped:
        kept[key] = out
        while len(kept) > KEPT_OUTCOMES:
            kept.popitem(last=False)
    return out


def _held_heading(P: np.ndarray, k: int, yaws, heading_min: float) -> bool:
    """Whether segment ``k`` of ``P`` (M, 3, 2) leaves the start (``k = 0``) or reaches the
    goal (``k = M - 1``) with a given yaw along a leg at most ``heading_min`` (relative
    1e-6: the solver's tolerance) long."""
    legs = []
    if k == 0 and yaws[0] is not None:
        legs.append(P[0, 1] - P[0, 0])
    if k == len(P) - 1 and yaws[1] is not None:
        legs.append(P[-1, 2] - P[-1, 1])
    return any(float(np.linalg.norm(v)) <= heading_min * (1 + 1e-6) for v in legs)


def _digest(corridor: Corridor, *values) -> bytes:
    """A digest of the corridor's arrays and of ``values`` (arrays by their bytes, shape and
    type; everything else by its repr)."""
    h = hashlib.blake2b(digest_size=20)

    def add(v) -> None:
        if isinstance(v, np.ndarray):
            h.update(f"{v.dtype}{v.shape}".encode())
            h.update(np.ascontiguousarray(v).tobytes())
        elif isinstance(v, (tuple, list)):
            h.update(f"<{type(v).__name__}{len(v)}".encode())
            for x in v:
                add(x)
            h.update(b">")
        elif isinstance(v, dict):
            add(sorted(v.items(), key=lambda kv: kv[0]))
        else:
            h.update(repr(v).encode())

    add([corridor.cells, corridor.H, corridor.b_in, corridor.b_out, corridor.portals])
    add([corridor.guide, corridor.cones])
    for v in values:
        add(np.asarray(v, dtype=float) if isinstance(v, (np.ndarray, list)) else v)
    return h.digest()


def _limit_curvature(
    corridor, start, goal, lam, per_cell, yaws, kappa_max, P_init, iterations, heading_min,
    smoothness, until, solve_kw,
) -> tuple[CurvatureOutcome, bool]:  # fmt: skip
    """:func:`limit_curvature`'s iterations; also whether the deadline stopped them."""
    P = np.asarray(P_init, dtype=float)
    D = None
    best: tuple | None = None
    n_ok = 0
    it = 0
    worst = None
    history: list[float] = []
    scale = max(1.0, float(np.linalg.norm(np.asarray(goal) - np.asarray(start))))
    objective: dict = {}  # the same objective in every iteration: computed once
    stopped = False
    for it in range(1, iterations + 1):  # noqa: B007
        if it > 1 and until is not None and time.perf_counter() > until:
            stopped = True
            break
        D, ell0 = chord_terms(P, kappa_max, D)
        prob = build_pwb(
            corridor,
            start,
            goal,
            lam,
            per_cell,
            *yaws,
            curvature={"dir": D, "ell0": ell0, "kappa": kappa_max, "penalty": PENALTY * scale},
            heading_min=heading_min,
            smoothness=smoothness,
            # the working set starts at the rows near the last iterate
            assembly=Assembly(guess_points=P, objective=objective),
        )
        sol, curve = solve_pwb(prob, **({"backend": "clarabel"} | solve_kw))
        if curve is None:
            break
        slack = sol.x[prob.qp.n - prob.n_slack :]
        k_worst = int(np.argmax(slack)) if slack.size else None
        P_worst = curve.control_points
        worst = P_worst[k_worst, 1] if slack.size else None
        history.append(float(slack.sum()))
        if best is None and len(history) > 3 and history[-1] > 0.98 * history[-3]:
            # the slack has stopped shrinking (under 2 % in two iterations): no admissible
            # path in reach. (Measured on 250 random worlds: the same 109 of 113 paths bounded
            # as with the earlier "1 % in three" rule, office's failing cells stop at 6, not 8.)
            break
        if slack.max(initial=0.0) <= 1e-7 and curve.max_curvature <= kappa_max * (1 + 1e-9):
            n_ok += 1
            obj = prob.qp.objective(sol.x)
            improved = best is None or obj < best[0] - 1e-4 * max(1.0, abs(best[0]))
            if best is None or obj < best[0]:
                best = (obj, curve, sol, prob)
            if not improved:
                break
        P = curve.control_points
    if best is None:
        where = None if worst is None else (float(worst[0]), float(worst[1]))
        held = worst is not None and _held_heading(P_worst, k_worst, yaws, heading_min)
        out = CurvatureOutcome(None, None, None, it, 0, float("inf"), where, held)
        return out, stopped
    _, curve, sol, prob = best
    return CurvatureOutcome(curve, sol, prob, it, n_ok, curve.max_curvature), stopped
