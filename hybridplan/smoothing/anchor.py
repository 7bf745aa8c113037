"""A curvature-feasible PWB path fitted to a gear segment of a bounded-curvature route, and
convex safe regions that contain it: a feasible point of the curvature restriction.

The PWB curve of :mod:`.pwb` is a uniform quadratic B-spline of the control polygon
``start, Q_0, ..., Q_{S-1}, end`` (each joint the midpoint of its two neighbours). The
anchor cuts the route into its arcs (radius ``rho``) and lines. An arc of angle ``phi`` gets
``n >= phi / ARC_STEP`` intervals whose ``Q`` are where the tangents at the interval's ends
meet: both legs at a joint are ``rho tan(phi / 2n)`` long, the joints lie on the arc, and
every segment is symmetric with peak curvature ``1 / (rho cos(phi / 2n))`` (1.015 / rho for
0.35 rad), which the route's turning radius ``1.1 / kappa_max`` keeps within the bound. A
line gets aligned control points, the first and last one leg of the neighbouring arc from
its ends, so that the joints at the arc's ends balance too (a line too short for both legs
splits its arcs further); at an inflection the arc with the longer leg is split until
its leg matches the other's (up to :data:`MAX_ARC_INTERVALS` intervals). The pieces are
chained from the start, so that every junction is exactly tangent; each line is as long as
its neighbouring arcs' ends put it (each arc placed by its centre, fitted to the route's
samples on it), and the chain's drift from the route's end (micrometres) is spread along
it. The control points stand at most ``rho (1 / cos(phi / 2n) - 1)`` (8.5 mm) outside the
route's arcs.

Consecutive segments are grouped into runs; each run's region is the set of points that
keep ``r`` from every obstacle *through a hyperplane that separates the obstacle from the
run's control points* (the nearest points of the two convex sets give it exactly), cut by
a box about the run and the bounds shrunk by ``r``. The run's control points and both end
joints lie in it, so the anchor satisfies every row of the PWB problem built on these
regions, and every point of every region keeps ``r``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Polygon, box

from ..geometry import clip_convex, halfspaces
from ..world.model import World
from .corridor import Corridor

__all__ = ["Anchor", "fit_anchor", "anchor_regions", "region_around", "ARC_STEP", "LINE_STEP"]

#: Angle [rad] between control points on the route's arcs (step ``rho * ARC_STEP`` [m]).
ARC_STEP = 0.35
#: Longest step [m] between control points on straight stretches.
LINE_STEP = 1.0
#: Largest number of segments and arc length [m] of one region's run.
RUN_SEGMENTS = 12
#: Most intervals of one arc (when balancing an inflection).
MAX_ARC_INTERVALS = 60
RUN_LENGTH = 3.0
#: An arc turning less than this [rad] next to a line becomes part of the line: its legs
#: (``rho tan(phi / 2)``) would be far shorter than the line's, a kink of huge curvature.
MIN_ARC_TURN = 1e-3


@dataclass(frozen=True, eq=False)
class Anchor:
    """The anchor of one gear segment.

    Attributes
    ----------
    control_points : numpy.ndarray
        ``(S, 3, 2)`` [m]: C1 by construction (each joint the midpoint of its neighbours).
    start_yaw, goal_yaw : float
        Directions [rad] of the first and last legs (the tangent, i.e. the heading times the
        direction of travel).
    leg_min : float
        The shorter of the first and last legs [m].
    """

    control_points: np.ndarray
    start_yaw: float
    goal_yaw: float
    leg_min: float


def _pieces(s: np.ndarray, yu: np.ndarray, rho: float) -> tuple[list, list]:
    """The route's arcs and lines ``(class, s0, s1)`` and the heading at each boundary:
    class +1 / -1 an arc turning left / right at radius ``rho``, 0 a line. A boundary
    inside a sampling step is placed where the step's heading change puts it
    (``dpsi = k_a f ds + k_b (1 - f) ds``), and so is its heading."""
    ds = np.diff(s)
    q = np.diff(yu) * rho / np.maximum(ds, 1e-300)  # turning rate in units of 1 / rho
    cls = np.where(q > 0.999, 1, np.where(q < -0.999, -1, np.where(np.abs(q) < 1e-6, 0, 9)))
    pure = cls[cls != 9]
    if not len(pure):  # a run shorter than two steps: one piece of its mean turning
        c = int(np.sign(np.round(q.mean(), 3)))
        return [(c, 0.0, float(s[-1]))], [float(yu[0]), float(yu[-1])]
    cur, start, j, n = int(pure[0]), 0.0, 0, len(cls)
    out, psi = [], [float(yu[0])]
    while j < n:
        if cls[j] == cur:
            j += 1
            continue
        m = j
        while m < n and cls[m] == 9:
            m += 1
        if m == n:
            break
        nxt = int(cls[m])
        if nxt == cur == 0 and abs(yu[m] - yu[j]) > 1e-9:  # a tiny arc between two lines
            if s[j] - start > 1e-9:
                out.append((0, start, float(s[j])))
                psi.append(float(yu[j]))
            out.append((int(np.sign(yu[m] - yu[j])), float(s[j]), float(s[m])))
            psi.append(float(yu[m]))
            start = float(s[m])
        elif nxt != cur:
            if m == j:
                sb, yb = s[j], yu[j]
            elif m == j + 1:
                f = np.clip((q[j] - nxt) / (cur - nxt), 0.0, 1.0)
                sb, yb = s[j] + f * ds[j], yu[j] + cur * f * ds[j] / rho
            else:
                sb = 0.5 * (s[j] + s[m])
                yb = np.interp(sb, s, yu)
            if sb - start > 1e-9:
                out.append((cur, start, float(sb)))
                psi.append(float(yb))
            cur, start = nxt, float(sb)
        j = m
    out.append((cur, start, float(s[-1])))
    psi.append(float(yu[-1]))
    return out, psi


def _merge_tiny_arcs(pieces: list, psi: list) -> tuple[list, list]:
    """The pieces with every arc turning less than :data:`MIN_ARC_TURN` next to a line made
    part of that line (consecutive lines joined); the heading change is absorbed along the
    line as the chain's drift."""
    P = len(pieces)
    out: list = []
    ps = [psi[0]]
    for k, (c, a, b) in enumerate(pieces):
        near_line = (k > 0 and pieces[k - 1][0] == 0) or (k + 1 < P and pieces[k + 1][0] == 0)
        if c and near_line and abs(psi[k + 1] - psi[k]) < MIN_ARC_TURN:
            c = 0
        if c == 0 and out and out[-1][0] == 0:
            out[-1] = (0, out[-1][1], b)
            ps[-1] = psi[k + 1]
        else:
            out.append((c, a, b))
            ps.append(psi[k + 1])
    return out, ps


