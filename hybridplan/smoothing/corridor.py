"""The corridor a smoother works in: per curve piece, the cell and its safe inequalities.

With ``polytopes="eroded"`` (the default) the cells partition the free space eroded by the
clearance, so each cell *is* its safe polytope and the entry/exit release is exact. With
``polytopes="paper"`` the cells partition the exact free space and the rows are shifted by
the margin as the paper states (``b_safe_in`` / ``b_safe_out``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cells.decomposition import Decomposition

__all__ = ["Corridor", "make_corridor"]


@dataclass(frozen=True, eq=False)
class Corridor:
    """Cell sequence with safe inequalities.

    Attributes
    ----------
    cells : tuple of int
        Cell indices in route order.
    H : tuple of numpy.ndarray
        Per cell, unit outward normals ``(K, 2)``.
    b_in, b_out : tuple of numpy.ndarray
        Per cell, offsets [m] of ``P_safe_in`` (entry edge released) and ``P_safe_out``.
    portals : tuple of numpy.ndarray
        Per consecutive pair, the shared edge ``(2, 2)`` (shifted end points in paper mode).
    guide : tuple of numpy.ndarray, optional
        Per cell, a straight piece ``(2, 2)`` inside it that the route follows (the region
        corridors'); the QP starts its working set there. None: from the portals' midpoints.
    cones : tuple, optional
        Per cell, the cone of tangent directions ``(phi, alpha)`` [rad] its segments' legs
        keep (within ``alpha`` of ``phi``; :mod:`.body`), or None: no cone rows.
    """

    cells: tuple[int, ...]
    H: tuple[np.ndarray, ...]
    b_in: tuple[np.ndarray, ...]
    b_out: tuple[np.ndarray, ...]
    portals: tuple[np.ndarray, ...]
    guide: tuple[np.ndarray, ...] | None = None
    cones: tuple | None = None

    def __len__(self) -> int:
        return len(self.cells)


def make_corridor(dec: Decomposition, cells: list[int], margin: float = 0.0) -> Corridor:
    """Corridor of ``cells`` in ``dec``; ``margin`` > 0 shifts rows as the paper does.

    Parameters
    ----------
    dec : Decomposition
    cells : list of int
        Consecutive cells must be adjacent.
    margin : float
        0 when ``dec`` already decomposes the eroded free space; otherwise the paper's
        effective margin r [m].
    """
    H, b_in, b_out, portals = [], [], [], []
    for k, c in enumerate(cells):
        cell = dec.cells[c]
        prev = cells[k - 1] if k > 0 else None
        nxt = cells[k + 1] if k + 1 < len(cells) else None
        bi = cell.b - margin
        bo = cell.b - margin
        if margin > 0:
            for e, n in enumerate(cell.neighbors):
                if prev is not None and n == prev:
                    bi[e] = cell.b[e]
                if nxt is not None and n == nxt:
                    bo[e] = cell.b[e]
        H.append(cell.H)
        b_in.append(bi)
        b_out.append(bo)
        if nxt is not None:
            portals.append(dec.shared_edge(c, nxt))
    return Corridor(tuple(cells), tuple(H), tuple(b_in), tuple(b_out), tuple(portals))
