"""Choose the corridor and run the smoother: the PWL QP, or the PWB QP with its curvature
restriction and the nonlinear baselines. Used by :mod:`hybridplan.pipeline`."""

from __future__ import annotations

import time

import numpy as np

from ..cells.decomposition import Decomposition
from ..world.model import World

__all__ = ["smooth_in_cells", "pwb_corridor", "region_vertices", "infeasible_cell"]


def region_vertices(H: np.ndarray, b: np.ndarray) -> list:
    """Vertices of the bounded region ``{x : H x <= b}`` (for plots and result.json)."""
    from ..geometry import clip_convex

    big = 1e6 * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return clip_convex(big, H, b).tolist()


def smooth_in_cells(
    world: World,
    dec: Decomposition,
    cells: list[int],
    method: str,
    lam: float,
    curvature_limit: bool,
    metrics: dict,
    corridor_kind: str = "regions",
    segment_length: float = 1.0,
    curvature_factor: float = 1.0,
    region_extra: float = 1.0,
    margin: float = 0.0,
    curvature_retries: bool = True,
):
    """Smooth a path through the cell sequence ``cells`` of ``dec``.

    Parameters
    ----------
    world, dec, cells
        The problem, its (eroded) decomposition and the route's cell sequence.
    method : {"pwb", "pwl", "pwb-nl", "pwl-nl"}
    lam : float
        Weight lambda of the PWB objective.
    curvature_limit : bool
        Bound the PWB curvature by ``curvature_factor * kappa_max`` when the plain QP exceeds it.
    metrics : dict
        Filled with sizes, solver, timings and curvature outcomes.
    corridor_kind : {"regions", "cells"}
        Overlapping convex regions along the route (default) or the cells themselves.
    segment_length : float
        About one Bezier segment per this many metres of region [m].
    region_extra : float
        Extra clearance, in turning radii, that the straightened route keeps where it can.
    margin : float
        0 for cells of the eroded free space; otherwise the paper's safe polytopes: the rows
        of exact cells shifted by this margin [m] (released on entry/exit edges).
    curvature_retries : bool
        When the curvature restriction fails, try it again with the other segment counts.

    Returns
    -------
    (curve or None, message)
    """
    from .corridor import make_corridor

    corridor = make_corridor(dec, cells, margin)
    start, goal = world.start.xy, world.goal.xy
    if method in ("pwl", "pwl-nl"):
        from .pwl import solve_pwl

        sol, curve, qp = solve_pwl(corridor, start, goal, margin)
        metrics.update(
            **qp.sizes(),
            qp_solver=sol.solver,
            qp_build_time=qp.build_time,
            qp_solve_time=sol.solve_time,
        )
        if method == "pwl-nl" and curve is not None:
            from .nonlinear import solve_pwl_nl

            curve, info = solve_pwl_nl(corridor, start, goal, curve)
            metrics.update(info)
        if curve is None:
            return None, f"the PWL QP is {sol.status} in the chosen cells"
        return curve, "ok"
    from .pwb import build_pwb, paper_counts, solve_pwb

    curve = None
    used, tries, corridor_kind = pwb_corridor(
        world, corridor, corridor_kind, segment_length, region_extra, metrics
    )
    kmax = world.robot.kappa_max
    yaws = (world.start.yaw, world.goal.yaw)
    wsm = world.smoothness_weight

    def build(pc, hmin: float):  # the plain PWB QP of the corridor with counts pc
        return build_pwb(used, start, goal, lam, pc, *yaws, heading_min=hmin, smoothness=wsm)

    def record_sizes(prob) -> None:  # sizes of the QP and of the paper's formulation
        pv, pe, pi = paper_counts(used, prob.seg)
        metrics.update(**prob.qp.sizes(), paper_n_variables=pv, paper_n_constraints=pe + pi)

    for per_cell in tries:
        # heading legs at least a turning radius long when the corridor allows it
        # never 0: a zero-length heading leg would leave the pose in another direction
        for hmin in (1.0 / kmax, 0.25 / kmax, 0.02 / kmax):
            prob = build(per_cell, hmin)
            sol, curve = solve_pwb(prob)
            if curve is not None:
                break
            if world.start.yaw is None and world.goal.yaw is None:
                break
        if curve is not None:
            break
    metrics["heading_min"] = hmin
    metrics["corridor"] = corridor_kind
    if curve is None:
        where = infeasible_cell(corridor, dec)
        return None, (
            f"the PWB QP is {sol.status} (confirmed by an LP) in the {corridor_kind} "
            f"corridor; {where}"
        )
    per_cell = np.asarray(per_cell).tolist()
    qp = prob.qp
    record_sizes(prob)
    metrics.update(
        qp_solver=sol.solver,
        segments_per_cell=per_cell,
        qp_build_time=qp.build_time,
        qp_solve_time=sol.solve_time,
        plain_max_curvature=curve.max_curvature,
    )
    if curvature_limit and curve.max_curvature > kmax * curvature_factor:
        from .curvature import limit_curvature

        t1 = time.perf_counter()
        # more segments give the chain more room to turn: try the later counts too
        later = [np.asarray(pc) for pc in tries[tries_index(tries, per_cell) :]]
        if not curvature_retries:
            later = later[:1]
        out = None
        for pc in later:
            plain = prob  # the plain QP with these counts; its optimum is the start point
            if out is not None:
                plain = build(pc, hmin)
                _, c2 = solve_pwb(plain)
                if c2 is None:
                    continue
                P_start = c2.control_points
            else:
                P_start = curve.control_points
            out = limit_curvature(
                used,
                start,
                goal,
                lam,
                pc,
                *yaws,
                kmax * curvature_factor,
                P_start,
                heading_min=hmin,
                smoothness=wsm,
            )
            if out.curve is not None:
                metrics["segments_per_cell"] = np.asarray(pc).tolist()
                if plain is not prob:  # sizes of the QP with these counts (already built)
                    prob = plain
                    record_sizes(prob)
                break
        metrics["curvature_iterations"] = out.iterations
        metrics["curvature_time"] = time.perf_counter() - t1
        if out.curve is not None:
            curve = out.curve
            metrics["curvature_limited"] = True
        else:
            metrics["curvature_limited"] = False
            if out.where is not None:
                metrics["curvature_blocked_at"] = list(out.where)
    if method == "pwb-nl":  # the paper's ideal objective, warm-started from the QP's path
        from .nonlinear import solve_pwb_nl

        curve, info = solve_pwb_nl(prob, curve, lam=10.0 / 11.0, kappa_ref=kmax)
        metrics.update(info)
    return curve, "ok"


