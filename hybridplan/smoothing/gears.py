"""PWB smoothing per gear segment of a bounded-curvature route, with the curvature bound held
on every returned path.

Each gear segment of a :class:`~hybridplan.routing.gears.GearRoute` gets an anchor (a PWB
path fitted to the route that already satisfies the bound; :mod:`.anchor`) and safe convex
regions that contain it. The coarse anchor comes first (:func:`anchor_steps`): arcs cut at
the longest step whose symmetric segments stay inside the bound, lines every
:data:`COARSE_LINE_STEP` metres, so that a gear segment has about as many Bezier segments as
its turning and length need (about one per metre, as a plain path); the finer anchors follow
only where the coarse one's regions or path cannot be had. The curvature restriction of
:mod:`.curvature` (a sequence of convex programs, each linearised at the last iterate) starts
from the anchor, with the plain path's objective (the world's smoothness weight: without it
the many short segments zig-zag, the curvature changing sign from one to the next): the
anchor is a feasible point of the first program with zero slack, so the sequence can only
improve on it. An iterate replaces the anchor only with zero slack, exact peak curvature
within the bound and a lower objective; otherwise the anchor itself is returned. The end
tangents are the headings at the start, at every cusp and at the goal, times the segment's
direction. With ``degree=3`` each gear segment is a cubic C2 chain in the same regions
(:mod:`.gear_cubic`), the quadratic path the fallback.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..curves import BezierCurve, quad_bezier_max_curvature
from ..evaluation.verify import local_distances
from ..world.model import World
from .anchor import ARC_STEP, LINE_STEP, anchor_regions, fit_anchor
from .body import Body, body_regions
from .gear_outcome import GearOutcome, GearSmoothing

__all__ = ["GearSmoothing", "GearOutcome", "smooth_gears", "paper_objective", "anchor_steps"]

#: Relative tolerance on the curvature bound of an accepted path.
KAPPA_TOL = 1e-9
#: Arc steps [rad] of the anchor tried with a footprint's regions, coarsest first: a segment
#: turning by ``step`` sweeps a body vertex ``|f| step`` sideways.
BODY_ARC_STEPS = tuple(ARC_STEP / 2**k for k in (2, 3, 4, 5, 6))
#: Longest arc step [rad] of the coarse anchor (:func:`anchor_steps`).
COARSE_ARC_STEP = 0.8
#: Step [m] between control points on the coarse anchor's lines.
COARSE_LINE_STEP = 2.0
#: How far inside the bound [relative] the coarse anchor's arcs peak.
COARSE_MARGIN = 0.01
#: Weight of the C2 chains' smoothness term (the jumps of the third derivative) in units of
#: the quadratic path's. Measured on the 19 gear routes of random-heading worlds 0..39 (curvature
#: sign changes per 10 m): x1 a median of 2.1 and 3 paths above 5, x4 1.3 and none, x10 1.3
#: and one; the length within 0.2 % of x1's.
CUBIC_SMOOTHNESS = 4.0


def paper_objective(P: np.ndarray, lam: float, smoothness: float = 0.0) -> float:
    """The PWB objective ``sum |P1 - P0|^2 + |P2 - P1|^2 + lam |P2 - P0|^2`` [m^2], plus
    ``smoothness`` times the squared jumps of ``B'' = 2 (P0 - 2 P1 + P2)`` across the joints
    (the smooth objective of :func:`~hybridplan.smoothing.pwb.build_pwb`)."""
    P = np.asarray(P, dtype=float)
    a, b, c = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 2] - P[:, 0]
    obj = float((a * a).sum() + (b * b).sum() + lam * (c * c).sum())
    if smoothness and len(P) > 1:
        J = np.diff(2.0 * (b - a), axis=0)
        obj += float(smoothness) * float((J * J).sum())
    return obj


def _admissible(P: np.ndarray, kappa: float) -> bool:
    return bool(np.all(quad_bezier_max_curvature(P) <= kappa * (1 + KAPPA_TOL)))


def anchor_steps(rho: float, kappa: float, body: Body | None) -> tuple[tuple, ...]:
    """The anchors tried for a gear segment, in order: groups of ``(arc step [rad], line
    step [m])``; the first step of a group that gives regions is smoothed, and the next
    group is tried only when that gives no path.

    Without a body the first group is the coarse anchor: arcs cut at the longest step whose
    peak curvature ``1 / (rho cos(step / 2))`` stays :data:`COARSE_MARGIN` inside the bound
    (at most :data:`COARSE_ARC_STEP`), lines at :data:`COARSE_LINE_STEP`; as many segments as
    the shape needs. Then the fine anchors (:data:`~.anchor.ARC_STEP` and its halves, lines
    at :data:`~.anchor.LINE_STEP`), whose control points stay closer to the route."""
    if body is not None:
        return (tuple((a, LINE_STEP) for a in BODY_ARC_STEPS),)
    fine = tuple((a, LINE_STEP) for a in (ARC_STEP, 0.5 * ARC_STEP, 0.25 * ARC_STEP))
    c = rho * kappa * (1.0 - COARSE_MARGIN)
    if c <= 1.0 / math.cos(0.5 * ARC_STEP):  # no room for a step longer than the fine one
        return (fine,)
    step = min(COARSE_ARC_STEP, 2.0 * math.acos(1.0 / c))
    return (((step, COARSE_LINE_STEP),), fine)


def _regions(world, seg, rho, body, steps):
    """The anchor and its regions, at the first ``(arc step, line step)`` of ``steps`` that
    gives them: ``(anchor, corridor or None, runs or the failing segment, arc step)``. Finer
    arc steps bring the control points closer to the route where it is tight; with a body they
    also narrow each segment's cone of headings, hence the swept footprint."""
    for arc, line in steps:
        anchor = fit_anchor(seg.states, seg.direction, rho, arc, line)
        A = anchor.control_points
        if body is None:
            corridor, runs = anchor_regions(world, A, world.clearance)
        else:
            corridor, runs = body_regions(world, A, seg.direction, body)
        if corridor is not None:
            break
    return anchor, corridor, runs, arc


