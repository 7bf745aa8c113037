"""Map worlds: ROS map_server maps in, conservative obstacles, paths checked against the grid.

The tests draw their own maps (PGM written here, PNG through Pillow) and check the library with
small checkers of their own: point-in-convex-polygon by half-planes, brute-force distances to
every blocked pixel square.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridplan.cli import main
from hybridplan.errors import WorldError
from hybridplan.world.gridpoly import grid_obstacles
from hybridplan.world.maps import OccupancyGrid, load_map
from hybridplan.world.model import load_world

RES = 0.1
FREE, UNKNOWN, OCC = 254, 205, 0


# --------------------------------------------------------------------------- drawing maps


def write_pgm(path, img, ascii_=False, maxval=255):
    img = np.asarray(img)
    h, w = img.shape
    if ascii_:
        body = "\n".join(" ".join(str(int(v)) for v in row) for row in img)
        path.write_text(f"P2\n# drawn by a test\n{w} {h}\n{maxval}\n{body}\n")
    else:
        path.write_bytes(
            f"P5\n# drawn by a test\n{w} {h}\n{maxval}\n".encode() + img.astype(np.uint8).tobytes()
        )
    return path


def write_png(path, img, alpha=None):
    from PIL import Image

    a = np.asarray(img, dtype=np.uint8)
    if alpha is not None:
        a = np.dstack([a, a, a, np.asarray(alpha, dtype=np.uint8)])
        Image.fromarray(a, "RGBA").save(path)
    else:
        Image.fromarray(a, "L").save(path)
    return path


def write_yaml(path, image=None, **over):
    d = {
        "image": image,
        "resolution": RES,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    d.update(over)
    lines = [f"{k}: {v}" for k, v in d.items() if v is not None]
    path.write_text("\n".join(lines) + "\n")
    return path


def room(h=40, w=60, seed=0):
    """A walled room with a shelf, a grey unknown block, a slanted wall and specks."""
    rng = np.random.default_rng(seed)
    img = np.full((h, w), FREE, dtype=np.uint8)
    img[:2], img[-2:], img[:, :2], img[:, -2:] = OCC, OCC, OCC, OCC
    img[8:30, 20:24] = OCC
    img[5:15, 40:50] = UNKNOWN
    for k in range(15):
        img[25 + k // 3, 35 + k] = OCC
    r, c = rng.integers(3, h - 3, 12), rng.integers(3, w - 3, 12)
    img[r, c] = OCC
    return img


def map_world(tmp_path, img=None, world_extra="", **yaml_over):
    img = room() if img is None else img
    write_pgm(tmp_path / "m.pgm", img)
    yaml_over.setdefault("image", "m.pgm")
    write_yaml(tmp_path / "m.yaml", **yaml_over)
    w = tmp_path / "w.yaml"
    w.write_text(
        "map: m.yaml\nstart: [0.8, 0.8, 0.0]\ngoal: [5.2, 3.4]\nrobot: {radius: 0.1}\n"
        "safety_margin: 0.05\n" + world_extra
    )
    return w


# --------------------------------------------------------------------------- checkers


def squares_covered(pieces, blocked, origin, res, k=4):
    """True per blocked pixel when k x k points spread over its square (corners included, pulled
    in by 1e-9 m) all lie in some convex piece (half-plane test, no shapely)."""
    h = blocked.shape[0]
    rr, cc = np.nonzero(blocked)
    t = np.linspace(1e-9, res - 1e-9, k)
    ox, oy = np.meshgrid(t, t)
    pts = np.stack(
        [
            origin[0] + cc[:, None] * res + ox.ravel()[None],
            origin[1] + (h - 1 - rr[:, None]) * res + oy.ravel()[None],
        ],
        axis=-1,
    ).reshape(-1, 2)
    inside = np.zeros(len(pts), dtype=bool)
    for v in pieces:
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0][None] * (pts[:, 1:2] - v[:, 1][None]) - e[:, 1][None] * (
            pts[:, 0:1] - v[:, 0][None]
        )
        inside |= np.all(cross >= -1e-12, axis=1)
    return inside.reshape(len(rr), -1).all(axis=1)


def brute_distance(points, blocked, origin, res):
    """Distance from each point to the nearest blocked square, over every blocked pixel."""
    h = blocked.shape[0]
    rr, cc = np.nonzero(blocked)
    x0 = origin[0] + cc * res
    y0 = origin[1] + (h - 1 - rr) * res
    out = []
    for px, py in np.asarray(points).reshape(-1, 2):
        dx = np.maximum(np.maximum(x0 - px, px - x0 - res), 0)
        dy = np.maximum(np.maximum(y0 - py, py - y0 - res), 0)
        out.append(np.hypot(dx, dy).min())
    return np.array(out)


# --------------------------------------------------------------------------- reading maps


def test_trinary_pgm_p5_and_p2_and_png_agree(tmp_path):
    img = room()
    write_pgm(tmp_path / "a.pgm", img)
    write_pgm(tmp_path / "b.pgm", img, ascii_=True)
    write_png(tmp_path / "c.png", img)
    grids = []
    for name in ("a.pgm", "b.pgm", "c.png"):
        write_yaml(tmp_path / f"{name}.yaml", name)
        grids.append(load_map(tmp_path / f"{name}.yaml"))
    for g in grids:
        np.testing.assert_array_equal(g.blocked, img != FREE)
        np.testing.assert_array_equal(g.unknown, img == UNKNOWN)
    free = load_map(tmp_path / "a.pgm.yaml", unknown="free")
    np.testing.assert_array_equal(free.blocked, img == OCC)


def test_modes_and_negate(tmp_path):
    # grey values 0, 50, 100, 128, 205, 230, 254, 255
    vals = np.array([[0, 50, 100, 128, 205, 230, 254, 255]], dtype=np.uint8)
    write_pgm(tmp_path / "v.pgm", vals)
    occ = 1 - vals[0] / 255.0  # map_server's occupancy of each value
    for mode in ("trinary", "scale"):
        write_yaml(tmp_path / f"{mode}.yaml", "v.pgm", mode=mode)
        g = load_map(tmp_path / f"{mode}.yaml")
        np.testing.assert_array_equal(g.unknown[0], (occ < 0.65) & (occ >= 0.196))
        np.testing.assert_array_equal(g.blocked[0], occ >= 0.196)
    write_yaml(tmp_path / "neg.yaml", "v.pgm", negate=1)
    g = load_map(tmp_path / "neg.yaml", unknown="free")
    np.testing.assert_array_equal(g.blocked[0], vals[0] / 255.0 >= 0.65)
    # raw: the value is the occupancy in percent; above 100 unknown
    write_yaml(tmp_path / "raw.yaml", "v.pgm", mode="raw")
    g = load_map(tmp_path / "raw.yaml", unknown="free")
    np.testing.assert_array_equal(
        g.blocked[0], [False, False, True, False, False, False, False, False]
    )
    np.testing.assert_array_equal(g.unknown[0], [False, True, False, True, True, True, True, True])


def test_scale_mode_alpha_is_unknown(tmp_path):
    img = np.full((3, 4), FREE, dtype=np.uint8)
    alpha = np.full((3, 4), 255, dtype=np.uint8)
    alpha[1, 2] = 0
    write_png(tmp_path / "a.png", img, alpha)
    write_yaml(tmp_path / "s.yaml", "a.png", mode="scale")
    g = load_map(tmp_path / "s.yaml")
    assert g.unknown.sum() == 1 and g.unknown[1, 2] and g.blocked[1, 2]
    write_yaml(tmp_path / "t.yaml", "a.png", mode="trinary")
    assert not load_map(tmp_path / "t.yaml").blocked.any()


# --------------------------------------------------------------------------- polygons


@pytest.mark.parametrize("seed", range(4))
def test_polygons_cover_every_blocked_square_with_bounded_growth(seed):
    rng = np.random.default_rng(seed)
    h, w = 50, 70
    B = rng.random((h, w)) < 0.02  # specks
    B[10:14, 5:60] = True  # a wall
    for k in range(40):  # a slanted wall, slope 0.4
        B[20 + int(0.4 * k) : 23 + int(0.4 * k), 10 + k] = True
    B[30:45, 30:50] |= rng.random((15, 20)) < 0.7  # a ragged blob
    grid = OccupancyGrid(B, 0.05, (-1.0, 2.0))
    pieces, region = grid_obstacles(grid, max_growth=1.5)
    assert squares_covered(pieces, B, grid.origin, 0.05).all()
    # growth: points spread along every piece edge lie within 1.5 pixels of a blocked square
    edge_pts = np.concatenate(
        [
            v + t * (np.roll(v, -1, axis=0) - v)
            for v in pieces
            for t in np.linspace(0, 1, 7)[:, None, None]
        ]
    ).reshape(-1, 2)
    d = brute_distance(edge_pts, B, grid.origin, 0.05)
    assert d.max() <= 1.5 * 0.05 + 1e-9
    # convex pieces with disjoint interiors
    areas = [
        0.5 * abs(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
        for v in pieces
    ]
    assert sum(areas) == pytest.approx(region.area, rel=1e-9)
    # and far fewer pieces than blocked pixels
    assert len(pieces) < 0.5 * B.sum()


def test_straight_slanted_wall_becomes_few_pieces():
    B = np.zeros((120, 320), dtype=bool)
    for k in range(300):
        B[10 + int(k * 0.37) : 14 + int(k * 0.37), 10 + k] = True
    pieces, _ = grid_obstacles(OccupancyGrid(B, 0.03, (0.0, 0.0)))
    assert len(pieces) <= 12  # a 300-pixel digital line: a handful, not one per step
    assert squares_covered(pieces, B, (0.0, 0.0), 0.03).all()


def test_specks_stay_obstacles(tmp_path):
    img = np.full((30, 30), FREE, dtype=np.uint8)
    img[10, 10] = OCC
    img[20, 5:7] = OCC
    write_pgm(tmp_path / "m.pgm", img)
    write_yaml(tmp_path / "m.yaml", "m.pgm")
    g = load_map(tmp_path / "m.yaml")
    pieces, _ = grid_obstacles(g)
    assert len(pieces) == 2
    assert squares_covered(pieces, g.blocked, g.origin, RES).all()


# --------------------------------------------------------------------------- distances


@pytest.mark.parametrize("seed", range(3))
def test_grid_distance_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    B = rng.random((30, 40)) < 0.03
    B[5, 5:25] = True
    grid = OccupancyGrid(B, 0.1, (1.0, -2.0))
    pts = np.column_stack([rng.uniform(1.0, 5.0, 300), rng.uniform(-2.0, 1.0, 300)])
    free_pts = pts[~B[grid.pixel_of(pts)]]
    d, k = grid.min_distance(free_pts)
    ref = brute_distance(free_pts, B, grid.origin, 0.1)
    assert d == pytest.approx(ref.min(), abs=1e-12)
    assert ref[k] == pytest.approx(ref.min(), abs=1e-12)
    for near in (0.05, 0.2, 1.0):  # the windowed search, exact or handing over
        assert grid.min_distance(free_pts, near=near)[0] == pytest.approx(ref.min(), abs=1e-12)
    for p, r in zip(free_pts[:40], ref[:40], strict=True):
        assert grid.min_distance(p[None])[0] == pytest.approx(r, abs=1e-12)
        near = grid.near_blocked(p, 0.3)
        assert near == pytest.approx(r, abs=1e-12) if r <= 0.3 else near == math.inf


@pytest.mark.parametrize("seed", range(3))
def test_windowed_distance_of_dense_path_points(seed):
    """Points of a path (many to a pixel, the checks' samples): the windowed search, which
    skips the pixel pairs that cannot hold the minimum, gives the brute-force minimum and a
    point that holds it."""
    rng = np.random.default_rng(seed)
    B = rng.random((40, 60)) < 0.05
    grid = OccupancyGrid(B, 0.1, (0.5, 0.25))
    t = np.linspace(0.0, 1.0, 800)[:, None]
    pts = np.array([0.8, 0.6]) + t * np.array([5.0, 3.0]) + 0.3 * np.sin(7 * t)
    free_pts = pts[~B[grid.pixel_of(pts)]]
    ref = brute_distance(free_pts, B, grid.origin, 0.1)
    for near in (0.15, 0.3, 0.6):
        d, k = grid.min_distance(free_pts, near=near)
        assert d == pytest.approx(ref.min(), abs=1e-12)
        assert ref[k] == pytest.approx(ref.min(), abs=1e-12)


# --------------------------------------------------------------------------- map worlds


def test_map_world_solves_and_verifies_against_its_grid(tmp_path):
    import hybridplan as hp
    from hybridplan.evaluation.verify import check_path, sample_density

    world = load_world(map_world(tmp_path))
    assert world.grid is not None and world.bounds == (0.0, 0.0, 6.0, 4.0)
    # the goal sits in a tight corner of this small room: no path within the curvature
    # limit exists there (the gear route finds none either), and the map is what is tested
    res = hp.solve(world, route="graph", track=False, curvature_limit=False)
    assert res.ok, res.message
    pts = res.curve.sample(sample_density(res.curve))  # the check's own samples
    ref = brute_distance(pts, world.grid.blocked, world.grid.origin, RES)
    xmin, ymin, xmax, ymax = world.bounds
    ref = np.minimum(
        ref, np.min([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]], 0)
    )
    assert ref.min() >= world.clearance - 1e-6
    chk = check_path(world, res.curve)
    assert chk["clearance_ok"]
    assert chk["min_clearance"] == pytest.approx(ref.min(), abs=1e-12)


def test_bounds_crop_the_map(tmp_path):
    w = map_world(tmp_path, world_extra="bounds: [0.5, 0.5, 5.5, 3.6]\n")
    world = load_world(w)
    assert world.bounds == (0.5, 0.5, 5.5, 3.6)
    for v in world.obstacles:
        assert v[:, 0].min() >= 0.5 - 1e-9 and v[:, 1].max() <= 3.6 + 1e-9
    assert world.grid.extent[0] <= 0.5 and world.grid.extent[2] >= 5.5


def test_unknown_free_opens_the_grey_block(tmp_path):
    blocked = load_world(map_world(tmp_path))
    free = load_world(map_world(tmp_path, world_extra="unknown: free\n"))
    assert free.grid.blocked.sum() == blocked.grid.blocked.sum() - blocked.grid.unknown.sum() > 0
    assert free.obstacle_region.area < blocked.obstacle_region.area


BAD = [
    ("image missing", {"image": "nope.pgm"}, "image", ""),
    ("not an image", {"image": "junk.png"}, "not an image", ""),
    ("resolution 0", {"resolution": 0}, "resolution", ""),
    ("resolution NaN", {"resolution": ".nan"}, "resolution", ""),
    ("origin NaN", {"origin": "[0.0, .nan, 0.0]"}, "origin", ""),
    ("origin yaw", {"origin": "[0.0, 0.0, 0.3]"}, "origin", ""),
    ("occupied_thresh > 1", {"occupied_thresh": 1.5}, "occupied_thresh", ""),
    ("free_thresh < 0", {"free_thresh": -0.1}, "free_thresh", ""),
    ("free >= occupied", {"free_thresh": 0.7}, "free_thresh", ""),
    ("unknown mode", {"mode": "fuzzy"}, "mode", ""),
    ("huge image", {"image": "huge.pgm"}, "above the limit", ""),
    ("resolution missing", {"resolution": None}, "resolution", ""),
    ("map and obstacles", {}, "obstacles", "obstacles: [[[1, 1], [2, 1], [2, 2]]]\n"),
    ("unknown value", {}, "unknown", "unknown: maybe\n"),
]


def _bad(tmp_path, over, extra):
    (tmp_path / "junk.png").write_text("this is not a picture\n")
    (tmp_path / "huge.pgm").write_bytes(b"P5\n20000 20000\n255\n\x00")
    return map_world(tmp_path, world_extra=extra, **over)


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_maps_are_refused(tmp_path, case, capsys):
    _, over, what, extra = case
    w = _bad(tmp_path, over, extra)
    with pytest.raises(WorldError, match=what) as info:
        load_world(w)
    msg = str(info.value)
    assert str(tmp_path) in msg  # the file is named
    out = tmp_path / "out"
    assert main(["solve", str(w), "--out", str(out), "--route", "graph"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hybridplan: error: ") and what in err[0]
    assert not out.exists()


@pytest.mark.parametrize(
    "pose, what",
    [
        ("[2.15, 2.0]", "occupied pixel"),
        ("[4.5, 3.0]", "unknown pixel"),
        ("[2.45, 2.0]", "closer than"),
    ],
)
def test_start_on_or_near_a_blocked_pixel_is_refused(tmp_path, pose, what):
    w = map_world(tmp_path)
    w.write_text(w.read_text().replace("start: [0.8, 0.8, 0.0]", f"start: {pose}"))
    with pytest.raises(WorldError, match=what) as info:
        load_world(w)
    assert "'start'" in str(info.value) and str(w) in str(info.value)


def test_decompose_plot_draws_the_map(tmp_path):
    w = map_world(tmp_path)
    png = tmp_path / "dec.png"
    assert main(["decompose", str(w), "--kind", "merged", "--eroded", "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_sweep_runs_a_map_world(tmp_path, monkeypatch):
    from hybridplan.sweeps.sweep import run_sweep

    sub = tmp_path / "worlds"
    sub.mkdir()
    map_world(sub)
    suite = tmp_path / "suite.yaml"
    suite.write_text(
        "name: maps\nworlds:\n  - file: worlds/w.yaml\nmethods: [pwb]\n"
        "grid:\n  route: graph\n  track: false\n  curvature_limit: false\n"
    )
    monkeypatch.chdir(tmp_path.parent)  # the map is found from the world file, not the cwd
    assert run_sweep(suite, tmp_path / "out", workers=1, progress=False) == 0
    rows = (tmp_path / "out" / "rows.jsonl").read_text().strip().splitlines()
    assert len(rows) == 1 and '"ok"' in rows[0]


def test_sixteen_bit_pgm(tmp_path):
    img = np.array([[0, 30000, 65535]], dtype=">u2")
    (tmp_path / "d.pgm").write_bytes(b"P5\n3 1\n65535\n" + img.tobytes())
    write_yaml(tmp_path / "d.yaml", "d.pgm")
    g = load_map(tmp_path / "d.yaml")
    # occ = 1 - v / 65535: 1.0 occupied, 0.54 unknown, 0.0 free
    np.testing.assert_array_equal(g.blocked[0], [True, True, False])
    np.testing.assert_array_equal(g.unknown[0], [False, True, False])


def test_truncated_pgm_is_refused(tmp_path):
    (tmp_path / "t.pgm").write_bytes(b"P5\n10 10\n255\n" + bytes(50))
    write_yaml(tmp_path / "t.yaml", "t.pgm")
    with pytest.raises(WorldError, match="truncated"):
        load_map(tmp_path / "t.yaml")


# --------------------------------------------------------------------------- simplification


def _simplify_reference(xy, ring, max_growth):
    """``simplify_outward`` as it was before finished rings were set aside: every round over
    every ring (the reference for the faster loop)."""
    from hybridplan.world.gridpoly import _MAX_ROUNDS, _chord_growth, _ring_links

    xy0 = np.asarray(xy, dtype=float)
    ring = np.asarray(ring)
    _, _, first0, size0 = _ring_links(ring)
    o = np.arange(len(xy0))
    for _ in range(_MAX_ROUNDS):
        xy = xy0[o]
        n = len(o)
        nxt, prv, _, size = _ring_links(ring)
        p, a, b = xy[prv], xy, xy[nxt]
        cross = (a[:, 0] - p[:, 0]) * (b[:, 1] - a[:, 1]) - (a[:, 1] - p[:, 1]) * (
            b[:, 0] - a[:, 0]
        )
        L = np.hypot(b[:, 0] - p[:, 0], b[:, 1] - p[:, 1])
        cand = np.nonzero((cross <= 0) & (size > 3) & (L > 0))[0]
        if len(cand) == 0:
            break
        cost = np.full(n, np.inf)
        cost[cand] = _chord_growth(xy0, first0, size0, o[prv[cand]], o[nxt[cand]], p[cand], b[cand])
        ok = cost <= max_growth
        if not ok.any():
            break
        key = np.where(ok, cost, np.inf)
        idx = np.arange(n)
        lt_prev = (key < key[prv]) | ((key == key[prv]) & (idx < prv))
        lt_next = (key < key[nxt]) | ((key == key[nxt]) & (idx < nxt))
        rm = ok & lt_prev & lt_next
        if not rm.any():
            break
        k = np.nonzero(rm)[0]
        cnt = np.bincount(ring[k], minlength=int(ring.max()) + 1)[ring[k]]
        too_many = size[k] - cnt < 3
        if too_many.any():
            _, firsts = np.unique(ring[k], return_index=True)
            later = np.ones(len(k), dtype=bool)
            later[firsts] = False
            rm[k[too_many & later]] = False
        o, ring = o[~rm], ring[~rm]
    return xy0[o], ring


def _blocked_maps():
    from hybridplan.world.mapgen import rooms_image, street_image, warehouse_image

    rng = np.random.default_rng(11)
    stairs = np.zeros((90, 90), dtype=bool)
    for k in range(80):  # staircases of several slopes: many rounds for a few rings
        stairs[k : k + 3, int(0.3 * k) + 2] = True
        stairs[int(0.7 * k), k : k + 2] = True
    blobs = rng.random((60, 80)) < 0.3
    return {
        "street": street_image(256, 256, seed=1) != 254,
        "rooms": rooms_image(256, 256, seed=2) != 254,
        "warehouse": warehouse_image(300, 400, 0.05, seed=3) != 254,
        "stairs": stairs,
        "blobs": blobs,
    }


@pytest.mark.parametrize("name", ["street", "rooms", "warehouse", "stairs", "blobs"])
def test_simplify_outward_gives_the_reference_vertices(name):
    import shapely

    from hybridplan.world.gridpoly import _ring_arrays, pixel_rectangles, simplify_outward

    B = _blocked_maps()[name]
    h = B.shape[0]
    k = pixel_rectangles(B)
    exact = shapely.union_all(shapely.box(k[:, 2], h - 1 - k[:, 1], k[:, 3], h - k[:, 0]))
    xy, ring, _ = _ring_arrays(exact)
    for growth in (0.5, 1.5, 4.0):
        got = simplify_outward(xy, ring, growth)
        want = _simplify_reference(xy, ring, growth)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert got[1].dtype == want[1].dtype
    assert len(got[0]) < len(xy)  # something was simplified
