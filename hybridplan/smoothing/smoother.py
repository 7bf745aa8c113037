"""Choose the corridor and run the smoother: the PWL QP, or the PWB QP with its curvature
restriction and the nonlinear baselines. Used by :mod:`hybridplan.pipeline`."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..cells.decomposition import Decomposition
from ..curves import BezierCurve, Polyline
from ..world.model import World

__all__ = [
    "SmoothSettings",
    "Smoothing",
    "smooth_in_cells",
    "pwb_corridor",
    "region_vertices",
    "infeasible_cell",
]


def region_vertices(H: np.ndarray, b: np.ndarray) -> list:
    """Vertices of the bounded region ``{x : H x <= b}`` (for plots and result.json)."""
    from ..geometry import clip_convex

    big = 1e6 * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return clip_convex(big, H, b).tolist()


#: About one Bezier segment per this many metres of safe region [m].
SEGMENT_LENGTH = 1.0
#: Extra clearance, in turning radii, that the straightened route keeps where it can.
REGION_EXTRA = 1.0


@dataclass(frozen=True)
class SmoothSettings:
    """What the smoother is asked for.

    Attributes
    ----------
    method : {"pwb", "pwl", "pwb-nl", "pwl-nl"}
    lam : float
        Weight lambda of the PWB objective.
    curvature_limit : bool
        Bound the PWB curvature by ``kappa_max`` when the plain QP exceeds it.
    paper : bool
        The paper's safe polytopes: the cells themselves as the corridor, their exact rows
        shifted by the margin (released on entry/exit edges); else overlapping safe regions
        along the route through cells of the eroded free space.
    curvature_retries : bool
        When the curvature restriction fails with the first segment counts, try the later
        ones too.
    until : float or None
        A ``time.perf_counter()`` deadline: the curvature restriction stops its iterations
        and segment counts there (its best admissible path so far, if any, is kept).
    nl_solver : {"ipopt", "slsqp"}
        Solver of the nonlinear baselines (:mod:`.nonlinear`).
    degree : {2, 3}
        Degree of the PWB segments: 2, the paper's quadratic segments joined C1; 3, cubic
        segments joined C2 (curvature continuous, :mod:`.cubic`), with the quadratic path as
        the fallback when no (curvature-bounded) cubic path is found (``degree_fallback``
        in ``info``).
    """

    method: str
    lam: float
    curvature_limit: bool
    paper: bool = False
    curvature_retries: bool = True
    until: float | None = None
    nl_solver: str = "ipopt"
    degree: int = 2


@dataclass(frozen=True, eq=False)
class Smoothing:
    """The smoother's answer for one cell sequence.

    Attributes
    ----------
    curve : BezierCurve or Polyline or None
        The path (None when the QP is infeasible in these cells).
    message : str
        ``"ok"``, or why there is no path (names the place).
    info : dict
        Sizes of the QP (and of the paper's formulation), solver, build/solve times [s],
        corridor kind and regions, the curvature outcome (``plain_max_curvature``,
        ``curvature_limited``, ``curvature_blocked_at``, ...): the ``metrics`` keys of
        ``result.json`` that this stage owns.
    """

    curve: BezierCurve | Polyline | None
    message: str
    info: dict

    @property
    def unbounded(self) -> bool:
        """The curvature restriction ran and found no admissible path."""
        return self.info.get("curvature_limited") is False


def smooth_in_cells(
    world: World, dec: Decomposition, cells: list[int], settings: SmoothSettings
) -> Smoothing:
    """Smooth a path through the cell sequence ``cells`` of ``dec``.

    Parameters
    ----------
    world, dec, cells
        The problem, its decomposition (of the eroded free space, or of the exact free space
        with ``settings.paper``) and the route's cell sequence.
    settings : SmoothSettings

    Returns
    -------
    Smoothing
    """
    from .corridor import make_corridor

    margin = world.clearance if settings.paper else 0.0
    corridor = make_corridor(dec, cells, margin)
    info: dict = {}
    if settings.method in ("pwl", "pwl-nl"):
        curve, msg = _smooth_pwl(world, corridor, settings, margin, info)
    else:
        curve, msg = _smooth_pwb(world, dec, corridor, settings, info)
    return Smoothing(curve, msg, info)


def _smooth_pwl(world: World, corridor, settings: SmoothSettings, margin: float, info: dict):
    from .pwl import solve_pwl

    start, goal = world.start.xy, world.goal.xy
    sol, curve, qp = solve_pwl(corridor, start, goal, margin)
    info.update(
        **qp.sizes(),
        qp_solver=sol.solver,
        qp_build_time=qp.build_time,
        qp_solve_time=sol.solve_time,
    )
    if settings.method == "pwl-nl" and curve is not None:
        from .nonlinear import solve_pwl_nl

        curve, nl = solve_pwl_nl(corridor, start, goal, curve, solver=settings.nl_solver)
        info.update(nl)
    if curve is None:
        return None, f"the PWL QP is {sol.status} in the chosen cells"
    return curve, "ok"


@dataclass(frozen=True, eq=False)
class _PWBSetup:
    """The PWB problem family of one corridor: the corridor used, the segment counts to try
    and the fixed data of every build (``kept``: the parts that the degree-n builds share,
    :func:`~hybridplan.smoothing.cubic.build_cubic`)."""

    world: World
    used: object  # Corridor
    tries: list
    lam: float
    kept: dict = field(default_factory=dict, repr=False)

    def build(self, per_cell, hmin: float):
        """The plain PWB QP with segment counts ``per_cell`` and heading legs >= ``hmin``."""
        from .pwb import build_pwb

        w = self.world
        return build_pwb(
            self.used, w.start.xy, w.goal.xy, self.lam, per_cell, w.start.yaw, w.goal.yaw,
            heading_min=hmin, smoothness=w.smoothness_weight,
        )  # fmt: skip

    def record_sizes(self, prob, info: dict) -> None:
        """Sizes of the QP and of the paper's formulation of the same curve."""
        from .pwb import paper_counts

        pv, pe, pi = paper_counts(self.used, prob.seg)
        info.update(**prob.qp.sizes(), paper_n_variables=pv, paper_n_constraints=pe + pi)


def _smooth_pwb(world: World, dec: Decomposition, corridor, settings: SmoothSettings, info):
    from .pwb import solve_pwb

    kmax = world.robot.kappa_max
    used, tries, kind = pwb_corridor(world, corridor, "cells" if settings.paper else "regions")
    if kind == "regions":
        info["regions"] = [region_vertices(h, b) for h, b in zip(used.H, used.b_in, strict=True)]
        info["n_regions"] = len(used)
    setup = _PWBSetup(world, used, tries, settings.lam)
    waiting = None  # why a higher degree waits for the quadratic path (None: it does not)
    if settings.degree != 2 and settings.method == "pwb":
        # the plain chain when it is within the bound; else first the chain from the bounded
        # quadratic path (QUADRATIC_FIRST), then the chain's own restriction
        cubic, waiting = _smooth_cubic(setup, settings, info, restrict=False)
        if cubic is not None:
            info["corridor"] = kind
            return cubic, "ok"
        if waiting != QUADRATIC_FIRST:
            info.update(degree=2, degree_fallback=waiting)
    curve = None
    for per_cell in tries:
        # heading legs at least a turning radius long when the corridor allows it
        # never 0: a zero-length heading leg would leave the pose in another direction
        for hmin in (1.0 / kmax, 0.25 / kmax, 0.02 / kmax):
            prob = setup.build(per_cell, hmin)
            sol, curve = solve_pwb(prob)
            if curve is not None:
                break
            if world.start.yaw is None and world.goal.yaw is None:
                break
        if curve is not None:
            break
    info["heading_min"] = hmin
    info["corridor"] = kind
    if curve is None:
        where = infeasible_cell(corridor, dec)
        return None, (
            f"the PWB QP is {sol.status} (confirmed by an LP) in the {kind} corridor; {where}"
        )
    per_cell = np.asarray(per_cell).tolist()
    setup.record_sizes(prob, info)
    info.update(
        qp_solver=sol.solver,
        segments_per_cell=per_cell,
        qp_build_time=prob.qp.build_time,
        qp_solve_time=sol.solve_time,
        plain_max_curvature=curve.max_curvature,
    )
    if settings.curvature_limit and curve.max_curvature > kmax:
        curve, prob = _bound_curvature(setup, prob, curve, per_cell, hmin, settings, info)
    if waiting is not None and curve.max_curvature <= kmax * (1 + 1e-9):
        cubic = _cubic_from_quadratic(setup, curve, info["segments_per_cell"], hmin, settings)
        if cubic is not None:  # the C2 chain after all, from the bounded quadratic path
            info.update(degree=settings.degree, degree_from="quadratic")
            info.pop("degree_fallback", None)
            return cubic, "ok"
    if waiting == QUADRATIC_FIRST:  # not from the quadratic path: the plain chain's turn
        cubic, why = _smooth_cubic(setup, settings, sub := {})
        if cubic is not None:
            info.update(sub)
            return cubic, "ok"
        info.update(degree=2, degree_fallback=why)
    if settings.method == "pwb-nl":  # the paper's ideal objective, warm-started from the QP's
        from .nonlinear import solve_pwb_nl

        curve, nl = solve_pwb_nl(
            prob, curve, lam=10.0 / 11.0, kappa_ref=kmax, solver=settings.nl_solver
        )
        info.update(nl)
    return curve, "ok"


#: What :func:`_smooth_cubic` answers, without the restriction, when the plain chain peaks
#: above the curvature limit: and the chain is first made from the bounded
#: quadratic path, then by its own restriction from the plain chain. Measured with degree 3
#: on 32 worlds (random, random-heading, bundled, aisle) against the chain's own restriction
#: first: lengths within 1.02 times degree 2's on 31 of 32 worlds instead of 28 (office
#: 1.056 -> 1.006, heading0 1.041 -> 0.998), the slowest smoothing 5.9 -> 2.5 times degree
#: 2's (heading4; narrow_passage 3.7 -> 2.2).
QUADRATIC_FIRST = "quadratic first"


def _fewer_at_ends(pc, first) -> bool:
    """Whether the regions' segment counts ``pc`` have fewer segments than ``first`` in the
    first or in the last region (True for the cells' scalar counts: those are all tried).

    Where the first count's restriction ends blocked at a heading segment held at its
    smallest leg (:attr:`~hybridplan.smoothing.curvature.CurvatureOutcome.held_heading`: the
    pose's room, not the route's), the later counts without fewer segments at the ends are
    not tried: more segments give the chain room to turn along the route, not next to the
    pose, where the leg stays held. Measured with every count run: see
    ``docs/concepts.md``.
    """
    pc, first = np.atleast_1d(pc), np.atleast_1d(first)
    if pc.size == 1 or first.size == 1:
        return True
    return bool(pc[0] < first[0] or pc[-1] < first[-1])


def _bound_curvature(setup: _PWBSetup, prob, curve, per_cell, hmin, settings, info):
    """The curvature restriction from the plain optimum ``curve`` (segment counts
    ``per_cell``), then (with ``settings.curvature_retries``) the later counts; returns the
    bounded curve and its plain problem, or the plain ones when no count works."""
    from .curvature import limit_curvature
    from .pwb import solve_pwb

    w = setup.world
    kmax = w.robot.kappa_max
    t1 = time.perf_counter()
    # more segments give the chain more room to turn: try the later counts too
    later = [np.asarray(pc) for pc in setup.tries[tries_index(setup.tries, per_cell) :]]
    if not settings.curvature_retries:
        later = later[:1]
    out = None
    first = None  # the first count's outcome
    for pc in later:
        if out is not None and settings.until is not None and time.perf_counter() > settings.until:
            break  # the deadline: no later counts
        if first is not None and first.held_heading and not _fewer_at_ends(pc, later[0]):
            continue  # as many segments along the held heading (see _fewer_at_ends)
        plain = prob  # the plain QP with these counts; its optimum is the start point
        if out is not None:
            plain = setup.build(pc, hmin)
            _, c2 = solve_pwb(plain)
            if c2 is None:
                continue
            P_start = c2.control_points
        else:
            P_start = curve.control_points
        out = limit_curvature(
            setup.used, w.start.xy, w.goal.xy, setup.lam, pc, (w.start.yaw, w.goal.yaw),
            kmax, P_start, heading_min=hmin, smoothness=w.smoothness_weight,
            until=settings.until,
        )  # fmt: skip
        first = out if first is None else first
        if out.curve is not None:
            info["segments_per_cell"] = np.asarray(pc).tolist()
            if plain is not prob:  # sizes of the QP with these counts (already built)
                prob = plain
                setup.record_sizes(prob, info)
            break
    info["curvature_iterations"] = out.iterations
    info["curvature_time"] = time.perf_counter() - t1
    if out.curve is not None:
        info["curvature_limited"] = True
        return out.curve, prob
    info["curvature_limited"] = False
    if out.where is not None:
        info["curvature_blocked_at"] = list(out.where)
    return curve, prob


def _smooth_cubic(setup: _PWBSetup, settings: SmoothSettings, info: dict, restrict=True):
    """The degree-``settings.degree`` (C2 for cubics) path in the corridor of ``setup``, or
    ``(None, why)`` when the plain QP has no solution or no curvature-bounded path is found
    (the caller then smooths with quadratic segments); without ``restrict``, ``(None,``
    :data:`QUADRATIC_FIRST` ``)`` where the plain chain needs the curvature restriction.
    Fills ``info`` on success only. A
    corridor with heading cones (a footprint's) keeps every leg of every segment in its
    region's cone, in the plain QP and in the curvature restriction alike
    (:func:`~hybridplan.smoothing.cubic.build_cubic`)."""
    from .cubic import build_cubic, curvature_bound_ok, solve_cubic
    from .cubic_curvature import limit_curvature_cubic

    w = setup.world
    kmax = w.robot.kappa_max
    n = int(settings.degree)
    ends, yaws = (w.start.xy, w.goal.xy), (w.start.yaw, w.goal.yaw)
    t0 = time.perf_counter()
    curve = prob = sol = None
    k_first = 0
    for k_first, per_cell in enumerate(setup.tries):  # noqa: B007
        for hmin in (1.0 / kmax, 0.25 / kmax, 0.02 / kmax):
            prob = build_cubic(
                setup.used, *ends, setup.lam, per_cell, *yaws,
                heading_min=hmin, smoothness=w.smoothness_weight, degree=n, kept=setup.kept,
            )  # fmt: skip
            sol, curve = solve_cubic(prob)
            if curve is not None or (w.start.yaw is None and w.goal.yaw is None):
                break
        if curve is not None:
            break
    if curve is None:
        return None, f"the degree-{n} QP is {sol.status} in the corridor"
    plain_time = time.perf_counter() - t0
    bounded = not settings.curvature_limit or curvature_bound_ok(curve, kmax)
    if not bounded and not restrict:
        return None, QUADRATIC_FIRST
    found = {
        **prob.qp.sizes(),
        "degree": n,
        "qp_solver": sol.solver,
        "segments_per_cell": np.asarray(per_cell).tolist(),
        "qp_build_time": prob.qp.build_time,
        "qp_solve_time": sol.solve_time,
        "heading_min": hmin,
        "plain_max_curvature": curve.max_curvature,
        "plain_time": plain_time,
    }
    if not bounded:
        t1 = time.perf_counter()
        later = setup.tries[k_first:] if settings.curvature_retries else setup.tries[k_first:][:1]
        out = None
        for j, pc in enumerate(later):
            P_start = curve.control_points
            if j > 0:
                p2 = build_cubic(
                    setup.used, *ends, setup.lam, pc, *yaws,
                    heading_min=hmin, smoothness=w.smoothness_weight, degree=n,
                    kept=setup.kept,
                )  # fmt: skip
                _, c2 = solve_cubic(p2)
                if c2 is None:
                    continue
                P_start = c2.control_points
            out = limit_curvature_cubic(
                setup.used, ends, setup.lam, pc, yaws, kmax, P_start,
                heading_min=hmin, smoothness=w.smoothness_weight, kept=setup.kept,
            )  # fmt: skip
            if out.curve is not None:
                found["segments_per_cell"] = np.asarray(pc).tolist()
                break
        if out is None or out.curve is None:
            where = (
                ""
                if out is None or out.where is None
                else (f" (slack left near ({out.where[0]:.2f}, {out.where[1]:.2f}) m)")
            )
            return None, f"no degree-{n} path within the curvature limit{where}"
        found.update(
            curvature_iterations=out.iterations,
            curvature_time=time.perf_counter() - t1,
            curvature_limited=True,
        )
        curve = out.curve
    info.update(found)
    return curve, "ok"


#: Length, in times the bounded quadratic path's, above which the chain made from it is
#: also made with every segment halved (the shorter chain is kept). Measured on the
#: quadratic-first worlds of the degree benchmark (narrow_passage, office, parking, random2,
#: random-heading worlds 0, 1, 4, 6, 7, 8): with the quadratic path's counts 0.9991 to
#: 1.0246 times its length, halved 0.9809 to 0.9970, and one program each; but 0.9 to 3.2
#: times the time (7 to 17 ms against 4 to 11 ms).
HALVE_ABOVE = 1.02


def _cubic_from_quadratic(setup: _PWBSetup, curve, per_cell, hmin: float, settings):
    """The degree-``settings.degree`` chain found by the cubic curvature restriction started
    from the bounded quadratic path ``curve`` raised to that degree (the same curve: within
    the bound, only C1), with its segment counts; where that chain is longer than
    :data:`HALVE_ABOVE` times ``curve`` (its sequence ends at the first admissible iterate
    that is), also from ``curve`` with each segment halved, and the shorter chain is
    returned; None when no iterate is within the bound. Its first and last legs are at least
    2/3 of ``hmin`` (the raised curve's are; 1/3 halved)."""
    from .cubic_curvature import limit_curvature_cubic
    from .gear_cubic import elevate, halve

    w = setup.world
    n = int(settings.degree)
    P, counts, legs = curve.control_points, np.asarray(per_cell), hmin * 2.0 / n
    chains, longest = [], HALVE_ABOVE * curve.length
    for k in range(2):
        out = limit_curvature_cubic(
            setup.used, (w.start.xy, w.goal.xy), setup.lam, counts, (w.start.yaw, w.goal.yaw),
            w.robot.kappa_max, elevate(P, n), heading_min=legs,
            smoothness=w.smoothness_weight, kept=setup.kept, stop_exact=True,
            longer_than=longest if k == 0 else None,
        )  # fmt: skip
        if out.curve is not None:
            chains.append(out.curve)
            if out.curve.length <= longest:
                break
        P, counts, legs = halve(P), 2 * counts, legs / 2.0
    return min(chains, key=lambda c: c.length, default=None)


def pwb_corridor(world: World, corridor, corridor_kind: str = "regions"):
    """The corridor the PWB QP runs in and the segment counts to try, in order.

    With ``corridor_kind="regions"``: overlapping safe regions along the route through the
    shared edges' midpoints of ``corridor`` (about one segment per :data:`SEGMENT_LENGTH`
    metres, 2 to 12 per region); otherwise, or when no region can be built, the cells
    themselves with 1, 2 and 3 segments each.

    Returns
    -------
    (Corridor, list of segment counts, kind)
        ``kind`` is ``"regions"`` or ``"cells"``.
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
            extra=REGION_EXTRA / world.robot.kappa_max,
        )
        if rc is not None:
            rcor, rroute, heading = rc
            lens = np.linalg.norm(np.diff(rroute, axis=0), axis=1)
            base = np.clip(np.ceil(lens / SEGMENT_LENGTH), 2, 12).astype(int)
            # one segment along a heading lets its first leg follow the yaw without folding
            # back; two give the chain more room to turn: the curvature stage tries both
            single = base.copy()
            single[heading] = 1
            tries = [base, single, 2 * base] if heading.any() else [base, 2 * base]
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
