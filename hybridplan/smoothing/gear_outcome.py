"""What the smoothing of a gear route gives: per gear segment (:class:`GearSmoothing`) and
for the whole route (:class:`GearOutcome`), as returned by
:func:`~hybridplan.smoothing.gears.smooth_gears`."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..curves import BezierCurve
from .anchor import ARC_STEP

__all__ = ["GearSmoothing", "GearOutcome"]


@dataclass(frozen=True)
class GearSmoothing:
    """What the smoothing of one gear segment gave.

    Attributes
    ----------
    direction : int
        +1 forward, -1 reverse.
    n_segments, n_regions : int
        Bezier segments and safe regions of the segment.
    source : str
        ``"optimised"`` (an iterate of the convex programs) or ``"anchor"``.
    iterations : int
        Convex programs solved.
    anchor_objective, objective : float
        Objective [m^2] of the anchor and of the returned path.
    anchor_max_curvature, max_curvature : float
        Exact peak curvature [1/m] of the anchor and of the returned path.
    time : float
        Wall-clock time [s].
    cones : tuple of float
        Full width [rad] of each region's cone of headings (empty for the disc's regions).
    arc_step : float
        Arc step [rad] of the anchor the path was smoothed from (:func:`anchor_steps`).
    cubic : str
        Asked for ``degree`` > 2 and given quadratic segments: why (else empty).
    degree : int
        Degree of the segments: the C2 chain's (its ``objective`` is
        :func:`~.gear_cubic.chain_objective`, its ``max_curvature`` a rigorous bound), or 2.
    """

    direction: int
    n_segments: int
    n_regions: int
    source: str
    iterations: int
    anchor_objective: float
    objective: float
    anchor_max_curvature: float
    max_curvature: float
    time: float
    cones: tuple[float, ...] = ()
    arc_step: float = ARC_STEP
    cubic: str = ""
    degree: int = 2


@dataclass(frozen=True, eq=False)
class GearOutcome:
    """Result of :func:`smooth_gears`.

    Attributes
    ----------
    status : str
        ``"ok"`` (``curve`` is within the curvature bound and keeps the clearance) or
        ``"infeasible"``.
    reason : str
        ``""`` when ok, else ``"curvature"`` or ``"clearance"``.
    message : str
        What happened, naming the gear segment and the place when not ok.
    curve : BezierCurve or None
        The path with its ``directions``: the gear segments' curves concatenated. When not
        ok, the best curve found (for inspection), or None.
    kappa_limit : float
        The curvature bound [1/m].
    max_curvature : float
        Exact peak curvature [1/m] of ``curve`` (inf without one).
    gears : tuple of GearSmoothing
        Per gear segment.
    regions : tuple of list
        Vertices ``[[x, y], ...]`` of every region, per gear segment (for plots).
    cells : tuple of list of int, optional
        The decomposition cells each gear segment's route passes through (set by
        :func:`hybridplan.pipeline.gears.solve_gears` when they could be found).
    time : float
        Wall-clock time [s] of :func:`smooth_gears`.
    timings : dict
        Stage times [s] (set by :func:`hybridplan.pipeline.gears.solve_gears`: ``decompose``,
        ``route``, ``smooth``, ``cells`` and ``total``).
    route : GearRoute, optional
        The route that was smoothed (set by :func:`hybridplan.pipeline.gears.solve_gears`).
    degree : int
        Degree of ``curve``'s segments.
    degree_fallback : str
        Asked for ``degree`` > 2 but given quadratic segments: why (else empty).
    """

    status: str
    reason: str
    message: str
    curve: BezierCurve | None
    kappa_limit: float
    max_curvature: float
    gears: tuple[GearSmoothing, ...] = ()
    regions: tuple[list, ...] = ()
    cells: tuple[list[int], ...] | None = None
    time: float = 0.0
    timings: dict = field(default_factory=dict)
    route: object = None
    degree: int = 2
    degree_fallback: str = ""

    @property
    def ok(self) -> bool:
        """True for a path within the bound that keeps the clearance."""
        return self.status == "ok"
