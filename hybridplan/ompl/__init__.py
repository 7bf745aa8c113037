"""hybridplan inside an OMPL program: an environment OMPL plans in with hybridplan's footprint
check (:class:`Environment`), a planner whose solution is the smooth drivable path
(:class:`HybridPlanner`, an ``ompl.base.Planner``) and post-smoothing of OMPL's own solutions
(:func:`smooth_path`, :func:`smooth_solution`).

Importing this subpackage imports OMPL.
"""

from __future__ import annotations

from .environment import Environment
from .planner import HybridPlanner, inner_planner
from .smoothing import smooth_path, smooth_solution

__all__ = ["Environment", "HybridPlanner", "inner_planner", "smooth_path", "smooth_solution"]
