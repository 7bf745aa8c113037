"""The nonlinear baselines solved with IPOPT through CasADi (exact sparse first and second
derivatives of :mod:`.nlobjective`).

* PWL-NL: the portal parameters ``l`` in [0, 1] as variables, the polyline length as objective.
* PWB-NL: the PWB QP's variables ``x``; the objective is the paper's, each segment's term,
  gradient and Hessian CasADi functions built once per ``(lam, K^2)`` and mapped over the
  segments; a problem only assembles the linear maps around them and hands IPOPT the
  derivative functions (:func:`ipopt_pwb`), so that no symbolic differentiation runs per
  problem; where a C compiler is on the path, they are compiled once (:func:`compile_functions`:
  the same values, faster). The QP's linear rows are kept as they are, plus two per segment
  that keep its legs from shrinking to nothing: ``e . a >= delta |c|`` and
  ``e . b >= delta |c|``, with ``e`` and ``|c|`` the warm start's chord direction and length
  and ``delta =`` :data:`LEG_FRACTION`. Without them the objective lets a straight segment
  shrink a leg towards zero, where its curvature is 0/0, and no minimum is reached; with them
  the hodograph ``2 (a + t d)`` is at least ``2 delta |c|`` long everywhere (its projection on
  ``e`` is), so the peak curvature is finite and smooth wherever the minimum of ``|a + t d|``
  does not change between an end and the inside of [0, 1].

IPOPT is told not to relax the bounds (``bound_relax_factor = 0``), so that an iterate it
returns keeps the QP's rows; the caller checks them again.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from . import nlobjective as nlo
from .nlsolution import NLSolution

__all__ = [
    "available",
    "ipopt_pwl",
    "ipopt_pwb",
    "leg_rows",
    "pwb_rows",
    "segment_functions",
    "compile_functions",
    "c_compiler",
    "cache_dir",
    "run_with_restart",
    "IPOPT_OPTIONS",
    "COMPILE",
    "COMPILER_FLAGS",
    "PWB_MAX_ITER",
    "LEG_FRACTION",
    "RESTART_ON",
    "RESTART_OPTIONS",
    "RESTART_MAX_ITER",
]

#: IPOPT settings of both baselines (quiet; bounds kept exactly; tolerance 1e-8).
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-8,
    "ipopt.bound_relax_factor": 0.0,
}
#: Whether :func:`segment_functions` compiles the segments' functions to C (when a C compiler
#: is on the path). Measured (docs/paper.md): the same iterates, each IPOPT iteration faster;
#: 0.4 s to compile once per ``(lam, K^2)``, kept in :func:`cache_dir` for later processes.
COMPILE = True
#: Flags of that compilation (``-O1``: the values of CasADi's virtual machine, bit for bit, at
#: the points measured; ``-O2`` compiles 1.5 times longer and runs no faster).
COMPILER_FLAGS = ("-O1", "-fPIC", "-shared")
#: Iteration limit of PWB-NL.
PWB_MAX_ITER = 1000
#: Shortest leg of a PWB-NL segment along the warm start's chord, as a fraction of the chord.
#: Measured on the paper's two worlds and the six bundled ones (see docs/paper.md): at 0.05
#: the bound is active on the paper's narrow passage and IPOPT ends above SLSQP (8.769
#: against 8.735); at 0.03 its objective is below SLSQP's on all eight and it converges on
#: seven (not on parking); at 0.02 it converges on three, at 0.01 on one.
LEG_FRACTION = 0.03
#: IPOPT's statuses that mean converged.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: Statuses after which PWB-NL is solved once more from the last iterate, with a small
#: barrier parameter and the iterate kept where it is (:data:`RESTART_OPTIONS`), for at most
#: :data:`RESTART_MAX_ITER` iterations. Measured from the QP optimum (see docs/paper.md): it
#: converged so on office and slalom (the pipeline's first segment counts) and on parking
#: (the pipeline's problem), where the first solve stopped.
RESTART_ON = (
    "Error_In_Step_Computation",
    "Maximum_Iterations_Exceeded",
    "Restoration_Failed",
    "Search_Direction_Becomes_Too_Small",
)
RESTART_OPTIONS = {"ipopt.mu_init": 1e-6, "ipopt.bound_push": 1e-8, "ipopt.bound_frac": 1e-8}
RESTART_MAX_ITER = 1000


def available() -> bool:
    """Whether CasADi (with its IPOPT) imports."""
    try:
        import casadi
    except ImportError:
        return False
    return bool(casadi.has_nlpsol("ipopt"))


def _run(nlp: dict, x0, bounds: dict, max_iter: int, t0: float, options=None) -> NLSolution:
    import casadi as ca

    opts = {**IPOPT_OPTIONS, "ipopt.max_iter": max_iter, **(options or {})}
    solver = ca.nlpsol("nl", "ipopt", nlp, opts)
    t1 = time.perf_counter()
    out = solver(x0=x0, **bounds)
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    return NLSolution(
        x=np.asarray(out["x"], dtype=float).ravel(),
        status=status,
        converged=status in CONVERGED,
        solver="ipopt",
        iterations=int(stats.get("iter_count", 0)),
        build_time=t1 - t0,
        solve_time=time.perf_counter() - t1,
    )


def ipopt_pwl(start, goal, A: np.ndarray, D: np.ndarray, l0: np.ndarray) -> NLSolution:
    """Shortest polyline ``start, A_k + l_k D_k, goal`` over ``l`` in [0, 1]^K."""
    import casadi as ca

    t0 = time.perf_counter()
    lv = ca.SX.sym("l", len(A))
    x = ca.vertcat(start[0], A[:, 0] + lv * D[:, 0], goal[0])
    y = ca.vertcat(start[1], A[:, 1] + lv * D[:, 1], goal[1])
    nlp = {"x": lv, "f": nlo.polyline_length(ca, x, y)}
    return _run(nlp, l0, {"lbx": 0.0, "ubx": 1.0}, 3000, t0)


def leg_rows(prob, P: np.ndarray, fraction: float) -> tuple[sp.csc_matrix, np.ndarray]:
    """Rows ``G x >= h`` of ``prob``'s vector ``x``: each segment's legs ``a = P1 - P0`` and
    ``b = P2 - P1`` at least ``fraction`` of the chord of ``P`` ``(S, 3, 2)`` long along it."""
    chord = P[:, 2] - P[:, 0]
    length = np.linalg.norm(chord, axis=1)
    e = chord / np.maximum(length, 1e-12)[:, None]
    T = sp.csr_matrix(prob.T)
    idx = 6 * np.arange(prob.n_segments)[:, None] + 2 * np.arange(3)[None, :]  # x of P0, P1, P2
    blocks, consts = [], []
    for j in (0, 1):  # leg a (P1 - P0), leg b (P2 - P1)
        hi, lo = idx[:, j + 1], idx[:, j]
        E = [sp.diags(e[:, k]) for k in (0, 1)]
        blocks.append(sum(E[k] @ (T[hi + k] - T[lo + k]) for k in (0, 1)))
        consts.append(sum(e[:, k] * (prob.t0[hi + k] - prob.t0[lo + k]) for k in (0, 1)))
    h = np.concatenate([fraction * length - c for c in consts])
    return sp.vstack(blocks).tocsc(), h


@functools.lru_cache(maxsize=8)
def segment_functions(lam: float, K2: float, compiled: bool | None = None):
    """The paper's term of one segment as CasADi functions of its control points
    ``z = (x0, y0, x1, y1, x2, y2)`` (see :func:`.nlobjective.pwb_objective`): ``(f, (f,
    gradient), Hessian)``, built once per ``(lam, K^2)`` and shared by every problem.

    ``compiled`` (default :data:`COMPILE`): the three as one C library
    (:func:`compile_functions`) when a C compiler is on the path, else CasADi's virtual
    machine evaluates them; both give the same values."""
    import casadi as ca

    z = ca.SX.sym("z", 6)
    f = nlo.pwb_objective(ca, *[(z[2 * j], z[2 * j + 1]) for j in range(3)], lam, K2)
    H, g = ca.hessian(f, z)
    functions = (
        ca.Function("segment_f", [z], [f]),
        ca.Function("segment_fg", [z], [f, g]),
        ca.Function("segment_h", [z], [ca.densify(H)]),
    )
    if COMPILE if compiled is None else compiled:
        return compile_functions(functions) or functions
    return functions


def c_compiler() -> str | None:
    """The C compiler :func:`compile_functions` runs: ``$CC``, else ``cc`` or ``gcc`` on the
    path; ``None`` when there is none."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        found = shutil.which(name) if name else None
        if found:
            return found
    return None


