"""The piece-wise linear (PWL) QP baseline (Kloetzer et al. 2015; RMTool's norm-2 method).

One point per shared edge of the corridor, ``x_j = a_j + l_j (b_j - a_j)`` with
``l_j in [eps_j, 1 - eps_j]`` (``eps_j`` = margin / edge length; 0 when the cells are already
eroded), minimising the sum of squared segment lengths ``start -> x_1 -> ... -> goal``.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..curves import Polyline
from .corridor import Corridor
from .qp import QProblem, QSolution, solve_qp

__all__ = ["build_pwl", "solve_pwl"]


def build_pwl(corridor: Corridor, start: np.ndarray, goal: np.ndarray, margin: float = 0.0):
    """Assemble the PWL QP; returns ``(QProblem, A, D)``: edge starts ``A``, vectors ``D``."""
    t0 = time.perf_counter()
    E = np.array(corridor.portals, dtype=float).reshape(-1, 2, 2)
    m = len(E)
    A, D = E[:, 0], E[:, 1] - E[:, 0]
    length = np.linalg.norm(D, axis=1)
    eps = np.minimum(0.5, margin / np.maximum(length, 1e-12)) if margin > 0 else np.zeros(m)
    # points: start, x_1..x_m, goal; pieces k: X_{k+1} - X_k
    # X_j = A_j + l_j D_j ; objective sum_k ||c_k + l_{k+1} D_{k+1} - l_k D_k||^2
    pts0 = np.vstack([start, A, goal])  # constant parts
    dirs = np.vstack([np.zeros(2), D, np.zeros(2)])
    P = sp.lil_matrix((m, m))
    q = np.zeros(m)
    for k in range(m + 1):
        c = pts0[k + 1] - pts0[k]
        terms = []
        if 1 <= k + 1 <= m:
            terms.append((k, dirs[k + 1]))  # +l_{k+1} D_{k+1}, variable index k
        if 1 <= k <= m:
            terms.append((k - 1, -dirs[k]))  # -l_k D_k, variable index k - 1
        for ia, va in terms:
            q[ia] += 2.0 * float(va @ c)
            for ib, vb in terms:
                P[ia, ib] += 2.0 * float(va @ vb)
    qp = QProblem(
        P=sp.csc_matrix(P),
        q=q,
        A=sp.csc_matrix((0, m)),
        b=np.zeros(0),
        C=sp.identity(m, format="csc"),
        l=eps,
        u=1.0 - eps,
        build_time=time.perf_counter() - t0,
    )
    return qp, A, D


def solve_pwl(
    corridor: Corridor, start: np.ndarray, goal: np.ndarray, margin: float = 0.0, **kw
) -> tuple[QSolution, Polyline | None, QProblem]:
    """Solve the PWL QP; returns the solution, the polyline (None unless found) and the QP."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    if len(corridor.portals) == 0:
        qp = QProblem(
            P=sp.csc_matrix((0, 0)),
            q=np.zeros(0),
            A=sp.csc_matrix((0, 0)),
            b=np.zeros(0),
            C=sp.csc_matrix((0, 0)),
            l=np.zeros(0),
            u=np.zeros(0),
        )
        return (
            QSolution(True, "solved", np.zeros(0), "trivial", 0.0),
            Polyline(np.array([start, goal])),
            qp,
        )
    qp, A, D = build_pwl(corridor, start, goal, margin)
    sol = solve_qp(qp, **kw)
    if not sol.found:
        return sol, None, qp
    X = A + sol.x[:, None] * D
    return sol, Polyline(np.vstack([start, X, goal])), qp