def _smooth_one(
    world, seg, rho, lam, kappa, iterations, body=None, smoothness=0.0, degree=2, until=None
):
    """Smooth one gear segment from each group of :func:`anchor_steps` until one gives a
    path; returns ``(control points or None, GearSmoothing, regions, failure message)``.
    With ``degree`` > 2 the path is the C2 chain of :mod:`.gear_cubic` when one is found in
    the first regions built (``GearSmoothing.degree`` says which), else the quadratic one."""
    t0 = time.perf_counter()
    for steps in anchor_steps(rho, kappa, body):
        out = _smooth_from(
            world, seg, rho, lam, kappa, iterations, body, smoothness, steps, degree, until
        )
        if out[1] is not None:
            break
        if out[2]:  # regions were built and the C2 chain tried in them: quadratic from here
            degree = 2
    P, info, regions, msg = out
    if info is not None:
        info = dataclasses.replace(info, time=time.perf_counter() - t0)
    return P, info, regions, msg


def _smooth_from(
    world, seg, rho, lam, kappa, iterations, body, smoothness, steps, degree=2, until=None
):
    """:func:`_smooth_one` from the anchor of one group of steps (the curvature restriction
    stops after the iteration running at ``until``, a ``time.perf_counter()`` deadline)."""
    from .curvature import limit_curvature

    anchor, corridor, runs, arc = _regions(world, seg, rho, body, steps)
    A = anchor.control_points
    k_anchor = float(quad_bezier_max_curvature(A).max())
    if corridor is None:
        p = A[runs, 1]
        what = (
            f"the clearance {world.clearance:.3f} m"
            if body is None
            else f"the margin {body.margin:.3f} m with the footprint swept over its headings"
        )
        msg = f"the route comes closer than {what} near ({p[0]:.2f}, {p[1]:.2f})"
        return None, None, [], msg
    regions = [_vertices(h, b) for h, b in zip(corridor.H, corridor.b_in, strict=True)]
    obj_anchor = paper_objective(A, lam, smoothness)
    why = ""
    if degree > 2:
        from .gear_cubic import cubic_gear_segment

        cub = cubic_gear_segment(
            corridor, runs, (A[0, 0], A[-1, 2]), (anchor.start_yaw, anchor.goal_yaw), lam, kappa,
            heading_min=0.5 * anchor.leg_min * 2.0 / degree,
            smoothness=CUBIC_SMOOTHNESS * smoothness, P_init=A,
            degree=degree, iterations=iterations,
        )  # fmt: skip
        if cub.points is not None:
            info = GearSmoothing(
                direction=seg.direction,
                n_segments=len(cub.points),
                n_regions=len(corridor),
                source="optimised",
                iterations=cub.iterations,
                anchor_objective=obj_anchor,
                objective=cub.objective,
                anchor_max_curvature=k_anchor,
                max_curvature=cub.curvature_bound,
                time=0.0,
                cones=_cone_widths(corridor),
                arc_step=arc,
                degree=degree,
            )
            return cub.points, info, regions, ""
        why = cub.why
    best = (A, "anchor") if _admissible(A, kappa) else (None, "none")
    out = limit_curvature(
        corridor,
        A[0, 0],
        A[-1, 2],
        lam,
        runs,
        (anchor.start_yaw, anchor.goal_yaw),
        kappa,
        A,
        iterations=iterations,
        heading_min=0.5 * anchor.leg_min,
        smoothness=smoothness,
        until=until,
    )
    its = out.iterations
    if out.curve is not None:
        C = out.curve.control_points
        if _admissible(C, kappa) and (
            best[0] is None or paper_objective(C, lam, smoothness) < obj_anchor - 1e-9
        ):
            best = (C, "optimised")
    P, source = best
    if P is None:
        k = quad_bezier_max_curvature(A)
        p = A[int(np.argmax(k)), 1]
        return (
            A,
            None,
            regions,
            (
                f"no path within the curvature limit {kappa:.3f} 1/m: the anchor peaks at "
                f"{k.max():.3f} 1/m near ({p[0]:.2f}, {p[1]:.2f})"
            ),
        )
    info = GearSmoothing(
        direction=seg.direction,
        n_segments=len(P),
        n_regions=len(corridor),
        source=source,
        iterations=its,
        anchor_objective=obj_anchor,
        objective=paper_objective(P, lam, smoothness),
        anchor_max_curvature=k_anchor,
        max_curvature=float(quad_bezier_max_curvature(P).max()),
        time=0.0,
        cones=_cone_widths(corridor),
        arc_step=arc,
        cubic=why,
    )
    return P, info, regions, ""


