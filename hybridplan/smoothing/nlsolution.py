"""What a nonlinear solve found: :class:`NLSolution` (the solver's own status, iterations and
timings)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["NLSolution"]


@dataclass(frozen=True, eq=False)
class NLSolution:
    """Outcome of one nonlinear solve.

    Attributes
    ----------
    x : numpy.ndarray
        The last iterate (not yet checked against the constraints).
    status : str
        The solver's own status (IPOPT's ``return_status``, SLSQP's message).
    converged : bool
        The solver reports convergence to its tolerance.
    solver : str
        ``"ipopt"`` or ``"scipy-slsqp"``.
    iterations : int
    build_time, solve_time : float
        Problem set-up (symbolic derivatives) and solve wall times [s].
    restarts : int
        Solves started again from the last iterate (``iterations`` and the times add them up;
        ``status`` is the last solve's).
    extra : numpy.ndarray, optional
        The solver's variables beyond ``x`` (PWB-NL's certificate: ``r`` and ``c`` of each
        segment, :mod:`.nlcertificate`).
    """

    x: np.ndarray
    status: str
    converged: bool
    solver: str
    iterations: int
    build_time: float = 0.0
    solve_time: float = 0.0
    restarts: int = 0
    extra: np.ndarray | None = None

    def with_x(self, x: np.ndarray) -> NLSolution:
        """The same outcome with another vector (e.g. the extra variables dropped)."""
        return replace(self, x=x)