def _arc_counts(pieces: list, psi: list, rho: float, arc_step: float) -> list[int]:
    """Intervals per arc (0 for a line): at most ``arc_step`` [rad] each; at an inflection
    the two arcs' end legs are balanced (:func:`_balance`); a line
    must be longer than the end legs of the arcs on both sides."""
    phi = [abs(psi[k + 1] - psi[k]) for k in range(len(pieces))]
    n = [
        max(1, int(np.ceil(f / arc_step))) if c else 0
        for f, (c, _, _) in zip(phi, pieces, strict=True)
    ]
    leg = lambda k: rho * np.tan(0.5 * phi[k] / n[k]) if n[k] else 0.0  # noqa: E731
    for k in range(len(pieces) - 1):
        if n[k] and n[k + 1]:  # inflection: legs as equal as the counts can make them
            n[k], n[k + 1] = _balance(phi[k], phi[k + 1], n[k], n[k + 1])
    for _ in range(200):
        changed = False
        for k, (c, a, b) in enumerate(pieces):
            if c:
                continue
            hin = leg(k - 1) if k > 0 else 0.0
            hout = leg(k + 1) if k + 1 < len(pieces) else 0.0
            if hin + hout > (b - a) * (1 - 1e-6):
                big = k - 1 if hin >= hout else k + 1
                n[big] += 1
                changed = True
        if not changed:
            break
    if len(pieces) == 1 and n[0] == 1:
        n[0] = 2  # two segments at least: one per heading
    return n


