"""What the orchestrator records while the stages run (:class:`Ledger`), and the imports a
solve needs, loaded before the clock of the first stage starts (:func:`preload`)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import HybridPlanError
from ..options import Options
from ..result import Result
from ..world.model import World
from .attempts import Attempt
from .stages import Stop

__all__ = ["Ledger", "NumericError", "preload"]


class NumericError(HybridPlanError):
    """A stage produced NaN or infinity (the message names the stage)."""


@dataclass
class Ledger:
    """What the orchestrator records while the stages run: stage timings [s] (summed over
    attempts, in the order the stages first ran), the attempts, the warnings and the notes
    (why a route kind was chosen, kept in the result's metrics). Owned by one call of
    :func:`solve` / :func:`smooth`; no stage sees it."""

    world: World
    options: Options
    user_route: bool = False
    timings: dict[str, float] = field(default_factory=dict)
    attempts: list[Attempt] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: dict[str, str] = field(default_factory=dict)
    t0: float = field(default_factory=time.perf_counter)

    def add(self, stage: str, seconds: float) -> None:
        """Add ``seconds`` [s] to the time of ``stage``."""
        self.timings[stage] = self.timings.get(stage, 0.0) + seconds

    @property
    def until(self) -> float:
        """The deadline as a ``time.perf_counter()`` value."""
        return self.t0 + self.options.deadline

    def remaining(self) -> float:
        """Seconds left of the options' deadline."""
        return self.options.deadline - (time.perf_counter() - self.t0)

    def budgeted(self) -> Options:
        """The options with OMPL's time limit cut to what remains of the deadline."""
        left = max(self.remaining(), 1e-3)
        if left >= self.options.time_limit:
            return self.options
        return replace(self.options, time_limit=left)

    def timeout(self, before: str) -> Result | None:
        """A ``timeout`` result when the deadline has run out before stage ``before``."""
        if self.remaining() > 0:
            return None
        spent = time.perf_counter() - self.t0
        msg = (
            f"the deadline of {self.options.deadline:g} s ran out before the {before} stage "
            f"({spent:.2f} s spent); raise it with --deadline / Options(deadline=...)"
        )
        self.attempts.append(Attempt(before, before, "timeout", msg, 0.0))
        return self.result("timeout", msg, {})

    def closed_timings(self) -> dict[str, float]:
        """The stage times with ``total`` (since the solve began) [s]."""
        return {**self.timings, "total": time.perf_counter() - self.t0}

    def result(self, status: str, message: str, metrics: dict, **fields: Any) -> Result:
        """A :class:`~hybridplan.result.Result` with the timings, options, attempts and
        warnings recorded so far."""
        metrics = {**metrics, "timings": self.closed_timings()}
        return Result(
            status,
            message,
            self.options.method,
            metrics=metrics,
            options=self.options.to_dict(self.world, self.user_route),
            world=self.world.name,
            attempts=[a.to_dict() for a in self.attempts],
            warnings=list(self.warnings),
            **fields,
        )

    def stopped(self, stop: Stop, route: np.ndarray | None = None) -> Result:
        """The result of a stage that could not go on (its status and message)."""
        self.add(stop.stage, stop.seconds)
        self.attempts.append(Attempt(stop.stage, stop.stage, stop.status, stop.message, 0.0))
        pts = stop.route if stop.route is not None else route
        return self.result(stop.status, stop.message, dict(stop.metrics), route=pts)


def preload(options: Options) -> float:
    """Import the modules that ``options`` will use, so that the stage timings measure work
    and not imports; returns the wall time [s] (``timings.import`` of a first solve).

    The route planner (OMPL), the footprint checker (FCL), TOPPRA (without matplotlib and
    scipy.interpolate, :func:`hybridplan.timing.loader.import_toppra`) and scipy.spatial load
    only when the options need them; a module already loaded costs nothing.
    """
    import importlib

    t = time.perf_counter()
    names = [
        "hybridplan.cells.decomposition",
        "hybridplan.routing.graph",
        "hybridplan.routing.cells",
        "hybridplan.smoothing.regions",
        "hybridplan.smoothing.pwb",
        "hybridplan.smoothing.pwl",
        "hybridplan.evaluation.verify",
        "proxsuite",
    ]
    if options.curvature_limit and options.method.startswith("pwb"):
        names += ["hybridplan.smoothing.curvature", "clarabel"]
    if options.route == "ompl":
        names += ["hybridplan.routing.ompl_route", "ompl.base", "ompl.geometric", "fcl"]
    if options.track:
        names += ["hybridplan.timing", "hybridplan.tracking.pure_pursuit", "fcl"]
        # scipy.spatial: the k-d trees of the tracking metrics (toppra no longer brings it)
        names += ["hybridplan.evaluation.metrics", "hybridplan.timing.loader", "scipy.spatial"]
    for name in names:
        importlib.import_module(name)
    if options.track:
        from ..timing.loader import import_toppra

        import_toppra()
    return time.perf_counter() - t
