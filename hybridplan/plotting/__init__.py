"""Figures (matplotlib, imported lazily: the core never imports this package)."""