def _balance(f0: float, f1: float, n0: int, n1: int) -> tuple[int, int]:
    """Interval counts (at least ``n0``, ``n1``) of two arcs of angles ``f0``, ``f1`` [rad]
    meeting at an inflection whose end legs ``tan(f / 2n)`` are the most nearly equal: the
    arc with the longer leg is split until its leg matches the other's (at most
    :data:`MAX_ARC_INTERVALS` intervals)."""
    cand = set()
    for u in range(4):
        for v in range(4):
            a, b = n0 + u, n1 + v
            cand.add((a, b))
            # the count that matches the other arc's leg
            cand.add((max(a, round(f0 / max(f1 / b, 1e-12))), b))
            cand.add((a, max(b, round(f1 / max(f0 / a, 1e-12)))))
    cand = {(min(a, MAX_ARC_INTERVALS), min(b, MAX_ARC_INTERVALS)) for a, b in cand}
    ratio = lambda c: abs(np.log(np.tan(0.5 * f0 / c[0]) / np.tan(0.5 * f1 / c[1])))  # noqa: E731
    return min(sorted(cand), key=lambda c: (round(ratio(c), 3), c[0] + c[1]))


def fit_anchor(
    states: np.ndarray,
    direction: int,
    rho: float,
    arc_step: float = ARC_STEP,
    line_step: float = LINE_STEP,
) -> Anchor:
    """Fit the anchor to a gear segment's dense poses ``(N, 3)`` driven in ``direction``.

    The route is cut into its arcs and lines. An arc of angle phi gets ``n`` intervals of
    at most ``arc_step``, its control points where the tangents at their ends meet (legs
    ``rho tan(phi / 2n)``, symmetric segments, joints on the arc); a line gets aligned
    control points, the first and last one leg of the neighbouring arc away from its ends,
    so that the joints at the arc's ends are balanced too. Only at an inflection (two arcs
    meeting) can the legs differ, by what the interval counts cannot match.

    Parameters
    ----------
    states : numpy.ndarray
        Poses ``(x [m], y [m], yaw [rad])`` along the segment, a few centimetres apart.
    direction : int
        +1 forward, -1 reverse: the tangent is ``direction * (cos yaw, sin yaw)``.
    rho : float
        Turning radius [m] of the route's arcs.
    arc_step : float
        Largest angle [rad] of an arc interval (peak curvature ``1 / (rho cos(step / 2))``;
        the control points stand ``rho (1 / cos(step / 2) - 1)`` outside the arc).
    line_step : float
        Longest step [m] between control points on a line.
    """
    X = np.asarray(states, dtype=float)[:, :2]
    yu = np.unwrap(np.asarray(states, dtype=float)[:, 2])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    pieces, psi = _merge_tiny_arcs(*_pieces(s, yu, rho))
    pos = lambda t: np.column_stack([np.interp(t, s, X[:, 0]), np.interp(t, s, X[:, 1])])  # noqa: E731
    for k, (c, a, b) in enumerate(pieces):  # a line's heading: its chord, where it is long
        if c == 0 and b - a > 0.05:
            d = direction * (pos(np.array([b]))[0] - pos(np.array([a]))[0])  # the heading
            y = float(np.arctan2(d[1], d[0]))
            psi[k] = psi[k + 1] = psi[k] + math.remainder(y - psi[k], 2 * math.pi)
    psi[0], psi[-1] = float(yu[0]), float(yu[-1])
    n = _arc_counts(pieces, psi, rho, arc_step)
    ends = _piece_ends(X, yu, s, pieces, psi, direction, rho)
    Qs, at = [], []  # control points and their arc-length positions
    cur = X[0]  # chained from the start, so that every junction is exactly tangent
    for k, (c, a, b) in enumerate(pieces):
        if c:  # the exact arc: yaw psi_a + c u / rho after u metres
            ang = np.linspace(psi[k], psi[k + 1], n[k] + 1)
            C = cur + direction * rho / c * np.column_stack(
                [np.sin(ang) - np.sin(ang[0]), np.cos(ang[0]) - np.cos(ang)]
            )
            T = direction * np.column_stack([np.cos(ang), np.sin(ang)])
            Qs.append(_tangent_points(C, T, np.full(n[k], (b - a) / n[k])))
            at.append(a + (b - a) * (np.arange(n[k]) + 0.5) / n[k])
            cur = C[-1]
            continue
        u = direction * np.array([np.cos(psi[k]), np.sin(psi[k])])
        ell = max(float((ends[k][1] - ends[k][0]) @ u), 1e-9)
        hin = _leg(rho, psi, n, k - 1) if k > 0 else None
        hout = _leg(rho, psi, n, k + 1) if k + 1 < len(pieces) else None
        free = 0.5 * min(line_step, ell - (hin or 0.0) - (hout or 0.0))
        lo = hin if hin is not None else max(free, 0.25 * ell if hout is None else free)
        hi = ell - (hout if hout is not None else max(free, 0.25 * ell if hin is None else free))
        m = max(0 if hi - lo < 1e-9 else 1, int(np.ceil((hi - lo) / line_step)))
        h = np.linspace(lo, hi, m + 1)
        Qs.append(cur + h[:, None] * u)
        at.append(a + h)
        cur = cur + ell * u
    Q = np.vstack(Qs)
    # the chain's small drift from the route's end, spread along the arc length
    Q += (X[-1] - cur) * (np.concatenate(at) / max(s[-1], 1e-12))[:, None]
    t0 = direction * np.array([np.cos(yu[0]), np.sin(yu[0])])
    t1 = direction * np.array([np.cos(yu[-1]), np.sin(yu[-1])])
    Q[0] = X[0] + float((Q[0] - X[0]) @ t0) * t0  # the end legs exactly on the headings
    Q[-1] = X[-1] - float((X[-1] - Q[-1]) @ t1) * t1
    P = _polygon(X[0], Q, X[-1])
    return Anchor(
        control_points=P,
        start_yaw=float(np.arctan2(t0[1], t0[0])),
        goal_yaw=float(np.arctan2(t1[1], t1[0])),
        leg_min=float(min(np.linalg.norm(Q[0] - X[0]), np.linalg.norm(Q[-1] - X[-1]))),
    )


