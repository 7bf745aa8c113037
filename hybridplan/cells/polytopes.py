"""The paper's safe polytopes: each cell's inequalities shifted inward by the margin.

For a cell ``H x <= b`` and an effective margin ``r = safety_margin + R``:

* ``b_safe = b - r`` on every row;
* ``b_safe_in`` releases the margin on the entry edge, ``b_safe_out`` on the exit edge.

These are provided exactly as the paper defines them (for plots, reports and the
``polytopes="paper"`` option of the smoother). Note that the released band next to a shared
edge is not, in general, at distance >= r from obstacles of the neighbouring cell; the default
smoother therefore decomposes the eroded free space instead (see the README).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import clip_convex
from .decomposition import Cell

__all__ = ["SafePolytope", "safe_polytope", "polytope_vertices"]


@dataclass(frozen=True, eq=False)
class SafePolytope:
    """``{x : H x <= b}``, with its vertices (empty ``(0, 2)`` when the polytope is empty)."""

    H: np.ndarray
    b: np.ndarray
    vertices: np.ndarray

    @property
    def is_empty(self) -> bool:
        """True when no point satisfies the inequalities (zero area counts as empty)."""
        return len(self.vertices) == 0


def polytope_vertices(cell: Cell, b: np.ndarray) -> np.ndarray:
    """Vertices of ``{x : H x <= b}`` for the cell's ``H`` (the cell clipped by its rows)."""
    return clip_convex(cell.vertices, cell.H, b)


def safe_polytope(
    cell: Cell, margin: float, entry: int | None = None, exit: int | None = None
) -> SafePolytope:
    """The safe polytope of ``cell`` with margin ``margin`` [m].

    Parameters
    ----------
    cell : Cell
    margin : float
        Effective margin r [m] (safety margin plus robot radius).
    entry, exit : int or None
        Neighbour cells across the entry and exit edges, whose rows keep ``b`` unshifted
        (``P_safe_in`` releases ``entry``, ``P_safe_out`` releases ``exit``).
    """
    b = cell.b - margin
    for j in (entry, exit):
        if j is not None and j >= 0:
            for k, n in enumerate(cell.neighbors):
                if n == j:
                    b[k] = cell.b[k]
    return SafePolytope(H=cell.H, b=b, vertices=polytope_vertices(cell, b))
