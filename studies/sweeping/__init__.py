"""Sweeps: many runs of one scenario (spec), run on processes or Dask (execute), one table (table), figures."""