def _cone_widths(corridor) -> tuple[float, ...]:
    """Full width [rad] of each region's cone of headings (empty for the disc's regions)."""
    return tuple(2.0 * c[1] for c in corridor.cones) if corridor.cones else ()


def _vertices(H: np.ndarray, b: np.ndarray) -> list:
    """Vertices of the bounded region ``{x : H x <= b}``."""
    from ..geometry import clip_convex

    big = 1e6 * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return clip_convex(big, H, b).tolist()


def _dense_clearance(
    world: World, P: np.ndarray, direction: int, body: Body | None, spacing: float = 0.01
) -> tuple[float, int]:
    """Smallest distance [m] of dense samples of ``P`` to the obstacles (of the body at the
    poses along it, with a footprint), and its segment."""
    if body is not None:
        from ..evaluation.footprint import curve_poses, smallest_clearance

        curve = BezierCurve(P, directions=np.full(len(P), direction))
        poses = curve_poses(curve, body.footprint, spacing)
        d, k = smallest_clearance(world, poses)  # footprint_clearances' smallest, first
        near = np.linalg.norm(P[:, 1] - poses[k, :2], axis=1)
        return d, int(np.argmin(near))
    curve = BezierCurve(P)
    per = int(np.clip(np.ceil(curve.length / len(P) / spacing), 8, 400))
    pts = curve.sample(per)
    d = local_distances(world, pts)  # world.distance_to_obstacles(pts), the same values
    k = int(np.argmin(d))
    return float(d[k]), min(k // per, len(P) - 1)


def smooth_gears(
    world: World,
    route,
    lam: float | None = None,
    kappa_limit: float | None = None,
    iterations: int = 8,
    body: Body | None = None,
    dense_check: bool = True,
    smoothness: float | None = None,
    degree: int = 2,
    until: float | None = None,
) -> GearOutcome:
    """Smooth every gear segment of ``route`` into a PWB path within the curvature limit.

    Parameters
    ----------
    world : World
    route : GearRoute
        From :func:`hybridplan.routing.gears.plan_gear_route`.
    lam : float, optional
        Weight lambda of the objective (default ``world.lam``).
    kappa_limit : float, optional
        Curvature bound [1/m] (default ``world.robot.kappa_max``).
    iterations : int
        Most convex programs per gear segment.
    body : Body, optional
        Regions that know the heading (:func:`~hybridplan.smoothing.body.body_regions`):
        the footprint keeps ``body.margin`` at every pose. None: the disc, every point of
        the curve keeps ``world.clearance``.
    dense_check : bool
        Measure dense samples of the result (below); False leaves that to the caller's own
        independent check (the regions guarantee it).
    smoothness : float, optional
        Weight of the smoothness term (default ``world.smoothness_weight``, as the plain path).
    degree : {2, 3}
        3: each gear segment a cubic C2 chain (:mod:`.gear_cubic`) in the same regions; when
        one gear segment has none, every gear segment keeps its quadratic path
        (``degree_fallback`` says why). With a body every leg keeps to its region's cone.
    until : float, optional
        A deadline (a ``time.perf_counter()`` value): each gear segment's curvature
        restriction stops after the iteration running then.

    Returns
    -------
    GearOutcome
        ``ok`` only when every segment's peak curvature (exact for quadratic segments, a
        rigorous bound for higher degrees) is within the bound and dense
        samples (1 cm) of the curve keep ``world.clearance`` (with a body: the footprint at
        poses along the curve keeps the margin; shapely); otherwise the reason, the place
        and the best curve found.
    """
    t0 = time.perf_counter()
    lam = world.lam if lam is None else float(lam)
    kappa = world.robot.kappa_max if kappa_limit is None else float(kappa_limit)
    w = world.smoothness_weight if smoothness is None else float(smoothness)
    parts, gears, regions = [], [], []
    for k, seg in enumerate(route.segments):
        P, info, regs, msg = _smooth_one(
            world, seg, route.rho, lam, kappa, iterations, body, w, degree, until
        )
        regions.append(regs)
        if info is None:
            partial = _concat(parts + ([P] if P is not None else []), route, len(parts) + 1)
            gear = "reverse" if seg.direction < 0 else "forward"
            reason = "clearance" if P is None else "curvature"
            return GearOutcome(
                "infeasible",
                reason,
                f"gear segment {k} ({gear}): {msg}",
                partial,
                kappa,
                np.inf if partial is None else partial.max_curvature,
                tuple(gears),
                tuple(regions),
                time=time.perf_counter() - t0,
            )
        parts.append(P)
        gears.append(info)
        if info.degree != degree:  # no C2 chain here: quadratic segments from here on
            degree = 2
    fallback = ""
    if any(g.cubic for g in gears):  # a C2 chain was asked for and not found
        k = next(i for i, g in enumerate(gears) if g.cubic)
        fallback = f"gear segment {k}: {gears[k].cubic}"
        for i, seg in enumerate(route.segments):  # every gear segment quadratic, then
            if gears[i].degree == 2:
                continue
            P, info, regions[i], msg = _smooth_one(
                world, seg, route.rho, lam, kappa, iterations, body, w
            )
            if info is None:  # only the C2 chain was found here: no path of one degree
                return GearOutcome(
                    "infeasible", "curvature", f"gear segment {i}: {msg} ({fallback})", None,
                    kappa, np.inf, tuple(gears), tuple(regions), time=time.perf_counter() - t0,
                )  # fmt: skip
            parts[i], gears[i] = P, info
    curve = _concat(parts, route, len(parts))
    # quadratic: exact; higher degrees: the rigorous bounds of the returned chains
    kmax = curve.max_curvature if curve.degree == 2 else max(g.max_curvature for g in gears)
    status, reason, message = "ok", "", "ok"
    need = world.clearance if body is None else body.margin
    for k, P in enumerate(parts if dense_check else ()):
        dmin, i = _dense_clearance(world, P, route.segments[k].direction, body)
        if dmin < need - 1e-6:  # the regions should make this impossible
            p = P[i, 1]
            status, reason = "infeasible", "clearance"
            what = "the curve" if body is None else "the body along the curve"
            message = (
                f"gear segment {k}: {what} comes to {dmin:.4f} m of an obstacle near "
                f"({p[0]:.2f}, {p[1]:.2f}) (required {need:.4f} m)"
            )
            break
    if status == "ok" and kmax > kappa * (1 + KAPPA_TOL):
        status, reason, message = "infeasible", "curvature", f"peak curvature {kmax:.4g} 1/m"
    return GearOutcome(
        status,
        reason,
        message,
        curve,
        kappa,
        kmax,
        tuple(gears),
        tuple(regions),
        None,
        time.perf_counter() - t0,
        degree=curve.degree,
        degree_fallback=fallback,
    )


def _concat(parts: list, route, n: int) -> BezierCurve | None:
    """The gear segments' control points as one curve with per-segment directions."""
    if not parts:
        return None
    dirs = np.concatenate(
        [np.full(len(P), route.segments[k].direction) for k, P in enumerate(parts[:n])]
    )
    return BezierCurve(np.concatenate(parts[:n]), directions=dirs)