def _piece_ends(X, yu, s, pieces, psi, direction: int, rho: float) -> list:
    """First and last point of every piece.

    An arc's come from its centre, the mean of ``X_j - direction (rho / c) (sin yaw_j,
    -cos yaw_j)`` over its samples (each exact on an arc of the route), at the boundary
    headings; an arc too short for its own samples (between two lines) is the arc tangent
    to both lines; the second arc of an inflection starts where the first ends. A line runs
    from the end of the piece before it (or the start) to the start of the piece after it
    (or the end)."""
    P = len(pieces)
    ctr: list = [None] * P
    pt = lambda k, t: ctr[k] + direction * rho / pieces[k][0] * np.array([np.sin(t), -np.cos(t)])  # noqa: E731
    for k, (c, a, b) in enumerate(pieces):
        if not c:
            continue
        inside = (s > a + 1e-9) & (s < b - 1e-9)
        lines = 0 < k < P - 1 and pieces[k - 1][0] == 0 == pieces[k + 1][0]
        if inside.sum() < 3 and lines:
            ctr[k] = _corner_centre(X, s, pieces, psi, k, direction, rho)
            continue
        if not inside.any():
            inside = np.abs(s - 0.5 * (a + b)) <= np.abs(s - 0.5 * (a + b)).min()
        y = yu[inside]
        off = direction * rho / c * np.column_stack([np.sin(y), -np.cos(y)])
        ctr[k] = (X[inside] - off).mean(0)
        if k > 0 and pieces[k - 1][0]:  # inflection: begin where the previous arc ends
            ctr[k] = ctr[k] + pt(k - 1, psi[k]) - pt(k, psi[k])
    out: list = [None] * P
    for k, (c, _, _) in enumerate(pieces):
        if c:
            out[k] = (pt(k, psi[k]), pt(k, psi[k + 1]))
    for k, (c, _, _) in enumerate(pieces):
        if not c:
            p0 = X[0] if k == 0 else out[k - 1][1]
            p1 = X[-1] if k == P - 1 else out[k + 1][0]
            out[k] = (p0, p1)
    if pieces[0][0]:  # the route's own end points
        out[0] = (X[0], out[0][1])
    if pieces[-1][0]:
        out[-1] = (out[-1][0], X[-1])
    return out


