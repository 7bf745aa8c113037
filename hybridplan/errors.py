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
    """Root of every error raised by hybridplan."""


class WorldError(HybridPlanError, ValueError):
    """A world file or world description is invalid (the message names file, key and value)."""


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
