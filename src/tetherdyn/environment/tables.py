"""Compiled interpolation on uniform grids, for the environment tables read inside kernels.

A table is a C-contiguous float64 array on a uniform grid: axis 0 is time (start ``t0``,
step ``dt``), axis 1 (if any) a second coordinate (altitude or radial offset: start ``x0``,
step ``dx``), the last axis the components.  The lookups interpolate linearly in each
coordinate (bilinear on two axes); a coordinate outside the grid (by more than 1e-9 of a
step) raises ``ValueError`` -- there is no extrapolation.  The Python-level table objects
(:class:`tetherdyn.environment.atmosphere.DensityTable`,
:class:`tetherdyn.environment.magnetic.FieldTable`) check ranges first and name the value and
the range in their message; the compiled functions can only say which coordinate was out.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def grid_cell(start: float, step: float, count: int, x: float) -> tuple[int, float]:
    """(i, w): x = start + (i + w) step with 0 <= i <= count - 2 and 0 <= w <= 1.

    Raises ValueError if x is outside [start, start + (count - 1) step] (1e-9 step slack)
    or not finite.
    """
    s = (x - start) / step
    if not (s >= -1e-9 and s <= count - 1 + 1e-9):
        raise ValueError("coordinate outside the table grid")
    i = math.floor(s)
    if i < 0:
        i = 0
    if i > count - 2:
        i = count - 2
    w = s - i
    if w < 0.0:
        w = 0.0
    if w > 1.0:
        w = 1.0
    return i, w


@njit(cache=True)
def lookup_1d(t0: float, dt: float, values: np.ndarray, t: float, out: np.ndarray) -> None:
    """Linear interpolation in time of ``values`` (nt, k) at ``t``, into ``out`` (k,)."""
    i, w = grid_cell(t0, dt, values.shape[0], t)
    for c in range(values.shape[1]):
        out[c] = (1.0 - w) * values[i, c] + w * values[i + 1, c]


@njit(cache=True)
def lookup_2d(
    t0: float,
    dt: float,
    x0: float,
    dx: float,
    values: np.ndarray,
    t: float,
    x: float,
    out: np.ndarray,
) -> None:
    """Bilinear interpolation of ``values`` (nt, nx, k) at (t, x), into ``out`` (k,)."""
    i, w = grid_cell(t0, dt, values.shape[0], t)
    j, u = grid_cell(x0, dx, values.shape[1], x)
    for c in range(values.shape[2]):
        out[c] = (1.0 - w) * ((1.0 - u) * values[i, j, c] + u * values[i, j + 1, c]) + w * (
            (1.0 - u) * values[i + 1, j, c] + u * values[i + 1, j + 1, c]
        )


@njit(cache=True)
def lookup_2d_scalar(
    t0: float, dt: float, x0: float, dx: float, values: np.ndarray, t: float, x: float
) -> float:
    """Bilinear interpolation of the scalar table ``values`` (nt, nx) at (t, x)."""
    i, w = grid_cell(t0, dt, values.shape[0], t)
    j, u = grid_cell(x0, dx, values.shape[1], x)
    return (1.0 - w) * ((1.0 - u) * values[i, j] + u * values[i, j + 1]) + w * (
        (1.0 - u) * values[i + 1, j] + u * values[i + 1, j + 1]
    )


def check_uniform(grid: np.ndarray, name: str) -> tuple[float, float]:
    """(start, step) of a uniform 1-D grid; ValueError naming ``name`` otherwise."""
    g = np.asarray(grid, dtype=float)
    if g.ndim != 1 or g.size < 2:
        raise ValueError(f"{name} grid needs at least 2 points")
    steps = np.diff(g)
    step = float(steps.mean())
    if step <= 0.0 or np.max(np.abs(steps - step)) > 1e-6 * step:
        raise ValueError(f"{name} grid must be uniform and increasing")
    return float(g[0]), step
