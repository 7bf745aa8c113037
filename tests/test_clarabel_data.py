"""Clarabel's matrices assembled from the blocks' arrays: the same arrays as scipy's own
``triu`` and ``vstack`` of the blocks (the reference written here)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from factory import bundled

import hybridplan as hp
import hybridplan.smoothing.backends as backends
import hybridplan.smoothing.qp as qp


def _reference(prob):
    fin_u, fin_l = np.isfinite(prob.u), np.isfinite(prob.l)
    C = sp.csr_matrix(prob.C)
    blocks = [prob.A, C[fin_u], -C[fin_l]] + ([-prob.K] if prob.n_cones else [])
    return sp.triu(sp.csc_matrix(prob.P)).tocsc(), sp.vstack(blocks).tocsc()


def _same(X, Y) -> bool:
    return (
        X.format == Y.format == "csc"
        and X.shape == Y.shape
        and np.array_equal(X.indptr, Y.indptr)
        and np.array_equal(X.indices, Y.indices)
        and np.array_equal(X.data, Y.data)
    )


def _programs(monkeypatch, paths, **kw):
    seen = []
    solve = backends.clarabel_solve

    def keep(prob, *a, **k):
        seen.append(prob)
        return solve(prob, *a, **k)

    monkeypatch.setattr(backends, "clarabel_solve", keep)
    monkeypatch.setattr(qp, "clarabel_solve", keep)  # its own name for the full solve
    for p in paths:
        hp.solve(hp.load_world(p), track=False, **kw)
    return seen


@pytest.mark.parametrize("degree", [2, 3])
def test_clarabel_data_equals_scipys_stack(monkeypatch, degree):
    """On the curvature programs of three bundled worlds (both degrees; office's footprint-free
    corridors and parking's), array for array; and the scipy path for a dense block."""
    programs = _programs(monkeypatch, bundled("office", "parking", "slalom"), degree=degree)
    assert len(programs) >= 5
    for prob in programs:
        P, A = backends.clarabel_data(prob)
        P_ref, A_ref = _reference(prob)
        assert _same(P, P_ref) and _same(A, A_ref)
        assert A.shape[0] == int(np.isfinite(prob.u).sum() + np.isfinite(prob.l).sum()) + (
            prob.K.shape[0] if prob.n_cones else 0
        )
    from dataclasses import replace

    dense = replace(programs[0], C=programs[0].C.toarray())  # not sparse: scipy's own calls
    P, A = backends.clarabel_data(dense)
    P_ref, A_ref = _reference(dense)
    assert _same(P, P_ref) and _same(A, A_ref)