def pwb_corridor(
    world: World,
    corridor,
    corridor_kind: str = "regions",
    segment_length: float = 1.0,
    region_extra: float = 1.0,
    metrics: dict | None = None,
):
    """The corridor the PWB QP runs in and the segment counts to try, in order.

    With ``corridor_kind="regions"``: overlapping safe regions along the route through the
    shared edges' midpoints of ``corridor`` (about one segment per ``segment_length`` metres,
    2 to 12 per region); otherwise, or when no region can be built, the cells themselves with
    1, 2 and 3 segments each.

    Returns
    -------
    (Corridor, list of segment counts, kind)
        ``kind`` is ``"regions"`` or ``"cells"``; ``metrics`` (when given) receives the
        regions' vertices and count.
    """
    from .regions import region_corridor

    start, goal = world.start.xy, world.goal.xy
    if corridor_kind == "regions":
        # through the middles of the shared edges: away from the corners a PWL path hugs
        pts_r = np.vstack([start, *[e.mean(axis=0) for e in corridor.portals], goal])
        rc = region_corridor(
            world,
            pts_r,
            world.clearance,
            heading_length=1.0 / world.robot.kappa_max,
            extra=region_extra / world.robot.kappa_max,
        )
        if rc is not None:
            rcor, rroute, heading = rc
            lens = np.linalg.norm(np.diff(rroute, axis=0), axis=1)
            base = np.clip(np.ceil(lens / segment_length), 2, 12).astype(int)
            # one segment along a heading lets its first leg follow the yaw without folding
            # back; two give the chain more room to turn: the curvature stage tries both
            single = base.copy()
            single[heading] = 1
            tries = [base, single, 2 * base] if heading.any() else [base, 2 * base]
            if metrics is not None:
                metrics["regions"] = [
                    region_vertices(h, b) for h, b in zip(rcor.H, rcor.b_in, strict=True)
                ]
                metrics["n_regions"] = len(rcor)
            return rcor, tries, "regions"
    # the paper's corridor: the cells themselves, 1..3 segments each
    return corridor, [1, 2, 3], "cells"


def tries_index(tries: list, per_cell) -> int:
    """Position of ``per_cell`` in the list of segment counts ``tries``."""
    for k, t in enumerate(tries):
        if np.array_equal(np.asarray(t), np.asarray(per_cell)):
            return k
    return len(tries) - 1


def infeasible_cell(corridor, dec: Decomposition) -> str:
    """A place to name when the QP is infeasible: the smallest cell of the sequence."""
    c = corridor.cells
    if len(c) <= 1:
        return "the start/goal cell cannot hold a segment with the required headings"
    areas = [dec.cells[i].area for i in c]
    k = int(np.argmin(areas))
    p = dec.cells[c[k]].centroid
    return (
        f"the tightest cell of the sequence is cell {c[k]} near ({p[0]:.2f}, {p[1]:.2f}) m "
        f"({areas[k]:.3f} m^2)"
    )
