"""The QP as values: :class:`QProblem` (matrices named as in the maths) and :class:`QSolution`
(what a solve found, with its timings). Solved by :func:`hybridplan.smoothing.qp.solve_qp`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = ["QProblem", "QSolution"]


@dataclass(frozen=True, eq=False)
class QProblem:
    """``min 1/2 x'Px + q'x`` s.t. ``A x = b`` and ``l <= C x <= u``.

    ``P`` and ``C`` are sparse CSC matrices, or dense arrays for small problems (the dense
    ProxSuite backend takes them as they are); ``A`` is sparse. Optionally, second-order cones
    ``K x + k``: every consecutive triple ``(t, v1, v2)`` of its rows has ``|(v1, v2)| <= t``
    (only Clarabel takes them)."""

    P: sp.csc_matrix | np.ndarray
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    C: sp.csc_matrix | np.ndarray
    l: np.ndarray  # noqa: E741
    u: np.ndarray
    K: sp.csr_matrix | None = None
    k: np.ndarray | None = None
    build_time: float = 0.0

    @property
    def n(self) -> int:
        """Number of decision variables."""
        return self.P.shape[0]

    @property
    def n_eq(self) -> int:
        """Number of equality rows."""
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        """Number of inequality rows."""
        return self.C.shape[0]

    @property
    def n_cones(self) -> int:
        """Number of second-order cones (of dimension 3)."""
        return 0 if self.K is None else self.K.shape[0] // 3

    def sizes(self) -> dict[str, int]:
        """``n_variables``, ``n_constraints``, ``n_equalities``, ``n_inequalities`` (and
        ``n_cones`` when there are cones)."""
        out = {
            "n_variables": self.n,
            "n_constraints": self.n_eq + self.n_in + self.n_cones,
            "n_equalities": self.n_eq,
            "n_inequalities": self.n_in,
        }
        if self.n_cones:
            out["n_cones"] = self.n_cones
        return out

    def residuals(self, x: np.ndarray) -> tuple[float, float]:
        """Largest equality and inequality violations at ``x`` (the cones count as
        inequalities: ``|v| - t``)."""
        req = float(np.max(np.abs(self.A @ x - self.b))) if self.n_eq else 0.0
        Cx = self.C @ x
        rin = float(np.max(np.maximum(Cx - self.u, self.l - Cx), initial=0.0)) if self.n_in else 0.0
        if self.n_cones:
            tv = (self.K @ x + self.k).reshape(-1, 3)
            rin = max(rin, float(np.max(np.hypot(tv[:, 1], tv[:, 2]) - tv[:, 0], initial=0.0)))
        return req, rin

    def objective(self, x: np.ndarray) -> float:
        """Value of ``1/2 x'Px + q'x``."""
        return float(0.5 * x @ (self.P @ x) + self.q @ x)


@dataclass(frozen=True, eq=False)
class QSolution:
    """Outcome of :func:`solve_qp`.

    Attributes
    ----------
    found : bool
        True when ``x`` is a verified optimum (residuals within tolerance).
    status : str
        ``"solved"``, ``"infeasible"`` (confirmed by the LP) or ``"failed"``.
    solver : str
        The backend that produced ``x`` (``"proxsuite-screened"``, ``"proxsuite-dense"``,
        ``"proxsuite-sparse"``, ``"clarabel"``, ``"banded"``).
    solve_time : float
        Wall time of the solve [s].
    """

    found: bool
    status: str
    x: np.ndarray | None
    solver: str
    solve_time: float
    iterations: int = 0
    info: dict = field(default_factory=dict)
