"""The QP problems the sections share and the adapters that solve them with one backend
called directly (ProxSuite dense/sparse, the banded method, OSQP, Clarabel).

Problems: :func:`world_problem` (the paper's PWB QP on the cells of the graph route) and
:func:`pipeline_problem` (the PWB QP as :func:`hybridplan.solve` builds it, in safe regions).
"""

from __future__ import annotations

import time
from pathlib import Path

import common  # noqa: F401  - sets OMP_NUM_THREADS before any solver loads
import numpy as np
import scipy.sparse as sp

#: The backends every QP section compares.
SOLVERS = ("proxsuite-dense", "proxsuite-sparse", "osqp", "clarabel")


def csc(M) -> sp.csc_matrix:
    """Sparse CSC whatever the library handed over (sparse matrix or dense array)."""
    return sp.csc_matrix(M)


def _stack_constraints(prob):
    """``l <= [A; C] x <= u`` form (equalities as l = u = b)."""
    M = sp.vstack([csc(prob.A), csc(prob.C)]).tocsc()
    return M, np.concatenate([prob.b, prob.l]), np.concatenate([prob.b, prob.u])


def _proxsuite(name: str, prob, eps: float, warm: bool) -> dict:
    import proxsuite

    n, n_eq, n_in = prob.n, prob.n_eq, prob.n_in
    dense = name == "proxsuite-dense"
    mod = proxsuite.proxqp.dense if dense else proxsuite.proxqp.sparse
    conv = (lambda M: csc(M).toarray()) if dense else csc
    H, A, C = conv(prob.P), conv(prob.A) if n_eq else None, conv(prob.C) if n_in else None
    t0 = time.perf_counter()
    qp = mod.QP(n, n_eq, n_in)
    qp.settings.eps_abs, qp.settings.eps_rel = eps, 0.0
    qp.settings.verbose = False
    qp.settings.compute_timings = True
    qp.init(
        H,
        prob.q,
        A,
        prob.b if n_eq else None,
        C,
        prob.l if n_in else None,
        prob.u if n_in else None,
    )
    qp.solve()
    out: dict = {"time": time.perf_counter() - t0}
    st = str(qp.results.info.status).split(".")[-1]
    out.update(
        status=st,
        ok=st == "PROXQP_SOLVED",
        iterations=int(qp.results.info.iter),
        x=np.array(qp.results.x),
        setup_time=1e-6 * qp.results.info.setup_time,
        solve_time=1e-6 * qp.results.info.solve_time,
    )
    if warm:  # re-solve the same problem from the previous result (sweeps, refinement)
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        t0 = time.perf_counter()
        qp.solve()
        out["warm_time"] = time.perf_counter() - t0
    return out


def _banded(name: str, prob, eps: float, warm: bool) -> dict:
    from hybridplan.smoothing.banded import solve_banded

    t0 = time.perf_counter()
    ok, x, it, st = solve_banded(prob.P, prob.q, prob.C, prob.l, prob.u, tol=min(eps, 1e-9))
    return {"time": time.perf_counter() - t0, "status": st, "ok": ok, "iterations": it, "x": x}


def _osqp(name: str, prob, eps: float, warm: bool) -> dict:
    import osqp

    M, lo, hi = _stack_constraints(prob)
    Pu = sp.triu(csc(prob.P)).tocsc()
    t0 = time.perf_counter()
    s = osqp.OSQP()
    kw = dict(eps_abs=eps, eps_rel=0.0, max_iter=200_000, verbose=False, time_limit=60.0)
    try:
        s.setup(P=Pu, q=prob.q, A=M, l=lo, u=hi, polishing=True, **kw)
    except (TypeError, ValueError):  # OSQP < 1.0 spells it "polish"
        s = osqp.OSQP()
        s.setup(P=Pu, q=prob.q, A=M, l=lo, u=hi, polish=True, **kw)
    r = s.solve()
    out: dict = {"time": time.perf_counter() - t0}
    st = str(r.info.status)
    out.update(
        status=st,
        ok=st.lower() == "solved",
        iterations=int(r.info.iter),
        x=None if r.x is None else np.array(r.x),
    )
    return out


def _clarabel(name: str, prob, eps: float, warm: bool) -> dict:
    import clarabel

    fin_u, fin_l = np.isfinite(prob.u), np.isfinite(prob.l)
    C = csc(prob.C)
    M = sp.vstack([csc(prob.A), C[fin_u], -C[fin_l]]).tocsc()
    rhs = np.concatenate([prob.b, prob.u[fin_u], -prob.l[fin_l]])
    Pu = sp.triu(csc(prob.P)).tocsc()
    n_nn = int(fin_u.sum() + fin_l.sum())
    cones = ([clarabel.ZeroConeT(prob.n_eq)] if prob.n_eq else []) + (
        [clarabel.NonnegativeConeT(n_nn)] if n_nn else []
    )
    t0 = time.perf_counter()
    st_ = clarabel.DefaultSettings()
    st_.verbose = False
    st_.tol_feas = st_.tol_gap_abs = eps
    # "clarabel": absolute gap only, as for the other solvers; "clarabel-rel": also stop at a
    # relative gap of eps (an absolute gap of 1e-8 is out of reach in double precision when
    # the objective grows with the length of the corridor)
    st_.tol_gap_rel = eps if name == "clarabel-rel" else 0.0
    sol = clarabel.DefaultSolver(Pu, prob.q, M, rhs, cones, st_).solve()
    out: dict = {"time": time.perf_counter() - t0}
    st = str(sol.status).split(".")[-1]
    out.update(status=st, ok=st == "Solved", iterations=int(sol.iterations), x=np.array(sol.x))
    return out


