"""hybridplan: smooth, provably safe piece-wise Bezier paths for mobile robots.

The public API is imported lazily so that ``import hybridplan`` (and the CLI's ``--help``)
stays fast: heavy dependencies (OMPL, FCL, ProxSuite, TOPPRA) load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "load_world": "hybridplan.world",
    "world_from_dict": "hybridplan.world",
    "World": "hybridplan.world",
    "Robot": "hybridplan.world",
    "Pose": "hybridplan.world",
    "OccupancyGrid": "hybridplan.world.maps",
    "load_map": "hybridplan.world.maps",
    "decompose": "hybridplan.cells.decomposition",
    "Decomposition": "hybridplan.cells.decomposition",
    "Cell": "hybridplan.cells.decomposition",
    "BezierCurve": "hybridplan.curves",
    "Polyline": "hybridplan.curves",
    "solve": "hybridplan.pipeline",
    "Planner": "hybridplan.planner",
    "smooth": "hybridplan.pipeline",
    "Result": "hybridplan.result",
    "ResultError": "hybridplan.result",
    "read_result": "hybridplan.resultfile",
    "write_result": "hybridplan.resultfile",
    "Options": "hybridplan.options",
    "OptionsError": "hybridplan.options",
    "plan_route": "hybridplan.routing.ompl_route",
    "HybridPlanner": "hybridplan.ompl",
    "smooth_solution": "hybridplan.ompl",
    "route_to_cells": "hybridplan.routing.cells",
    "FootprintChecker": "hybridplan.routing.collision",
    "time_parameterize": "hybridplan.timing",
    "track": "hybridplan.tracking.pure_pursuit",
    "tracking_metrics": "hybridplan.evaluation.metrics",
    "check_path": "hybridplan.evaluation.verify",
    "run_sweep": "hybridplan.sweeps.sweep",
    "HybridPlanError": "hybridplan.errors",
    "WorldError": "hybridplan.errors",
    "DecompositionError": "hybridplan.errors",
    "RoutingError": "hybridplan.errors",
    "SmoothingError": "hybridplan.errors",
    "TimingError": "hybridplan.errors",
    "TrackingError": "hybridplan.errors",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name: str) -> Any:
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'hybridplan' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
