"""Figures of sampled signals, for the summaries that ``result.json`` keeps of the timed
trajectory and of the drive (:meth:`hybridplan.timing.Trajectory.to_dict`,
:meth:`hybridplan.tracking.pure_pursuit.Tracking.to_dict`)."""

from __future__ import annotations

import numpy as np

__all__ = ["peak_abs", "peak_rate"]

#: Time steps [s] shorter than this are left out of :func:`peak_rate` (a sample repeated at a
#: cusp, or the final sample a rounding error after the previous one).
MIN_STEP = 1e-6


def peak_abs(values: np.ndarray) -> float:
    """Largest finite ``|value|`` of ``values`` (0.0 when there is none).

    Parameters
    ----------
    values : numpy.ndarray
        Samples of a signal, in its own unit.

    Returns
    -------
    float
        In the unit of ``values``.
    """
    a = np.abs(np.asarray(values, dtype=float))
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else 0.0


def peak_rate(values: np.ndarray, t: np.ndarray) -> float:
    """Largest ``|d value / d t|`` between consecutive samples (finite differences), over the
    steps of at least :data:`MIN_STEP` [s]; 0.0 with fewer than two samples.

    Parameters
    ----------
    values : numpy.ndarray
        ``(N,)`` samples of a signal.
    t : numpy.ndarray
        ``(N,)`` sample times [s], non-decreasing.

    Returns
    -------
    float
        In the unit of ``values`` per second.
    """
    dv, dt = np.diff(np.asarray(values, dtype=float)), np.diff(np.asarray(t, dtype=float))
    keep = dt >= MIN_STEP
    return peak_abs(dv[keep] / dt[keep]) if keep.any() else 0.0
