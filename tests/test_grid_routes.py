"""The grid-route benchmark's own optimum: clearance of pixel centres and 8-connected lengths
against hand-computed values."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

PATH = Path(__file__).resolve().parents[1] / "scripts" / "bench" / "grid_routes.py"


def _bench():
    spec = importlib.util.spec_from_file_location("grid_routes", PATH)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclass looks its module up
    spec.loader.exec_module(mod)
    return mod


def test_clearance_of_centres_is_exact():
    gr = _bench()
    B = np.zeros((9, 9), dtype=bool)
    B[4, 4] = True
    ok = gr.keeps_clearance(B, 0.5)  # side neighbours are 0.5 away: kept; the edge is 0.5 too
    assert ok.sum() == 80 and not ok[4, 4]
    ok = gr.keeps_clearance(B, 0.6)  # side neighbours and edge pixels dropped, diagonals kept
    assert not ok[3, 4] and not ok[4, 3] and ok[3, 3] and not ok[0].any()


def test_eight_connected_optimum_and_no_corner_cutting():
    gr = _bench()
    ok = np.ones((5, 7), dtype=bool)
    G = gr.grid_graph(ok)
    d = dijkstra(G, indices=0)  # from (0, 0)
    assert d[4 * 7 + 6] == pytest.approx(4 * math.sqrt(2) + 2, abs=1e-12)  # octile distance
    ok[1, 1] = False
    d = dijkstra(gr.grid_graph(ok), indices=0)
    # around the blocked pixel: no diagonal step may pass its corner
    assert d[2 * 7 + 2] == pytest.approx(4.0, abs=1e-12)