def cache_dir() -> Path | None:
    """Folder of the compiled libraries of :func:`compile_functions`: ``$HYBRIDPLAN_CACHE_DIR``
    (empty: none, compiled in every process), else ``hybridplan`` in ``$XDG_CACHE_HOME`` or
    ``~/.cache``."""
    given = os.environ.get("HYBRIDPLAN_CACHE_DIR")
    if given is not None:
        return Path(given) if given else None
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "hybridplan"


def compile_functions(functions: tuple) -> tuple | None:
    """CasADi ``functions`` generated as C, compiled into one shared library (``-O1``) and
    loaded back; ``None`` (the caller keeps ``functions``) without a C compiler, when compiling
    or loading fails, or when a compiled function's value at a test point differs from the
    original's. The library is kept in :func:`cache_dir` under a hash of its source, the
    compiler, its flags and CasADi's version, and loaded from there by later processes."""
    import casadi as ca

    cc = c_compiler()
    if cc is None:
        return None
    try:
        with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as folder:
            gen = ca.CodeGenerator("hybridplan_nl.c", {"with_header": False})
            for fn in functions:
                gen.add(fn)
            gen.generate(folder + os.sep)
            source = os.path.join(folder, "hybridplan_nl.c")
            key = hashlib.sha256(
                "\0".join([Path(source).read_text(), cc, *COMPILER_FLAGS, ca.__version__]).encode()
            ).hexdigest()[:24]
            lib = _cached_library(key) or _compiled_library(cc, source, key, folder)
            out = tuple(ca.external(fn.name(), str(lib)) for fn in functions)
        z = np.array([0.0, 0.0, 0.7, 0.2, 1.1, 0.9])
        for fn, ext in zip(functions, out, strict=True):
            for a, b in zip(fn.call([z]), ext.call([z]), strict=True):
                if not np.array_equal(np.asarray(a), np.asarray(b)):
                    return None
    except (OSError, RuntimeError, subprocess.SubprocessError):
        return None
    return out


