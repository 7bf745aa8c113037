"""An independent test oracle for returned paths: it shares no code with hybridplan.

It reads the world description itself (the YAML file with ``yaml.safe_load``, or the dict a
test built), takes the obstacles as the user wrote them (shapely polygons, unioned), evaluates
the quadratic Bezier segments by their own formula
``B(t) = (1 - t)^2 P0 + 2 t (1 - t) P1 + t^2 P2`` at samples at most ``spacing`` apart, and
measures with shapely:

* clearance: every sample keeps ``safety_margin + robot size`` (radius, or the largest vertex
  norm of the footprint) from every obstacle and from the bounds' boundary;
* C0 (``P2`` of a segment is ``P0`` of the next) and C1 (the legs meeting at a joint are equal;
  at a change of gear, given by ``directions``, they point in opposite directions);
* segments of any degree n (``control_points`` ``(M, n + 1, 2)``) are evaluated by de
  Casteljau's algorithm (repeated linear interpolation, not the Bernstein basis), their
  derivatives from the difference points; for n >= 3 also C2 (the second derivatives meeting
  at a joint are equal where the gear stays);
* end points and, where the world gives a yaw, end headings (the tangent times the gear);
* the largest sampled curvature ``|B' x B''| / |B'|^3``.

Use :func:`assert_safe` wherever a test asserts a path safe. For a robot with a footprint,
:func:`footprint_clearance` places the polygon (from the description) at poses sampled the
same way, heading the tangent times the gear, and measures it with shapely;
:func:`tangents` gives the sampled tangents of each segment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import yaml
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

__all__ = ["Report", "check", "assert_safe", "describe", "tangents", "footprint_clearance"]


@dataclass(frozen=True)
class Report:
    """What the oracle measured; ``problems`` lists every failed property (empty: all hold)."""

    min_clearance: float
    required_clearance: float
    c0: float
    c1: float
    start_error: float
    goal_error: float
    start_heading_error: float | None
    goal_heading_error: float | None
    max_curvature: float
    n_samples: int
    c2: float | None = None
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every property holds."""
        return not self.problems


def describe(world: Any) -> dict:
    """The raw world description: from a YAML path, a dict, or an object whose ``source`` is
    a readable YAML file (a loaded world)."""
    if isinstance(world, dict):
        return world
    if isinstance(world, (str, Path)):
        return _with_folder(yaml.safe_load(Path(world).read_text()), Path(world))
    src = getattr(world, "source", None)
    if src and Path(src).is_file():
        return _with_folder(yaml.safe_load(Path(src).read_text()), Path(src))
    raise TypeError(f"the oracle needs the world's own description, not {type(world).__name__}")


def _with_folder(desc: dict, path: Path) -> dict:
    """A map world's description with its map's path made absolute."""
    if isinstance(desc, dict) and "map" in desc:
        desc = {**desc, "map": str((path.parent / desc["map"]).resolve())}
    return desc


