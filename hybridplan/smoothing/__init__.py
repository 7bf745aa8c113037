"""Smoothing inside the safe cells: the PWB QP (the paper), the PWL baseline, NLP baselines."""