def _cached_library(key: str) -> Path | None:
    folder = cache_dir()
    lib = folder / f"nl-{key}.so" if folder is not None else None
    return lib if lib is not None and lib.is_file() else None


def _compiled_library(cc: str, source: str, key: str, folder: str) -> Path:
    """The library compiled from ``source`` in ``folder``, moved into :func:`cache_dir` (one
    rename, so that processes compiling at once leave a whole file) where it can be."""
    lib = Path(folder) / "hybridplan_nl.so"
    subprocess.run(
        [cc, *COMPILER_FLAGS, source, "-o", str(lib), "-lm"],
        check=True,
        capture_output=True,
        timeout=120,
    )
    cache = cache_dir()
    if cache is None:
        return lib
    try:
        cache.mkdir(parents=True, exist_ok=True)
        fd, part = tempfile.mkstemp(dir=cache, suffix=".part")
        os.close(fd)
        shutil.copyfile(lib, part)
        os.replace(part, cache / f"nl-{key}.so")
    except OSError:
        return lib
    return cache / f"nl-{key}.so"


def pwb_rows(prob, x0: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
    """All rows of PWB-NL as ``lower <= M x <= upper``: the QP's inequalities, the legs' lower
    bounds (:func:`leg_rows` of ``x0``'s control points, none above the warm start's own leg)
    and the QP's equalities."""
    qp = prob.qp
    G, h = leg_rows(prob, prob.control_points(x0), LEG_FRACTION)
    # a leg of the warm start that is already shorter (a cusp, or a leg pointing backwards
    # along the chord) is bounded by its own value: the warm start stays feasible
    h = np.minimum(h, G @ x0)
    blocks, lo, hi = [sp.csc_matrix(qp.C), G], [qp.l, h], [qp.u, np.full(len(h), np.inf)]
    if qp.n_eq:
        blocks.append(sp.csc_matrix(qp.A))
        lo.append(qp.b)
        hi.append(qp.b)
    return sp.vstack(blocks).tocsc(), np.concatenate(lo), np.concatenate(hi)


def ipopt_pwb(prob, x0: np.ndarray, lam: float, K2: float) -> NLSolution:
    """The paper's ideal PWB objective (``K2 = K^2``) under the rows of ``prob.qp`` and the
    legs' lower bounds (:func:`pwb_rows`), from ``x0``.

    Nothing is differentiated per problem: with ``p = T x + t0`` the control points, the
    gradient is ``T' g(p)`` and the Hessian ``T' blockdiag(H_s(p)) T`` from the segments'
    functions (:func:`segment_functions`), handed to IPOPT as its derivative functions; the
    rows' Jacobian is the constant ``M``."""
    import casadi as ca

    t0 = time.perf_counter()
    n, S = prob.qp.n, prob.n_segments
    seg_f, seg_fg, seg_h = segment_functions(lam, K2)
    M, lo, hi = pwb_rows(prob, x0)
    T, Md = ca.DM(sp.csc_matrix(prob.T)), ca.DM(M)
    x, par = ca.MX.sym("x", n), ca.MX.sym("p", 0)
    sigma, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", M.shape[0])
    Z = ca.reshape(ca.mtimes(T, x) + ca.DM(prob.t0), 6, S)
    fs, gs = seg_fg.map(S)(Z)
    B = ca.diagcat(*ca.horzsplit(seg_h.map(S)(Z), 6))
    g = ca.mtimes(Md, x)
    derivatives = {
        # no gradient function of CasADi's own for the multipliers of the bounds (there are
        # none): it would differentiate the segments' functions again for every problem
        "no_nlp_grad": True,
        "grad_f": ca.Function("grad_f", [x, par], [ca.sum2(fs), ca.mtimes(T.T, ca.vec(gs))]),
        "jac_g": ca.Function("jac_g", [x, par], [g, Md]),
        "hess_lag": ca.Function(
            "hess_lag", [x, par, sigma, lam_g], [sigma * ca.triu(ca.mtimes(T.T, ca.mtimes(B, T)))]
        ),
    }
    nlp = {"x": x, "p": par, "f": ca.sum2(seg_f.map(S)(Z)), "g": ca.densify(g)}

    def objective(v: np.ndarray) -> float:
        return nlo.pwb_objective_points(prob.control_points(v), lam, K2)

    return run_with_restart(nlp, x0, {"lbg": lo, "ubg": hi}, t0, objective, derivatives)


def run_with_restart(
    nlp: dict, z0: np.ndarray, bounds: dict, t0: float, objective, options=None
) -> NLSolution:
    """IPOPT on ``nlp`` from ``z0`` (at most :data:`PWB_MAX_ITER` iterations), solved once more
    from its last iterate with :data:`RESTART_OPTIONS` when it stops with a status of
    :data:`RESTART_ON`; of the two, the converged one or the one of lower ``objective(z)``
    (the paper's objective of a vector) is kept, with both solves' iterations and times."""
    options = options or {}
    sol = _run(nlp, z0, bounds, PWB_MAX_ITER, t0, options=options)
    if sol.converged or sol.status not in RESTART_ON or not np.all(np.isfinite(sol.x)):
        return sol
    again = _run(
        nlp, sol.x, bounds, RESTART_MAX_ITER, time.perf_counter(),
        options={**options, **RESTART_OPTIONS},
    )  # fmt: skip

    def finite(s: NLSolution) -> float:
        f = objective(s.x)
        return f if np.isfinite(f) else np.inf

    keep = again if again.converged or finite(again) <= finite(sol) else sol
    return replace(
        keep,
        iterations=sol.iterations + again.iterations,
        build_time=sol.build_time + again.build_time,
        solve_time=sol.solve_time + again.solve_time,
        restarts=1,
    )
