"""Convex cells of free space: the decomposition with its adjacency, the paper's safe polytopes
and the diagnosis of a gap that disconnects start from goal."""
