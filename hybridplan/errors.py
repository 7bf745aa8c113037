"""The exception hierarchy of hybridplan: one root, one subclass per pipeline stage."""

from __future__ import annotations

__all__ = [
    "HybridPlanError",
    "WorldError",
    "DecompositionError",
    "RoutingError",
    "SmoothingError",
    "TimingError",
    "TrackingError",
]


class HybridPlanError(Exception):
    """Root of every error raised by hybridplan.

    Each stage raises its own subclass; catch this one to handle them all. Infeasible problems
    are not errors: :func:`hybridplan.solve` returns them as a result's ``status``.

    Examples
    --------
    >>> import hybridplan as hp
    >>> try:
    ...     hp.load_world("worlds/no_such.yaml")
    ... except hp.HybridPlanError as e:
    ...     print(type(e).__name__, "-", e)
    WorldError - worlds/no_such.yaml: cannot read the file (No such file or directory)
    """


class WorldError(HybridPlanError, ValueError):
    """A world file or world description is invalid (the message names file, key and value).

    Also a ``ValueError``. Raised by :func:`hybridplan.load_world`,
    :func:`hybridplan.world_from_dict` and :func:`hybridplan.load_map`; the command line
    exits 2 with its message.

    Examples
    --------
    >>> import hybridplan as hp
    >>> hp.world_from_dict({"bounds": [0, 0, 10, 6], "start": [1, 3], "goal": [9, 3],
    ...                     "safety_margin": -0.1})
    Traceback (most recent call last):
        ...
    hybridplan.errors.WorldError: <dict>: key 'safety_margin': must be >= 0 (got -0.1)
    """


class DecompositionError(HybridPlanError):
    """The free space could not be decomposed into convex cells."""


class RoutingError(HybridPlanError):
    """The coarse route (graph search or OMPL) could not be computed."""


class SmoothingError(HybridPlanError):
    """The smoothing QP/NLP could not be assembled or solved."""


class TimingError(HybridPlanError):
    """Time-parameterisation (TOPPRA) failed."""


class TrackingError(HybridPlanError):
    """The tracking simulation could not be run."""