_ADAPTERS = {
    "proxsuite-dense": _proxsuite,
    "proxsuite-sparse": _proxsuite,
    "banded": _banded,
    "osqp": _osqp,
    "clarabel": _clarabel,
    "clarabel-rel": _clarabel,
}


def solve_with(name: str, prob, eps: float, warm: bool = False) -> dict:
    """Solve ``prob`` (a ``QProblem``) with one backend called directly.

    Parameters
    ----------
    name : str
        ``proxsuite-dense``, ``proxsuite-sparse``, ``banded``, ``osqp``, ``clarabel`` or
        ``clarabel-rel`` (Clarabel also stopping at a relative gap of ``eps``).
    prob : hybridplan.smoothing.qp.QProblem
        The QP.
    eps : float
        Absolute tolerance (the banded method uses ``min(eps, 1e-9)``).
    warm : bool
        ProxSuite only: re-solve from the previous result as well (``warm_time``).

    Returns
    -------
    dict
        ``solver``, ``time`` [s] (set-up and solve, not the conversion of the matrices to the
        backend's format), ``status``, ``ok``, ``iterations`` and ``x``; ProxSuite adds its own
        ``setup_time`` and ``solve_time`` [s].
    """
    if name not in _ADAPTERS:
        raise ValueError(f"unknown solver {name!r}; valid: {', '.join(_ADAPTERS)}")
    return {"solver": name, **_ADAPTERS[name](name, prob, eps, warm)}


def quality(prob, x, f_ref: float) -> tuple[float, float]:
    """``(max residual, |f(x) - f_ref| / max(1, |f_ref|))`` of ``x``; nan for no finite ``x``."""
    if x is None or not np.all(np.isfinite(x)):
        return float("nan"), float("nan")
    res = max(prob.residuals(x))
    f = prob.objective(x)
    return float(res), float(abs(f - f_ref) / max(1.0, abs(f_ref)))


def _graph_cells(path: Path):
    """``(world, decomposition, cells)``: a bundled world's merged cells and its graph route."""
    from hybridplan import load_world
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route

    w = load_world(path)
    dec = decompose(w, "merged", w.clearance)
    s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
    cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
    return w, dec, cells


def world_problem(path: Path, eps_lp: float = 1e-9):
    """The paper's PWB QP on the cells of the graph route of a bundled world.

    Returns ``(world, corridor, per_cell, prob, attempts)``; ``attempts`` lists the smoother's
    tries (1, 2, 3 segments per cell) with their status and ``solve_qp`` time [ms].
    """
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.pwb import build_pwb
    from hybridplan.smoothing.qp import solve_qp

    w, dec, cells = _graph_cells(path)
    cor = make_corridor(dec, cells)
    attempts, chosen = [], None
    for per_cell in (1, 2, 3):
        prob = build_pwb(cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw)
        t = time.perf_counter()
        sol = solve_qp(prob.qp)
        tried = sol.info.get("tried", {})
        attempts.append(
            {
                "world": path.stem,
                "per_cell": per_cell,
                "n": prob.qp.n,
                "status": sol.status,
                "solver": sol.solver,
                "tried": ",".join(f"{k}:{v}" for k, v in tried.items()),
                "solve_qp_ms": 1e3 * (time.perf_counter() - t),
            }
        )
        if sol.found:
            chosen = (per_cell, prob, sol)
            break
    if chosen is None:
        raise RuntimeError("no feasible PWB QP with 1..3 segments per cell")
    return w, cor, chosen[0], chosen[1], attempts


def pipeline_problem(path: Path):
    """The PWB QP of :func:`hybridplan.solve` on a bundled world (graph route, its safe
    regions, the first segment counts, heading legs of one turning radius).

    Returns ``(world, args, kwargs, kind)``: the arguments of
    :func:`hybridplan.smoothing.pwb.build_pwb` and the corridor kind (``regions`` or ``cells``).
    """
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.smoother import pwb_corridor

    w, dec, cells = _graph_cells(path)
    used, tries, kind = pwb_corridor(w, make_corridor(dec, cells))
    a = (used, w.start.xy, w.goal.xy, w.lam, tries[0], w.start.yaw, w.goal.yaw)
    return w, a, {"heading_min": 1.0 / w.robot.kappa_max}, kind