def _corner_centre(X, s, pieces, psi, k: int, direction: int, rho: float) -> np.ndarray:
    """Centre of the arc of radius ``rho`` tangent to the lines ``k - 1`` and ``k + 1``."""
    (_, a0, b0), (_, a1, b1) = pieces[k - 1], pieces[k + 1]
    m0, m1 = 0.5 * (a0 + b0), 0.5 * (a1 + b1)
    q0 = np.array([np.interp(m0, s, X[:, 0]), np.interp(m0, s, X[:, 1])])
    q1 = np.array([np.interp(m1, s, X[:, 0]), np.interp(m1, s, X[:, 1])])
    u0 = direction * np.array([np.cos(psi[k]), np.sin(psi[k])])
    u1 = direction * np.array([np.cos(psi[k + 1]), np.sin(psi[k + 1])])
    M = np.column_stack([u0, -u1])
    if abs(np.linalg.det(M)) < 1e-12:
        return q0
    t = np.linalg.solve(M, q1 - q0)
    V = q0 + t[0] * u0  # where the two lines meet
    d = rho * np.tan(0.5 * abs(psi[k + 1] - psi[k]))
    start = V - d * u0
    c = pieces[k][0]
    return start - direction * rho / c * np.array([np.sin(psi[k]), -np.cos(psi[k])])


def _leg(rho: float, psi: list, n: list, k: int) -> float:
    """End leg [m] of arc ``k``'s control polygon."""
    return float(rho * np.tan(0.5 * abs(psi[k + 1] - psi[k]) / n[k]))


