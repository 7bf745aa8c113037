"""Cell decompositions and safe polytopes, checked independently with shapely.

For every bundled world, for random worlds (hypothesis over worldgen seeds), for both kinds and
for clearance 0 and ``world.clearance``, the cells must form an exact convex partition of the
decomposed region, with a symmetric adjacency whose shared edges are real segments on both
cells' boundaries, a correct H-representation and, when eroded, the clearance at every point.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import factory
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon, box
from shapely.ops import unary_union

from hybridplan.cells.decomposition import KINDS, Cell, decompose
from hybridplan.cells.polytopes import safe_polytope
from hybridplan.errors import DecompositionError
from hybridplan.geometry import halfspaces, inflate_convex, signed_area
from hybridplan.world.generators import random_world
from hybridplan.world.model import load_world, world_from_dict

REL = 1e-9  # relative area tolerance
TOL = 1e-9  # length tolerance [m]


# --------------------------------------------------------------------------- the oracle


def check_partition(world, dec) -> None:
    """Assert that ``dec`` is an exact convex partition of its region, independently."""
    region = dec.region
    assert region.area > 0
    cells = dec.cells
    polys = [Polygon(c.vertices) for c in cells]
    n = len(cells)
    assert n > 0

    # Each cell: valid, CCW, convex, with one unit-normal row per edge.
    for c, p in zip(cells, polys, strict=True):
        v = c.vertices
        assert c.index == cells.index(c)
        assert p.is_valid and p.area > 0
        assert signed_area(v) > 0, "vertices must be counter-clockwise"
        assert math.isclose(p.convex_hull.area, p.area, rel_tol=REL), "cell is not convex"
        assert c.H.shape == (len(v), 2) and c.b.shape == (len(v),)
        assert len(c.neighbors) == len(v)

    # Union equals the region; areas add up (no overlap).
    union = unary_union(polys)
    scale = max(region.area, 1.0)
    assert union.symmetric_difference(region).area <= REL * scale
    assert math.isclose(sum(p.area for p in polys), region.area, rel_tol=REL, abs_tol=REL)

    # H x <= b at the vertices, equality at each edge's end points, violated just outside.
    for c in cells:
        v = c.vertices
        ok = np.linalg.norm(c.H, axis=1) > 0
        assert np.allclose(np.linalg.norm(c.H[ok], axis=1), 1.0)
        assert np.all(c.H @ v.T <= c.b[:, None] + TOL)
        for k in np.flatnonzero(ok):
            a, bpt = v[k], v[(k + 1) % len(v)]
            assert abs(c.H[k] @ a - c.b[k]) <= TOL and abs(c.H[k] @ bpt - c.b[k]) <= TOL
            mid = 0.5 * (a + bpt)
            outside = mid + 1e-6 * c.H[k]
            inside = mid - 1e-6 * c.H[k]
            assert c.H[k] @ outside - c.b[k] > 0
            assert not c.contains(outside, tol=0.0)
            assert np.all(c.H @ inside <= c.b + TOL)

    # Adjacency: symmetric, each shared edge a segment of positive length on both boundaries.
    adj = set()
    for c in cells:
        for k, j in enumerate(c.neighbors):
            if j < 0:
                continue
            assert 0 <= j < n and j != c.index
            assert c.index in cells[j].neighbors, f"adjacency {c.index}->{j} is not symmetric"
            seg = LineString(c.edge(k))
            assert seg.length > TOL
            for p in (polys[c.index], polys[j]):
                off = seg.difference(p.exterior.buffer(TOL, quad_segs=2))
                assert off.length <= 10 * TOL, "shared edge is not on both boundaries"
            adj.add((min(c.index, j), max(c.index, j)))
    assert set(dec.adjacency) == adj
    assert all(i < j for i, j in dec.adjacency)
    for i, j in dec.adjacency:
        e = dec.shared_edge(i, j)
        assert np.linalg.norm(e[1] - e[0]) > TOL

    # Completeness: any two cells with collinear, overlapping edges (a shared segment of
    # positive length) are adjacent.
    tree = shapely.STRtree(polys)
    for i, p in enumerate(polys):
        for j in tree.query(p, predicate="intersects"):
            if j > i and _share_segment(cells[i].vertices, cells[int(j)].vertices):
                assert (i, int(j)) in adj, f"cells {i} and {j} share an edge but are not adjacent"
    rb = region.boundary.buffer(TOL, quad_segs=2)
    for c in cells:
        for k, j in enumerate(c.neighbors):
            if j < 0:
                seg = LineString(c.edge(k))
                assert seg.difference(rb).length <= 10 * TOL, "free edge inside the region"


def _share_segment(u: np.ndarray, v: np.ndarray, tol: float = 1e-9) -> bool:
    """True when an edge of polygon u and an edge of polygon v are collinear (within tol) and
    overlap over a length > 1e-6."""
    for a, b in zip(u, np.roll(u, -1, axis=0), strict=True):
        d = b - a
        length = float(np.linalg.norm(d))
        if length <= tol:
            continue
        t = d / length
        nrm = np.array([-t[1], t[0]])
        for c, e in zip(v, np.roll(v, -1, axis=0), strict=True):
            if abs(nrm @ (c - a)) > tol or abs(nrm @ (e - a)) > tol:
                continue
            lo, hi = sorted((t @ (c - a), t @ (e - a)))
            if min(hi, length) - max(lo, 0.0) > 1e-6:
                return True
    return False


def check_clearance(world, dec, samples: int = 12) -> None:
    """Every cell vertex, densely sampled point and the cell itself keep >= clearance."""
    r = dec.clearance
    obstacles = unary_union([Polygon(o) for o in world.obstacles]) if world.obstacles else None
    xmin, ymin, xmax, ymax = world.bounds
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, samples, endpoint=False)
    pts = []
    for c in dec.cells:
        v = c.vertices
        w = np.roll(v, -1, axis=0)
        pts.append(v)
        pts.append((v[:, None, :] + t[None, :, None] * (w - v)[:, None, :]).reshape(-1, 2))
        lam = rng.dirichlet(np.ones(len(v)), samples)  # interior points (convex combinations)
        pts.append(lam @ v)
    pts = np.concatenate(pts)
    d_bound = np.min(
        np.column_stack([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]]),
        axis=1,
    )
    assert d_bound.min() >= r - 1e-9
    if obstacles is not None:
        d = shapely.distance(shapely.points(pts), obstacles)
        assert d.min() >= r - 1e-9, f"a cell point is {d.min():.6f} m from an obstacle < {r}"
        d_cells = shapely.distance([Polygon(c.vertices) for c in dec.cells], obstacles)
        assert d_cells.min() >= r - 1e-9


def check_world(world, clearances=None) -> None:
    for r in clearances if clearances is not None else (0.0, world.clearance):
        decs = {}
        for kind in KINDS:
            dec = decompose(world, kind, r)
            assert dec.kind == kind and dec.clearance == r
            check_partition(world, dec)
            if r > 0:
                check_clearance(world, dec)
            else:
                assert dec.region.symmetric_difference(world.free_space).area <= REL * max(
                    1.0, world.free_space.area
                )
            decs[kind] = dec
        assert len(decs["merged"].cells) <= len(decs["triangular"].cells)
        assert decs["merged"].region.equals(decs["triangular"].region)


# --------------------------------------------------------------------------- worlds


@pytest.mark.parametrize(
    "path", factory.BUNDLED + [factory.DATA_DIR / "infeasible_gap.yaml"], ids=lambda p: p.stem
)
def test_bundled_world_partition(path):
    w = load_world(path)
    check_world(w)
    for kind in KINDS:  # start and goal lie in cells of the eroded decomposition
        dec = decompose(w, kind, w.clearance)
        assert dec.locate(w.start.xy) is not None and dec.locate(w.goal.xy) is not None


@pytest.mark.parametrize("deg", [39.375, 45.0, 5.625])
def test_start_in_the_erosion_bulge_is_covered(deg):
    """A start at exactly r from an obstacle corner, in the direction of a vertex of the
    circumscribed 32-gon (inside the conservative inflation), still lies in a safe cell."""
    d = factory.one_square()  # square [4, 6] x [2, 4]
    a = math.radians(deg)
    d["start"] = [6 + 0.2 * math.cos(a) + 1e-9, 4 + 0.2 * math.sin(a) + 1e-9, 0.0]
    w = world_from_dict(d)
    check_world(w, (w.clearance,))
    for kind in KINDS:
        assert decompose(w, kind, w.clearance).locate(w.start.xy) is not None


@pytest.mark.parametrize("name", sorted(factory.ALL))
def test_factory_world_partition(name):
    w = factory.build(factory.ALL[name]())
    check_world(w, (0.0, w.clearance, 0.5))


@settings(
    max_examples=30, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 10), radius=st.sampled_from([0.0, 0.15]))
def test_random_world_partition(seed, n, radius):
    # Obstacles may overlap and stick out of the bounds: merged, clipped, non-convex unions.
    d = random_world(
        seed,
        n_obstacles=n,
        bounds=(0.0, 0.0, 8.0, 6.0),
        size=(0.3, 1.2),
        robot_radius=radius,
        lead=0.5,
    )
    check_world(world_from_dict(d))


def test_unknown_kind_and_empty_region_are_errors():
    w = factory.build(factory.one_square())
    with pytest.raises(DecompositionError, match="valid: triangular, merged"):
        decompose(w, "voronoi")
    with pytest.raises(DecompositionError, match="no free space"):
        decompose(w, "triangular", 10.0)


# --------------------------------------------------------------------------- safe polytopes


def make_cell(vertices, neighbors=None) -> Cell:
    v = np.asarray(vertices, dtype=float)
    H, b = halfspaces(v)
    nb = tuple(neighbors) if neighbors is not None else (-1,) * len(v)
    return Cell(index=0, vertices=v, H=H, b=b, neighbors=nb)


def _dist_point_line(p, a, b) -> float:
    d = b - a
    return abs(d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0])) / np.linalg.norm(d)


@pytest.mark.parametrize("r", [0.0, 0.1, 0.37])
def test_safe_polytope_shifts_every_row_by_r(r):
    cell = make_cell([[0, 0], [4, 0], [5, 3], [1, 4]])
    sp = safe_polytope(cell, r)
    assert np.array_equal(sp.H, cell.H)
    assert np.allclose(cell.b - sp.b, r, atol=1e-15, rtol=0)
    assert not sp.is_empty
    # Every vertex satisfies the shifted rows, and each active row lies at distance r from the
    # original edge line.
    assert np.all(sp.H @ sp.vertices.T <= sp.b[:, None] + 1e-9)
    v = cell.vertices
    for k in range(len(v)):
        on = np.flatnonzero(np.abs(sp.H[k] @ sp.vertices.T - sp.b[k]) < 1e-9)
        assert len(on) >= 2
        for i in on:
            assert math.isclose(
                _dist_point_line(sp.vertices[i], v[k], v[(k + 1) % 4]), r, abs_tol=1e-9
            )


def test_safe_polytope_of_a_square_is_the_inset_square():
    sp = safe_polytope(make_cell([[0, 0], [4, 0], [4, 4], [0, 4]]), 0.5)
    assert Polygon(sp.vertices).equals(box(0.5, 0.5, 3.5, 3.5))


def test_safe_in_and_out_release_exactly_the_entry_and_exit_rows():
    # Neighbours: edge 0 -> cell 7, edge 1 -> none, edge 2 -> cell 9, edge 3 -> cell 7.
    cell = make_cell([[0, 0], [4, 0], [4, 3], [0, 3]], neighbors=(7, -1, 9, 7))
    r = 0.25
    shifted = cell.b - r
    sp_in = safe_polytope(cell, r, entry=7)
    assert np.array_equal(sp_in.b, np.where([True, False, False, True], cell.b, shifted))
    sp_out = safe_polytope(cell, r, exit=9)
    assert np.array_equal(sp_out.b, np.where([False, False, True, False], cell.b, shifted))
    sp_both = safe_polytope(cell, r, entry=7, exit=9)
    assert np.array_equal(sp_both.b, np.where([True, False, True, True], cell.b, shifted))
    assert np.array_equal(safe_polytope(cell, r, entry=-1).b, shifted)
    assert np.array_equal(safe_polytope(cell, r, entry=None, exit=None).b, shifted)
    # The cell's own b is untouched.
    assert np.array_equal(cell.b, halfspaces(cell.vertices)[1])
    # Releasing an edge gives back that edge: the polytope reaches the entry side y = 0.
    assert math.isclose(sp_in.vertices[:, 1].min(), 0.0, abs_tol=1e-12)
    assert math.isclose(sp_in.vertices[:, 0].min(), 0.0, abs_tol=1e-12)


def test_safe_polytope_on_a_real_decomposition():
    w = load_world(factory.WORLDS_DIR / "sparse.yaml")
    dec = decompose(w, "merged")
    for c in dec.cells:
        for j in {n for n in c.neighbors if n >= 0}:
            sp = safe_polytope(c, w.clearance, entry=j)
            released = np.array([n == j for n in c.neighbors])
            assert np.array_equal(sp.b[released], c.b[released])
            assert np.allclose(sp.b[~released], c.b[~released] - w.clearance)


def test_empty_safe_polytope_is_reported_empty():
    tri = np.array([[0.0, 0.0], [6.0, 0.0], [3.0, 0.4]])  # a thin triangle
    p = Polygon(tri)
    inradius = 2 * p.area / p.length
    cell = make_cell(tri)
    assert not safe_polytope(cell, 0.9 * inradius).is_empty
    sp = safe_polytope(cell, 1.1 * inradius)
    assert sp.is_empty and sp.vertices.shape == (0, 2)
    assert safe_polytope(cell, 0.3).is_empty  # a margin r = 0.3 m far above the inradius


# --------------------------------------------------------------------------- CLI


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("hybridplan")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "hybridplan.cli"]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HYBRIDPLAN_DEBUG"}
    return subprocess.run([*_cli(), *args], capture_output=True, text=True, timeout=120, env=env)


@pytest.mark.parametrize(
    "extra", [[], ["--kind", "merged"], ["--eroded"]], ids=["triangular", "merged", "eroded"]
)
def test_cli_decompose_json(extra):
    path = factory.WORLDS_DIR / "narrow_passage.yaml"
    r = run_cli("decompose", str(path), "--json", *extra)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert {"cells", "adjacency", "kind"} <= set(out)
    assert out["kind"] == ("merged" if "merged" in extra else "triangular")
    cells, adjacency = out["cells"], out["adjacency"]
    assert isinstance(cells, list) and cells
    for c in cells:
        assert len(c) >= 3 and all(len(p) == 2 and all(isinstance(x, float) for x in p) for p in c)
    assert all(len(p) == 2 and 0 <= p[0] < p[1] < len(cells) for p in adjacency)
    # The JSON matches the library's decomposition.
    w = load_world(path)
    dec = decompose(w, out["kind"], w.clearance if "--eroded" in extra else 0.0)
    assert len(cells) == len(dec.cells)
    assert [tuple(p) for p in adjacency] == dec.adjacency


def test_cli_decompose_plot(tmp_path):
    for extra in ([], ["--eroded"]):
        png = tmp_path / f"np{len(extra)}.png"
        r = run_cli(
            "decompose", str(factory.WORLDS_DIR / "narrow_passage.yaml"), "--plot", str(png), *extra
        )
        assert r.returncode == 0, r.stderr
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
        assert str(png) in r.stdout


def test_cli_decompose_bad_world_exits_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("bounds: [0, 0, 1, 1]\n")
    r = run_cli("decompose", str(bad), "--json")
    assert r.returncode == 2 and r.stdout == "" and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "'start'" in r.stderr


# --------------------------------------------------------------------------- map-sized regions


def _street_world(tmp_path, n: int = 480):
    """A generated street map (1 m pixels) as a map world, start and goal at the most open
    free pixels of two quadrants."""
    from scipy.ndimage import distance_transform_edt

    from hybridplan.world.mapgen import street_image
    from hybridplan.world.maps import write_map

    img = street_image(n, n, seed=4)
    write_map(tmp_path / "map.yaml", img, 1.0)
    dt = distance_transform_edt(img == 254)
    poses = []
    for r0, c0 in ((0, 0), (n // 2, n // 2)):
        sub = dt[r0 : r0 + n // 2, c0 : c0 + n // 2]
        r, c = np.unravel_index(int(np.argmax(sub)), sub.shape)
        poses.append([float(c0 + c) + 0.5, float(n - 1 - r0 - r) + 0.5])
    (tmp_path / "world.yaml").write_text(
        f"map: map.yaml\nstart: {poses[0]}\ngoal: {poses[1]}\nrobot: {{radius: 0.3}}\n"
        "safety_margin: 0.1\n"
    )
    return load_world(tmp_path / "world.yaml")


def test_map_world_partition_keeps_the_clearance_from_every_blocked_pixel(tmp_path):
    from hybridplan.world.gridpoly import pixel_rectangles

    w = _street_world(tmp_path)
    r = w.clearance
    dec = decompose(w, "merged", r)
    assert shapely.get_num_coordinates(dec.region) > 2000  # triangulated in strips
    # an exact partition of the eroded free space, with a symmetric adjacency
    cells = np.array([Polygon(c.vertices) for c in dec.cells], dtype=object)
    assert shapely.area(cells).sum() == pytest.approx(dec.region.area, rel=1e-9)
    assert shapely.union_all(cells).symmetric_difference(dec.region).area < REL * dec.region.area
    for c in dec.cells:
        assert all(c.index in dec.cells[j].neighbors for j in c.neighbors if j >= 0)
    # the same point set as the free space eroded from the convex pieces one by one
    grown = shapely.union_all([Polygon(inflate_convex(v, r)) for v in w.obstacles])
    want = box(r, r, w.bounds[2] - r, w.bounds[3] - r).difference(grown)
    assert dec.region.symmetric_difference(want).area < REL * want.area
    # against the grid itself: the blocked pixel squares, exactly
    h = w.grid.blocked.shape[0]
    k = pixel_rectangles(w.grid.blocked)
    squares = shapely.box(k[:, 2], h - 1 - k[:, 1], k[:, 3], h - k[:, 0])  # 1 m pixels at 0, 0
    near = shapely.STRtree(squares).query(cells, predicate="dwithin", distance=r - 1e-9)
    assert near.shape[1] == 0, "a cell comes closer than the clearance to a blocked pixel"
    assert dec.locate(w.start.xy) is not None and dec.locate(w.goal.xy) is not None


def test_union_of_overlapping_is_the_union():
    from hybridplan.cells.decomposition import UNITE_ALL_BELOW, union_of_overlapping

    rng = np.random.default_rng(3)
    centres = rng.uniform(0, 80, (400, 2))
    polys = shapely.buffer(shapely.points(centres), rng.uniform(0.3, 2.0, 400), quad_segs=3)
    assert len(polys) >= UNITE_ALL_BELOW
    # few polygons: shapely's union itself, to the byte
    few = polys[: UNITE_ALL_BELOW - 1]
    assert shapely.to_wkb(union_of_overlapping(few)) == shapely.to_wkb(shapely.union_all(few))
    got = union_of_overlapping(polys)
    want = shapely.union_all(polys)
    assert got.is_valid and got.geom_type == "MultiPolygon"
    assert got.symmetric_difference(want).area < 1e-12 * want.area
    assert len(got.geoms) == len(want.geoms)
    # a polygon that meets no other is kept as it is
    alone = [
        i for i in range(len(polys)) if not shapely.intersects(polys[i], np.delete(polys, i)).any()
    ]
    assert alone
    kept = {shapely.to_wkb(g) for g in got.geoms}
    assert all(shapely.to_wkb(polys[i]) in kept for i in alone)
    assert union_of_overlapping(np.zeros(0, dtype=object)).is_empty


def test_slivers_through_one_key_twice_are_dropped_and_the_merge_stays_fast():
    from hybridplan.cells.decomposition import without_slivers
    from hybridplan.cells.merge import _mesh, merge_convex

    top = np.array([1.0, 1.0 + 1e-14])  # the corner (1, 1) as GEOS may round it once more
    t1 = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    t2 = np.array([[0.0, 0.0], top, [0.0, 1.0]])
    sliver = np.array([[0.0, 0.0], [1.0, 1.0], top])
    tris = [t1, sliver, t2]
    assert _mesh(tris) is None  # a directed edge twice (as keys): the list merge would run
    kept = without_slivers(tris)
    assert len(kept) == 2 and kept[0] is t1 and kept[1] is t2
    assert _mesh(kept) is not None
    (cell,) = merge_convex(kept)
    assert Polygon(cell).area == pytest.approx(1.0)
    assert without_slivers([t1, t2]) == [t1, t2] and without_slivers([]) == []
