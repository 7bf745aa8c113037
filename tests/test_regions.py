"""Safe convex regions along a route, and the curvature restriction."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from factory import BUNDLED, ROOT
from oracle import assert_safe
from shapely.geometry import Polygon, box

from hybridplan import load_world, solve
from hybridplan.cells.decomposition import decompose
from hybridplan.geometry import clip_convex
from hybridplan.routing.graph import graph_route
from hybridplan.smoothing.corridor import make_corridor
from hybridplan.smoothing.pwl import solve_pwl
from hybridplan.smoothing.regions import region_corridor


def _regions(world):
    dec = decompose(world, "merged", world.clearance)
    cells, _ = graph_route(
        dec, world.start.xy, world.goal.xy, dec.locate(world.start.xy), dec.locate(world.goal.xy)
    )
    _, poly, _ = solve_pwl(make_corridor(dec, cells), world.start.xy, world.goal.xy)
    return region_corridor(world, poly.points, world.clearance, heading_length=0.5)


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_regions_are_safe_convex_and_chained(path):
    w = load_world(path)
    cor, ends, _ = _regions(w)
    big = 1e4 * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    polys = []
    for H, b in zip(cor.H, cor.b_in, strict=True):
        v = clip_convex(big, H, b)
        assert len(v) >= 3
        P = Polygon(v)
        polys.append(P)
        # independent check: dense samples of the region's boundary and interior keep r
        bnd = np.asarray(P.exterior.coords)
        t = np.linspace(0, 1, 40)[:, None]
        samples = np.concatenate([a + t * (c - a) for a, c in zip(bnd[:-1], bnd[1:], strict=True)])
        inner = shapely.contains_xy(box(*w.bounds), samples)
        assert inner.all()
        d = shapely.distance(shapely.points(samples), w.obstacle_region)
        d = np.minimum(d, shapely.distance(shapely.points(samples), box(*w.bounds).exterior))
        assert d.min() >= w.clearance - 1e-7
    for A, B in zip(polys[:-1], polys[1:], strict=True):
        assert A.buffer(1e-9).intersects(B)
    assert polys[0].buffer(1e-9).contains(shapely.Point(w.start.xy))
    assert polys[-1].buffer(1e-9).contains(shapely.Point(w.goal.xy))


def test_curvature_limit_holds_where_reported():
    """Where the restriction reports success, dense sampling confirms kappa <= kappa_max."""
    path = ROOT / "worlds" / "sparse.yaml"
    import dataclasses

    # the paper's objective: sparse's plain path then peaks at 4.7 1/m (limit 2.0), so the
    # restriction must act (with the smoothness term the plain path is already within it)
    w = dataclasses.replace(load_world(path), objective="paper")
    res = solve(w, route="graph", track=False, curvature_limit=True)
    assert res.status == "ok", res.message
    assert res.metrics.get("curvature_limited") is True, res.metrics.get("curvature_blocked_at")
    assert_safe(path, res.curve, kappa_max=w.robot.kappa_max, spacing=0.001)