def _grid_clearance(desc: dict, pts: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest blocked pixel square of a map world, read here
    from the map's YAML and image (Pillow), trinary semantics: occupied or unknown pixels
    are blocked (unknown free with ``unknown: free``); negative inside a blocked square."""
    from PIL import Image
    from scipy.spatial import cKDTree

    mpath = Path(desc["map"])
    meta = yaml.safe_load(mpath.read_text())
    img = np.asarray(Image.open(mpath.parent / meta["image"]).convert("L"), dtype=float)
    occ = img / 255.0 if meta.get("negate") else 1.0 - img / 255.0
    occupied = occ >= float(meta.get("occupied_thresh", 0.65))
    free = occ <= float(meta.get("free_thresh", 0.196))
    blocked = occupied if desc.get("unknown") == "free" else ~free
    res = float(meta["resolution"])
    ox, oy = float(meta["origin"][0]), float(meta["origin"][1])
    h = img.shape[0]
    rr, cc = np.nonzero(blocked)
    centres = np.column_stack([ox + (cc + 0.5) * res, oy + (h - 1 - rr + 0.5) * res])
    tree = cKDTree(centres)
    d_c, _ = tree.query(pts)
    out = np.empty(len(pts))
    for i, (p, dc) in enumerate(zip(pts, d_c, strict=True)):
        idx = tree.query_ball_point(p, dc + res)  # every square that can be nearest
        q = np.abs(centres[idx] - p) - res / 2
        inside = np.all(q < 0, axis=1)
        dist = np.hypot(np.maximum(q[:, 0], 0), np.maximum(q[:, 1], 0))
        out[i] = -1.0 if inside.any() else dist.min()
    return out


def _as_array(v: Any) -> np.ndarray:
    return np.asarray(v.tolist() if hasattr(v, "tolist") else v, dtype=float)


def _pose(v: Any) -> np.ndarray:
    """A pose as the world format writes it: ``[x, y]``, ``[x, y, yaw]`` or a mapping with
    ``x``, ``y`` and ``yaw`` [rad] (a number or ``free``) or ``yaw_deg`` [deg]; ``(2,)`` when
    the heading is free, else ``(3,)``."""
    if isinstance(v, dict):
        xy = [float(v["x"]), float(v["y"])]
        if v.get("yaw_deg") is not None:
            return np.array([*xy, math.radians(float(v["yaw_deg"]))])
        yaw = v.get("yaw")
        if yaw is None or (isinstance(yaw, str) and yaw.strip().lower() == "free"):
            return np.array(xy)
        return np.array([*xy, float(yaw)])
    return _as_array(v)


def _clearance_needed(desc: dict, margin: float | None) -> float:
    robot = desc.get("robot") or {}
    if robot.get("footprint") is not None:
        size = float(np.max(np.hypot(*_as_array(robot["footprint"]).T)))
    else:
        size = float(robot.get("radius", 0.0) or 0.0)
    eps = desc.get("safety_margin", 0.2) if margin is None else margin
    return float(eps) + size


def _curvature(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """``|B' x B''| / |B'|^3`` from the derivatives (0 where straight, inf at a stop)."""
    speed = np.hypot(d1[:, 0], d1[:, 1])
    cross = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(cross < 1e-14, 0.0, cross / speed**3)
    return np.nan_to_num(k, nan=np.inf)


def _samples_bezier(P: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points and curvatures at samples at most ``spacing`` apart (by control-polygon length)."""
    pts, kap = [], []
    for P0, P1, P2 in P:
        n = int(math.ceil((np.linalg.norm(P1 - P0) + np.linalg.norm(P2 - P1)) / spacing)) + 2
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts.append((1 - t) ** 2 * P0 + 2 * t * (1 - t) * P1 + t**2 * P2)
        d1 = 2 * ((1 - t) * (P1 - P0) + t * (P2 - P1))
        d2 = np.broadcast_to(2 * (P2 - 2 * P1 + P0), d1.shape)
        kap.append(_curvature(d1, d2))
    return np.vstack(pts), np.concatenate(kap)


def _casteljau(P: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points ``(len(t), 2)`` of one Bezier segment ``P`` ``(n + 1, 2)`` by de Casteljau."""
    Q = np.repeat(P[None], len(t), axis=0)
    tt = t[:, None, None]
    while Q.shape[1] > 1:
        Q = (1 - tt) * Q[:, :-1] + tt * Q[:, 1:]
    return Q[:, 0]


def _derivative_points(P: np.ndarray, k: int) -> np.ndarray:
    """Control points of the ``k``-th derivative of a segment ``P`` ``(n + 1, 2)``."""
    for _ in range(k):
        n = len(P) - 1
        P = n * (P[1:] - P[:-1]) if n > 0 else np.zeros((1, 2))
    return P


def _samples_degree_n(P: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points and curvatures of segments of any degree (de Casteljau), at most ``spacing``
    apart (by control-polygon length)."""
    pts, kap = [], []
    for S in P:
        poly = float(np.sum(np.hypot(*np.diff(S, axis=0).T)))
        t = np.linspace(0.0, 1.0, int(math.ceil(poly / spacing)) + 2)
        pts.append(_casteljau(S, t))
        d1 = _casteljau(_derivative_points(S, 1), t)
        d2 = _casteljau(_derivative_points(S, 2), t)
        kap.append(_curvature(d1, d2))
    return np.vstack(pts), np.concatenate(kap)


def _c2_residual(P: np.ndarray, gears: np.ndarray) -> float:
    """Largest jump of the second derivative at a joint where the gear stays."""
    out = 0.0
    for i in range(len(P) - 1):
        if gears[i] != gears[i + 1]:
            continue
        end = _casteljau(_derivative_points(P[i], 2), np.array([1.0]))[0]
        beg = _casteljau(_derivative_points(P[i + 1], 2), np.array([0.0]))[0]
        out = max(out, float(np.hypot(*(end - beg))))
    return out


def _samples_polyline(Q: np.ndarray, spacing: float) -> np.ndarray:
    out = [Q[:1]]
    for a, b in zip(Q[:-1], Q[1:], strict=True):
        n = int(math.ceil(np.linalg.norm(b - a) / spacing)) + 1
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.vstack(out)


def _signed_clearance(desc: dict, pts: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest obstacle or bound; negative inside one."""
    if "map" in desc:
        return _grid_clearance(desc, pts)
    xmin, ymin, xmax, ymax = (float(v) for v in _as_array(desc["bounds"]))
    frame = box(xmin, ymin, xmax, ymax)
    geo = shapely.points(pts)
    d = shapely.distance(geo, frame.exterior)
    d = np.where(shapely.contains_xy(frame, pts[:, 0], pts[:, 1]), d, -d)
    polys = [Polygon(_as_array(o)) for o in (desc.get("obstacles") or [])]
    if polys:
        obst = unary_union([p if p.is_valid else p.buffer(0) for p in polys])
        d_o = shapely.distance(geo, obst)
        inside = shapely.intersects(geo, obst)
        d_o = np.where(inside, -shapely.distance(geo, obst.boundary), d_o)
        d = np.minimum(d, d_o)
    return d


def _angle_error(v: np.ndarray, yaw: float) -> float:
    ang = math.atan2(v[1], v[0])
    return abs(math.remainder(ang - yaw, 2 * math.pi))


def _leg(P: np.ndarray, first: bool) -> np.ndarray:
    """Tangent direction at the start (``first``) or the end of one segment."""
    v = P[1] - P[0] if first else P[-1] - P[-2]
    return v if np.linalg.norm(v) > 1e-9 else P[-1] - P[0]


def check(world: Any, curve: Any, *, spacing: float = 0.005, margin: float | None = None) -> Report:
    """Measure ``curve`` (anything with ``control_points`` ``(M, n + 1, 2)`` or ``points``
    ``(N, 2)``, optionally ``directions``) in ``world`` (see :func:`describe`).

    ``margin`` overrides the world's ``safety_margin`` (a sweep's grid can do that).
    """
    desc = describe(world)
    need = _clearance_needed(desc, margin)
    start, goal = _pose(desc["start"]), _pose(desc["goal"])
    problems: list[str] = []
    if hasattr(curve, "control_points"):
        raw = np.asarray(curve.control_points, dtype=float)
        P = raw.reshape(-1, raw.shape[-2] if raw.ndim == 3 else 3, 2)
        gears = getattr(curve, "directions", None)
        gears = np.ones(len(P), dtype=int) if gears is None else np.asarray(gears, dtype=int)
        if gears.shape != (len(P),):
            problems.append(f"{gears.shape[0]} directions for {len(P)} segments")
            gears = np.ones(len(P), dtype=int)
        quadratic = P.shape[1] == 3
        pts, kap = _samples_bezier(P, spacing) if quadratic else _samples_degree_n(P, spacing)
        c2 = None if quadratic else _c2_residual(P, gears)
        c0 = float(np.max(np.linalg.norm(P[1:, 0] - P[:-1, -1], axis=1), initial=0.0))
        c1 = 0.0
        for i in range(len(P) - 1):
            a, b = P[i, -1] - P[i, -2], P[i + 1, 1] - P[i + 1, 0]
            if gears[i] == gears[i + 1]:
                c1 = max(c1, float(np.linalg.norm(a - b)))
            else:  # a cusp: legs anti-parallel
                cos = np.dot(a, b) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-300)
                c1 = max(c1, float(1.0 + cos))
        t_start, t_goal = _leg(P[0], True) * gears[0], _leg(P[-1], False) * gears[-1]
    else:
        Q = np.asarray(curve.points, dtype=float).reshape(-1, 2)
        pts, kap = _samples_polyline(Q, spacing), np.array([np.inf])
        c0, c1, c2 = 0.0, 0.0, None
        t_start, t_goal = None, None
    with np.errstate(all="ignore"):  # GEOS on subnormal coordinates (1e-300) warns, exactly
        d = _signed_clearance(desc, pts)
    if not np.all(np.isfinite(d)):
        problems.append("non-finite clearance")
    heading = {}
    for key, pose, tangent in (("start", start, t_start), ("goal", goal, t_goal)):
        heading[key] = None
        if len(pose) == 3 and tangent is not None:
            heading[key] = _angle_error(tangent, float(pose[2]))
    rep = dict(
        min_clearance=float(d.min()),
        required_clearance=need,
        c0=c0,
        c1=c1,
        start_error=float(np.linalg.norm(pts[0] - start[:2])),
        goal_error=float(np.linalg.norm(pts[-1] - goal[:2])),
        start_heading_error=heading["start"],
        goal_heading_error=heading["goal"],
        max_curvature=float(np.max(kap)),
        n_samples=len(pts),
        c2=c2,
    )
    if not np.all(np.isfinite(pts)):
        problems.append("non-finite points")
    if rep["min_clearance"] < need - 1e-6:
        i = int(np.argmin(d))
        problems.append(
            f"clearance {rep['min_clearance']:.6f} m < {need:.6f} m at "
            f"({pts[i, 0]:.3f}, {pts[i, 1]:.3f})"
        )
    if c0 > 1e-7:
        problems.append(f"C0 residual {c0:.3g} m")
    if c1 > 1e-6:
        problems.append(f"C1 residual {c1:.3g}")
    if c2 is not None and c2 > 1e-6 * (1.0 + float(np.abs(P).max())):
        problems.append(f"C2 residual {c2:.3g} m")
    for key in ("start", "goal"):
        if rep[f"{key}_error"] > 1e-6:
            problems.append(f"{key} missed by {rep[f'{key}_error']:.3g} m")
        he = rep[f"{key}_heading_error"]
        if he is not None and he > 1e-5:
            problems.append(f"{key} heading off by {he:.3g} rad")
    return Report(**rep, problems=problems)


def assert_safe(world: Any, curve: Any, *, kappa_max: float | None = None, **kw: Any) -> Report:
    """Assert every property of :func:`check` (and a curvature bound [1/m] when given)."""
    rep = check(world, curve, **kw)
    assert rep.ok, rep.problems
    if kappa_max is not None:
        assert rep.max_curvature <= kappa_max * (1 + 1e-6), (rep.max_curvature, kappa_max)
    return rep


def tangents(control_points: Any, samples: int = 33) -> np.ndarray:
    """``(M, samples, 2)`` tangents ``dB/dt`` of each segment of any degree at ``samples``
    parameters in [0, 1] (de Casteljau on the difference points)."""
    P = _as_array(control_points)
    t = np.linspace(0.0, 1.0, samples)
    return np.stack([_casteljau(_derivative_points(S, 1), t) for S in P])


def footprint_clearance(world: Any, curve: Any, *, spacing: float = 0.01) -> float:
    """Smallest distance [m] of the footprint polygon (the description's ``robot.footprint``,
    about the reference point, x forward) to the obstacles and the bounds' boundary, at poses
    sampled at most ``spacing`` apart along ``curve`` (any degree) with heading the tangent
    times the gear; negative when the body overlaps an obstacle or leaves the bounds."""
    desc = describe(world)
    F = _as_array(desc["robot"]["footprint"])
    raw = _as_array(curve.control_points)
    P = raw.reshape(-1, raw.shape[-2], 2)
    gears = getattr(curve, "directions", None)
    gears = np.ones(len(P)) if gears is None else np.asarray(gears, dtype=float)
    bodies = []
    for S, g in zip(P, gears, strict=True):
        poly = float(np.sum(np.hypot(*np.diff(S, axis=0).T)))
        t = np.linspace(0.0, 1.0, int(math.ceil(poly / spacing)) + 2)
        pos = _casteljau(S, t)
        d = g * _casteljau(_derivative_points(S, 1), t)
        yaw = np.arctan2(d[:, 1], d[:, 0])
        c, s_ = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        X = pos[:, None, 0] + c * F[None, :, 0] - s_ * F[None, :, 1]
        Y = pos[:, None, 1] + s_ * F[None, :, 0] + c * F[None, :, 1]
        bodies += [Polygon(np.column_stack([x, y])) for x, y in zip(X, Y, strict=True)]
    xmin, ymin, xmax, ymax = (float(v) for v in _as_array(desc["bounds"]))
    frame = box(xmin, ymin, xmax, ymax)
    geo = np.array(bodies, dtype=object)
    d = np.where(shapely.within(geo, frame), shapely.distance(geo, frame.exterior), -1.0)
    polys = [Polygon(_as_array(o)) for o in (desc.get("obstacles") or [])]
    if polys:
        obst = unary_union([p if p.is_valid else p.buffer(0) for p in polys])
        d_o = np.where(shapely.intersects(geo, obst), -1.0, shapely.distance(geo, obst))
        d = np.minimum(d, d_o)
    return float(d.min())
