"""Evaluation sweeps: YAML suites expanded into cases, run by local processes or Dask."""
