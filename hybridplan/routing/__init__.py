"""Coarse routes that select the cell sequence: graph search over cells, or OMPL."""
