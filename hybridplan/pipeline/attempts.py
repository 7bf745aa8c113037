"""The fallback chain as data: which cell sequences are tried, in which order, and what each
attempt gave.

An attempt smooths one cell sequence and checks the path. When the first route's cells admit
no curvature-bounded path (e.g. a hairpin at a pose), :func:`fallback_routes` lists the other
cell sequences to try, in order; the first that gives a verified, curvature-bounded path is
kept, else the first route's unbounded path is checked and returned with the alternatives
recorded. Every attempt becomes an :class:`Attempt` in ``result.json`` (``attempts``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..evaluation.evaluate import Checked, check
from ..options import Options
from ..smoothing.smoother import Smoothing, SmoothSettings, smooth_in_cells
from ..world.model import World
from .stages import Prepared, RouteStage

__all__ = ["Attempt", "Candidate", "fallback_routes", "smooth_route", "check_candidate"]


@dataclass(frozen=True)
class Attempt:
    """One step tried by the pipeline, as recorded in ``result.json`` (``attempts``).

    Attributes
    ----------
    stage : {"route", "smooth"}
        Planning a route, or smoothing (and checking) one cell sequence.
    what : str
        What was tried, e.g. ``"ompl route between the lead poses"`` or ``"graph cells, all
        segment counts, curvature bound"``.
    outcome : str
        ``ok``, ``no_route``, ``infeasible`` (no plain path in the cells), ``unbounded`` (no
        path within the curvature limit), ``error`` (the independent check failed) or
        ``kept`` (the first route's unbounded path, returned when no alternative works).
    reason : str
        Why, in words (empty for ``ok``).
    seconds : float
        Wall time [s].
    """

    stage: str
    what: str
    outcome: str
    reason: str
    seconds: float

    def to_dict(self) -> dict:
        """The attempt as plain JSON data."""
        return {
            "stage": self.stage,
            "what": self.what,
            "outcome": self.outcome,
            "reason": self.reason,
            "seconds": self.seconds,
        }


@dataclass(frozen=True, eq=False)
class Candidate:
    """A cell sequence with its smoothed path (not yet checked).

    Attributes
    ----------
    route : RouteStage
    smoothing : Smoothing
    retries : bool
        Whether later segment counts were tried for the curvature bound.
    seconds : float
        Wall time of the smoothing [s].
    """

    route: RouteStage
    smoothing: Smoothing
    retries: bool
    seconds: float

    def describe(self, options: Options) -> str:
        """The attempt's ``what``."""
        counts = "all segment counts" if self.retries else "first segment counts"
        bound = ", curvature bound" if options.curvature_limit else ""
        return f"{self.route.source} cells ({len(self.route.cells)}), {counts}{bound}"


def fallback_routes(options: Options) -> list[str]:
    """The cell sequences tried, in order, when the first route's cells admit no
    curvature-bounded path: the graph route's (when the first was not it), a Reeds-Shepp
    route's (OMPL, minimum turning radius), then (OMPL route) the first route's cells again
    with every segment count."""
    alts = []
    if options.route != "graph":
        alts.append("graph")
    alts.append("reedsshepp")
    if options.route != "graph":
        alts.append("more segments")
    return alts


def smooth_route(
    world: World, prep: Prepared, route: RouteStage, options: Options, retries: bool
) -> Candidate:
    """Smooth in ``route``'s cells (``retries``: try every segment count for the curvature
    bound, not only the first that gives a plain path)."""
    settings = SmoothSettings(
        method=options.method,
        lam=options.resolved_lambda(world),
        curvature_limit=options.curvature_limit,
        paper=options.polytopes == "paper",
        curvature_retries=retries,
    )
    t = time.perf_counter()
    sm = smooth_in_cells(world, prep.dec, route.cells, settings)
    return Candidate(route, sm, retries, time.perf_counter() - t)


def check_candidate(world: World, prep: Prepared, cand: Candidate, options: Options) -> Checked:
    """The independent check of a candidate's path."""
    paper = options.polytopes == "paper"
    return check(world, options.method, cand.smoothing.curve, len(prep.dec.cells), paper)