def _tangent_points(C: np.ndarray, T: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Where the tangent lines at consecutive grid points ``C`` (tangents ``T``) meet.

    Every segment then turns by exactly the route's heading change over its grid interval,
    and on an arc of radius rho the legs are rho tan(theta / 2) on both sides of a joint, so
    the joints lie on the route. Where the tangents are (nearly) parallel, the point halfway
    along the first tangent."""
    a, b = T[:-1], T[1:]
    rhs = C[1:] - C[:-1]
    det = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]  # h1 a + h2 b = rhs, by Cramer's rule
    with np.errstate(divide="ignore", invalid="ignore"):
        h1 = (rhs[:, 0] * b[:, 1] - rhs[:, 1] * b[:, 0]) / det
        h2 = (a[:, 0] * rhs[:, 1] - a[:, 1] * rhs[:, 0]) / det
    ok = (np.abs(det) > 1e-3) & (h1 > 0.05 * step) & (h2 > 0.05 * step) & (h1 < step) & (h2 < step)
    h = np.where(ok, h1, 0.5 * np.einsum("ij,ij->i", rhs, a))
    Q = C[:-1] + h[:, None] * a
    if not ok[-1]:  # the last point on the end tangent, so that the end heading holds
        Q[-1] = C[-1] - 0.5 * float(rhs[-1] @ b[-1]) * b[-1]
    return Q


def _polygon(start: np.ndarray, Q: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``(S, 3, 2)`` control points of the uniform quadratic B-spline of ``start, Q, end``."""
    P = np.empty((len(Q), 3, 2))
    P[:, 1] = Q
    P[0, 0], P[-1, 2] = start, end
    mid = 0.5 * (Q[:-1] + Q[1:])
    P[1:, 0] = mid
    P[:-1, 2] = mid
    return P


def _keeps(world: World, pts: np.ndarray, r: float) -> bool:
    """True when the convex hull of ``pts`` keeps ``r`` [m] from the obstacles and bounds."""
    xmin, ymin, xmax, ymax = world.bounds
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if lo[0] < xmin + r or lo[1] < ymin + r or hi[0] > xmax - r or hi[1] > ymax - r:
        return False
    if not world.obstacles:
        return True
    return bool(shapely.distance(MultiPoint(pts).convex_hull, world.obstacle_region) >= r)


def _region(world: World, pts: np.ndarray, r: float, pad: float, tree):
    """``(H, b)`` of a convex region holding the hull of ``pts`` whose points keep ``r``."""
    return region_around(world, MultiPoint(pts).convex_hull, r, pad, tree)


def region_around(world: World, hull, r: float, pad: float, tree) -> tuple[np.ndarray, np.ndarray]:
    """``(H, b)`` of a convex region holding the convex shapely geometry ``hull`` whose points
    keep ``r`` [m] from the obstacles (those of the STRtree ``tree``, or None) and the bounds:
    ``hull``'s box grown by ``pad`` [m] within the bounds shrunk by ``r``, cut from every
    nearby obstacle by the hyperplane through the two sets' nearest points, moved by ``r``."""
    xmin, ymin, xmax, ymax = world.bounds
    x0, y0, x1, y1 = hull.bounds
    lo = np.maximum([x0 - pad, y0 - pad], [xmin + r, ymin + r])
    hi = np.minimum([x1 + pad, y1 + pad], [xmax - r, ymax - r])
    rect = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    if tree is not None:
        near = tree.query(box(lo[0] - r, lo[1] - r, hi[0] + r, hi[1] + r))
        if len(near):
            sl = shapely.get_coordinates(
                shapely.shortest_line(hull, tree.geometries.take(near))
            ).reshape(-1, 2, 2)
            d = sl[:, 0] - sl[:, 1]
            n = d / np.linalg.norm(d, axis=1)[:, None]
            rect = clip_convex(rect, -n, -(np.einsum("ij,ij->i", n, sl[:, 1]) + r))
    H, b = halfspaces(rect)
    keep = np.any(H != 0, axis=1)
    return H[keep], b[keep]


def anchor_regions(
    world: World, P: np.ndarray, r: float, pad: float = 1.0
) -> tuple[Corridor, np.ndarray] | tuple[None, int]:
    """Group the anchor's segments into runs and build a safe region around each.

    Parameters
    ----------
    world : World
    P : numpy.ndarray
        ``(S, 3, 2)`` anchor control points.
    r : float
        Clearance [m] every point of every region keeps.
    pad : float
        How far [m] a region may reach beyond its run's control points.

    Returns
    -------
    (Corridor, numpy.ndarray)
        The regions and the number of segments of each run; or ``(None, i)`` when segment
        ``i``'s own control points come closer than ``r`` to an obstacle.
    """
    S = len(P)
    seglen = np.linalg.norm(P[:, 1] - P[:, 0], axis=1) + np.linalg.norm(P[:, 2] - P[:, 1], axis=1)
    tree = shapely.STRtree([Polygon(o) for o in world.obstacles]) if world.obstacles else None
    runs: list[int] = []
    H, b = [], []
    i = 0
    while i < S:
        if not _keeps(world, P[i], r):
            return None, i
        j = i + 1  # the run is segments i .. j - 1
        while (
            j < S
            and j - i < RUN_SEGMENTS
            and seglen[i : j + 1].sum() <= RUN_LENGTH
            and _keeps(world, np.vstack([P[i, 0], P[i : j + 1, 1], P[j, 2]]), r)
        ):
            j += 1
        pts = np.vstack([P[i, 0], P[i:j, 1], P[j - 1, 2]])
        Hk, bk = _region(world, pts, r, pad, tree)
        H.append(Hk)
        b.append(bk)
        runs.append(j - i)
        i = j
    return runs_corridor(P, runs, H, b), np.asarray(runs, dtype=int)


def runs_corridor(P: np.ndarray, runs: list[int], H: list, b: list, cones=None) -> Corridor:
    """The corridor of consecutive runs of the segments ``P`` (``runs[k]`` segments in region
    ``k``, rows ``H[k] x <= b[k]``, optional cones): each run's guide is from its first to its
    last middle control point, and consecutive runs meet at the joint between them."""
    ends = np.cumsum(runs)[:-1]
    portals = tuple(np.array([P[k, 0], P[k, 0]]) for k in ends)
    first = np.concatenate([[0], ends]).astype(int)
    guide = tuple(np.array([P[f, 1], P[f + n - 1, 1]]) for f, n in zip(first, runs, strict=True))
    return Corridor(
        tuple(range(len(runs))),
        tuple(H),
        tuple(b),
        tuple(b),
        portals,
        guide,
        None if cones is None else tuple(cones),
    )
