"""The whole pipeline as a sequence of typed stages: decompose, route, smooth, check, time and
drive.

* :mod:`~hybridplan.pipeline.stages`: the stage values (:class:`Prepared`, :class:`RouteStage`)
  and the functions that make them;
* :mod:`~hybridplan.pipeline.attempts`: the fallback chain as data, one :class:`Attempt` per
  cell sequence tried;
* :mod:`~hybridplan.pipeline.solve`: :func:`solve` and :func:`smooth`, which run the stages
  and assemble the :class:`~hybridplan.result.Result` from their values;
* :mod:`~hybridplan.pipeline.finish`: the check, the drive and what ``ok`` promises;
* :mod:`~hybridplan.pipeline.footprint`: the footprint pass (regions that know the heading);
* :mod:`~hybridplan.pipeline.routes`: the first route and the graph route it is held against;
* :mod:`~hybridplan.pipeline.decide`: the route kind decided from the poses;
* :mod:`~hybridplan.pipeline.ledger`: the timings and attempts a solve records;
* :mod:`~hybridplan.pipeline.gears`: planning from any pose with a gear route.
"""

from __future__ import annotations

from ..options import METHODS, POLYTOPES, ROUTES
from .solve import smooth, solve

__all__ = ["solve", "smooth", "METHODS", "ROUTES", "POLYTOPES"]
