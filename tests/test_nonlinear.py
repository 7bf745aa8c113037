"""Tests of hybridplan.smoothing.nonlinear: IPOPT and SLSQP on the paper's PWB-NL / PWL-NL."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.smoothing import nlobjective as nlo
from hybridplan.smoothing.nonlinear import resolve_solver

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("casadi")


def _paper_world():
    sys.path.insert(0, str(ROOT / "scripts"))
    from reproduce_paper import paper_robot

    w = hp.load_world(ROOT / "worlds" / "sparse.yaml")
    return dataclasses.replace(paper_robot(w), objective="paper")


def test_objective_matches_the_curves_formulas():
    rng = np.random.default_rng(0)
    P = rng.normal(size=(30, 3, 2))
    from hybridplan.curves import quad_bezier_length, quad_bezier_max_curvature

    L = quad_bezier_length(P)
    k = quad_bezier_max_curvature(P)
    lam, K2 = 0.5, 400.0
    expect = np.sum((1 - lam) * L + lam * K2 * np.log1p(k**2 / K2))
    assert nlo.pwb_objective_points(P, lam, K2) == pytest.approx(expect, rel=1e-6)


def test_gradient_against_finite_differences():
    import casadi as ca

    rng = np.random.default_rng(1)
    p0 = rng.normal(size=18)
    x = ca.SX.sym("x", 18)
    f = nlo.pwb_objective(ca, *[(x[2 * j :: 6], x[2 * j + 1 :: 6]) for j in range(3)], 0.9, 400.0)
    g = ca.Function("g", [x], [ca.gradient(f, x)])(p0).full().ravel()
    h = 1e-6
    fd = [
        (
            nlo.pwb_objective_points(p0 + h * e, 0.9, 400.0)
            - nlo.pwb_objective_points(p0 - h * e, 0.9, 400.0)
        )
        / (2 * h)
        for e in np.eye(18)
    ]
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("method", ["pwb-nl", "pwl-nl"])
def test_ipopt_keeps_the_constraints_and_beats_the_warm_start(method):
    res = hp.solve(_paper_world(), method=method, route="graph", track=False, curvature_limit=False)
    m = res.metrics
    assert res.ok and m["nl_solver"] == "ipopt"
    if method == "pwb-nl":
        assert m["nl_accepted"] and m["nl_violation"] <= 1e-8
        assert m["nl_objective"] <= m["nl_warm_objective"]
        # the independent geometric check of the path (clearance to the obstacles)
        assert m["min_clearance"] >= 0


def test_slsqp_is_an_option_and_missing_casadi_falls_back(monkeypatch):
    assert resolve_solver("slsqp") == ("slsqp", None)
    import hybridplan.smoothing.nlipopt as nli

    monkeypatch.setattr(nli, "available", lambda: False)
    name, note = resolve_solver("ipopt")
    assert name == "slsqp" and "casadi" in note
    with pytest.raises(hp.HybridPlanError, match="valid"):
        resolve_solver("newton")


def test_option_validates():
    assert hp.Options(nl_solver="IPOPT").nl_solver == "ipopt"
    with pytest.raises(hp.OptionsError):
        hp.Options(nl_solver="snopt")


def test_reproduce_paper_one_world_exits_0(tmp_path, capsys):
    sys.path.insert(0, str(ROOT / "scripts"))
    import reproduce_paper

    rc = reproduce_paper.main(
        ["--world", "sparse", "--repeat", "1", "--no-extra", "--out", str(tmp_path / "f.png")]
    )
    out = capsys.readouterr().out
    assert rc == 0
    assert "Table I" in out and "Differences:" in out and "NLP (ipopt)" in out
    assert "PWB gradient / PWB QP" in out


def test_leg_rows_are_the_legs_along_the_warm_chord():
    from hybridplan.smoothing.nlipopt import leg_rows

    captured = {}
    import hybridplan.smoothing.nonlinear as nl

    orig = nl.solve_pwb_nl

    def spy(prob, warm, **kw):
        captured["prob"], captured["warm"] = prob, warm
        return orig(prob, warm, **kw)

    nl.solve_pwb_nl = spy
    try:
        res = hp.solve(
            _paper_world(), method="pwb-nl", route="graph", track=False, curvature_limit=False
        )
    finally:
        nl.solve_pwb_nl = orig
    prob, warm = captured["prob"], captured["warm"]
    P0 = warm.control_points
    G, h = leg_rows(prob, P0, 0.05)
    x = np.random.default_rng(2).normal(size=prob.qp.n)
    P = prob.control_points(x)
    c = P0[:, 2] - P0[:, 0]
    e = c / np.linalg.norm(c, axis=1)[:, None]
    legs = np.concatenate([((P[:, 1] - P[:, 0]) * e).sum(1), ((P[:, 2] - P[:, 1]) * e).sum(1)])
    assert np.allclose(G @ x - h, legs - 0.05 * np.tile(np.linalg.norm(c, axis=1), 2))
    # the solver's own status says converged on the paper's sparse world
    assert res.metrics["nl_converged"], res.metrics["nl_status"]


def test_segment_functions_gradient_and_hessian_against_finite_differences():
    from hybridplan.smoothing.nlipopt import segment_functions

    seg_f, seg_fg, seg_h = segment_functions(10.0 / 11.0, 400.0)
    rng = np.random.default_rng(3)
    h = 1e-6
    for z in rng.normal(size=(5, 6)):
        f, g = (np.asarray(v, dtype=float).ravel() for v in seg_fg(z))
        assert f[0] == pytest.approx(nlo.pwb_objective_points(z, 10.0 / 11.0, 400.0), rel=1e-12)
        assert float(seg_f(z)) == pytest.approx(f[0], rel=1e-14)
        E = np.eye(6)
        fd = [(float(seg_f(z + h * e)) - float(seg_f(z - h * e))) / (2 * h) for e in E]
        assert np.allclose(g, fd, rtol=1e-5, atol=1e-5)
        H = np.asarray(seg_h(z), dtype=float)

        def grad(v):
            return np.asarray(seg_fg(v)[1], dtype=float).ravel()

        fdH = np.array([(grad(z + h * e) - grad(z - h * e)) / (2 * h) for e in E])
        assert np.allclose(H, H.T) and np.allclose(H, fdH, rtol=1e-4, atol=1e-4)


def test_ipopt_and_slsqp_rows_are_verified_independently(monkeypatch):
    """Both solvers' PWB-NL curves satisfy the QP's rows to 1e-8, checked here from the
    returned control points, and IPOPT's objective is no worse than SLSQP's (paper's sparse
    world)."""
    import hybridplan.smoothing.nonlinear as nl

    orig, seen = nl.solve_pwb_nl, {}

    def spy(prob, warm, **kw):
        curve, info = orig(prob, warm, **kw)
        seen[kw["solver"]] = (prob, curve, info, kw)
        return curve, info

    monkeypatch.setattr(nl, "solve_pwb_nl", spy)
    for solver in ("ipopt", "slsqp"):
        res = hp.solve(
            _paper_world(), method="pwb-nl", route="graph", track=False,
            curvature_limit=False, nl_solver=solver,
        )  # fmt: skip
        assert res.ok and res.metrics["min_clearance"] >= 0
    objective = {}
    for solver, (prob, curve, info, kw) in seen.items():
        assert info["nl_accepted"], (solver, info["nl_status"])
        P = curve.control_points
        x = prob.vector(P)
        assert np.allclose(prob.control_points(x), P, atol=1e-12)  # a C1 curve of the QP
        assert max(prob.qp.residuals(x)) <= 1e-8
        K2 = nlo.curvature_scale(kw["kappa_ref"])
        objective[solver] = nlo.pwb_objective_points(P, kw["lam"], K2)
    assert objective["ipopt"] <= objective["slsqp"]


def test_a_stopped_ipopt_solve_is_started_again_from_its_last_iterate(monkeypatch):
    import hybridplan.smoothing.nlipopt as nli
    from hybridplan.smoothing.nlsolution import NLSolution

    calls = []

    def fake_run(nlp, x0, bounds, max_iter, t0, options=None):
        calls.append((np.array(x0), dict(options or {})))
        first = len(calls) == 1
        return NLSolution(
            x=np.asarray(x0) + 1.0,
            status="Error_In_Step_Computation" if first else "Solve_Succeeded",
            converged=not first,
            solver="ipopt",
            iterations=10 if first else 3,
        )

    captured = {}
    import hybridplan.smoothing.nonlinear as nl

    orig = nl.solve_pwb_nl

    def spy(prob, warm, **kw):
        captured["prob"], captured["x0"] = prob, prob.vector(warm.control_points)
        return orig(prob, warm, **kw)

    monkeypatch.setattr(nl, "solve_pwb_nl", spy)
    hp.solve(_paper_world(), method="pwb-nl", route="graph", track=False, curvature_limit=False)
    monkeypatch.setattr(nli, "_run", fake_run)
    sol = nli.ipopt_pwb(captured["prob"], captured["x0"], 10.0 / 11.0, 400.0)
    assert len(calls) == 2 and sol.restarts == 1 and sol.converged
    assert sol.iterations == 13 and sol.status == "Solve_Succeeded"
    assert np.allclose(calls[1][0], captured["x0"] + 1.0)  # from the first solve's iterate
    assert calls[1][1]["ipopt.mu_init"] == nli.RESTART_OPTIONS["ipopt.mu_init"]


def _vm_segment_functions(lam, K2):
    from hybridplan.smoothing.nlipopt import segment_functions

    return segment_functions(lam, K2, compiled=False)


@pytest.mark.skipif(
    __import__("hybridplan.smoothing.nlipopt", fromlist=["c_compiler"]).c_compiler() is None,
    reason="no C compiler on the path",
)
def test_compiled_segment_functions_give_the_virtual_machines_values(monkeypatch, tmp_path):
    import hybridplan.smoothing.nlipopt as nli

    monkeypatch.setenv("HYBRIDPLAN_CACHE_DIR", str(tmp_path))
    vm = _vm_segment_functions(10.0 / 11.0, 400.0)
    other_vm = _vm_segment_functions(0.5, 100.0)  # another library, the same names inside
    compiled, other = nli.compile_functions(vm), nli.compile_functions(other_vm)
    assert compiled is not None and other is not None
    assert len(list(tmp_path.glob("nl-*.so"))) == 2 and not list(tmp_path.glob("*.part"))
    assert [fn.name() for fn in compiled] == [fn.name() for fn in vm]
    rng = np.random.default_rng(5)
    for z in rng.normal(size=(20, 6)):
        for fns, vms in ((compiled, vm), (other, other_vm)):
            for fn, v in zip(fns, vms, strict=True):
                for a, b in zip(fn.call([z]), v.call([z]), strict=True):
                    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=0)
        assert float(compiled[0](z)) != float(other[0](z))

    def no_compiler(*args, **kwargs):
        raise nli.subprocess.CalledProcessError(1, "cc")

    monkeypatch.setattr(nli.subprocess, "run", no_compiler)
    again = nli.compile_functions(vm)  # from the cache, the compiler not run
    assert again is not None and [fn.name() for fn in again] == [fn.name() for fn in vm]
    third = _vm_segment_functions(0.25, 400.0)  # another source: compiled, and that fails
    assert nli.compile_functions(third) is None


def test_without_a_c_compiler_the_virtual_machine_evaluates(monkeypatch, tmp_path):
    import hybridplan.smoothing.nlipopt as nli

    monkeypatch.setenv("HYBRIDPLAN_CACHE_DIR", str(tmp_path))
    vm = _vm_segment_functions(10.0 / 11.0, 400.0)
    monkeypatch.setattr(nli, "c_compiler", lambda: None)
    assert nli.compile_functions(vm) is None
    monkeypatch.setattr(nli, "c_compiler", lambda: "/nonexistent/cc")
    assert nli.compile_functions(vm) is None  # a compiler that does not run: no library
    assert not list(tmp_path.iterdir())


def test_the_cache_folder_of_compiled_functions(monkeypatch, tmp_path):
    import hybridplan.smoothing.nlipopt as nli

    monkeypatch.setenv("HYBRIDPLAN_CACHE_DIR", str(tmp_path / "c"))
    assert nli.cache_dir() == tmp_path / "c"
    monkeypatch.setenv("HYBRIDPLAN_CACHE_DIR", "")
    assert nli.cache_dir() is None
    monkeypatch.delenv("HYBRIDPLAN_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert nli.cache_dir() == tmp_path / "hybridplan"


def test_ipopt_takes_the_same_iterates_with_either_evaluation(monkeypatch):
    """PWB-NL on the paper's sparse world: the compiled segment functions (where a compiler
    is on the path) and CasADi's virtual machine give the same iterations and result."""
    import hybridplan.smoothing.nlipopt as nli
    import hybridplan.smoothing.nonlinear as nl

    captured = {}
    orig = nl.solve_pwb_nl

    def spy(prob, warm, **kw):
        captured.update(prob=prob, x0=prob.vector(warm.control_points), kw=kw)
        return orig(prob, warm, **kw)

    monkeypatch.setattr(nl, "solve_pwb_nl", spy)
    hp.solve(_paper_world(), method="pwb-nl", route="graph", track=False, curvature_limit=False)
    prob, x0, kw = captured["prob"], captured["x0"], captured["kw"]
    K2 = nlo.curvature_scale(kw["kappa_ref"])
    default = nli.ipopt_pwb(prob, x0, kw["lam"], K2)
    original = nli.segment_functions
    monkeypatch.setattr(nli, "segment_functions", lambda lam, K2: original(lam, K2, compiled=False))
    vm = nli.ipopt_pwb(prob, x0, kw["lam"], K2)
    assert default.converged and vm.converged
    assert default.iterations == vm.iterations and default.status == vm.status
    np.testing.assert_allclose(default.x, vm.x, rtol=0, atol=1e-12)
