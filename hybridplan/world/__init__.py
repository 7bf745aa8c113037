"""The world: its model (bounds, convex obstacles, robot, poses), the strict YAML loader and
the generators of random and structured worlds."""

from __future__ import annotations

from .model import MAX_FILE_BYTES, Pose, Robot, World, load_world, world_from_dict

__all__ = ["MAX_FILE_BYTES", "Pose", "Robot", "World", "load_world", "world_from_dict"]
