"""Paths out of hybridplan: CSV and ``nav_msgs/Path`` (YAML / JSON) files of a result's
trajectory, and OMPL ``PathGeometric`` objects in the caller's own space."""

from __future__ import annotations

from .exports import EXPORT_FORMATS, read_export, trajectory_table, write_export
from .ompl_path import to_ompl

__all__ = ["EXPORT_FORMATS", "read_export", "trajectory_table", "write_export", "to_ompl"]
