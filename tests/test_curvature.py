"""Curvature the robot can drive, checked by dense sampling; and how the paths are driven."""

from __future__ import annotations

import numpy as np
import pytest
from factory import BUNDLED, ROOT

from hybridplan import load_world, solve
from hybridplan.verify import check_path


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_bounded_curvature_on_bundled_worlds(path):
    w = load_world(path)
    res = solve(w, route="graph", track=False)
    assert res.status == "ok", res.message
    s = np.linspace(0.0, res.curve.s_max, 100 * res.curve.n_segments + 1)
    s = np.concatenate(
        [s, np.arange(res.curve.n_segments + 1) - 1e-9, np.arange(res.curve.n_segments) + 1e-9]
    )
    k = np.abs(res.curve.curvature(np.clip(s, 0, res.curve.s_max)))
    assert np.nanmax(k) <= w.robot.kappa_max * (1 + 1e-6), res.metrics.get("curvature_blocked_at")
    chk = check_path(w, res.curve, spacing=0.005)
    assert chk["clearance_ok"] and chk["c0"] < 1e-7 and chk["c1"] < 1e-6


def test_narrow_passage_pwb_driven_closer_than_pwl():
    """With a 0.5 m look-ahead the PWB path is tracked clearly better than the PWL path and
    the driven footprint stays clear of the obstacles."""
    w = load_world(ROOT / "worlds" / "narrow_passage.yaml")
    pwb = solve(w, method="pwb", route="graph", lookahead_distance=0.5)
    pwl = solve(w, method="pwl", route="graph", lookahead_distance=0.5)
    assert pwb.ok and pwl.ok
    assert pwb.metrics["reached_goal"] and pwl.metrics["reached_goal"]
    assert pwb.metrics["max_deviation"] < 0.7 * pwl.metrics["max_deviation"]
    assert pwb.metrics["max_deviation"] < w.safety_margin
    assert pwb.metrics["min_footprint_clearance"] > 0.0
