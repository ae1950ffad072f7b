"""Equations only: pure, dimensionless functions on arrays (numba-compiled).

Nothing here knows about files, plots, the CLI or SI units.
"""
