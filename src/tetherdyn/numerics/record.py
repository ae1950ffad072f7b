"""The diagnostics recorded at an output time, compiled (one call per output).

:func:`record_output` evaluates what :class:`tetherdyn.simulate._Recorder` stores for one
output: the scalar diagnostics of the state, the displacements u, v, the discrete
equilibrium's H_hat_e at the current l (cached on (m, l)), end tensions, the probe, the
torque mean, and the maxima the physical-bounds check needs, writing column ``k`` of the
series table.  The Python recorder only adds what depends on Python objects (the control
law's mission function, snapshots, the first slack).  The arithmetic is the one the
Python recorder did with numpy, operation for operation, so the recorded floats are the
same.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics import tether as T
from ..physics.equilibrium import _discrete_equilibrium
from ..physics.layout import unpack
from ..physics.strain import tension
from ..physics.vector import NDIM
from .mesh import (
    I_M,
    S_DISSIPATION,
    S_INFLOW,
    S_LENGTH,
    S_RATE,
    S_REEL_WORK,
    S_TIME,
    S_TORQUE,
    S_TORQUE_INTEGRAL,
)

# Rows of the series table (row 0: time); the order of tetherdyn.simulate.SERIES.
R_TIME = 0
R_LENGTH = 1
R_LENGTH_RATE = 2
R_LIBRATION = 3
R_LIBRATION_RATE = 4
R_HAMILTONIAN = 5
R_MODIFIED_HAMILTONIAN = 6
R_EQUILIBRIUM_HAMILTONIAN = 7
R_ELASTIC_U_SUBSATELLITE = 8
R_U_SUBSATELLITE = 9
R_TENSION_REELOUT = 10
R_TENSION_SUBSATELLITE = 11
R_ELASTIC_V_PROBE = 12
R_STRAIN_RATIO_PROBE = 13
R_STRAIN_MIN = 14
R_STRAIN_MAX = 15
R_SLACK = 16
R_TORQUE = 17
R_TORQUE_MEAN = 18
R_MISSION_FUNCTION = 19  # filled by the Python recorder (the law's own method)
R_MISSION_DISSIPATION = 20
R_REEL_WORK = 21
R_ENERGY_INFLOW = 22
R_DEPLOYED_NODES = 23
R_SIZE = 24
#: Row names (row 0 is the output time, the others the series of tetherdyn.simulate.SERIES).
ROWS = (
    "time",
    "length",
    "length_rate",
    "libration",
    "libration_rate",
    "hamiltonian",
    "modified_hamiltonian",
    "equilibrium_hamiltonian",
    "elastic_u_subsatellite",
    "u_subsatellite",
    "tension_reelout",
    "tension_subsatellite",
    "elastic_v_probe",
    "strain_ratio_probe",
    "strain_min",
    "strain_max",
    "slack",
    "torque",
    "torque_mean",
    "mission_function",
    "mission_dissipation",
    "reel_work",
    "energy_inflow",
    "deployed_nodes",
)

# Layout of the unit vector (SI size of one dimensionless unit).
U_LENGTH = 0
U_TIME = 1
U_VELOCITY = 2
U_RATE = 3
U_FORCE = 4
U_TORQUE = 5
U_PROBE = 6  # the probe's fractional node index
U_SIZE = 7

# Layout of the recorder's own state ``memo``.
M_EQ_M = 0  # node count of the cached equilibrium (-1: none)
M_EQ_LENGTH = 1  # its l
M_EQ_H = 2  # its H_hat_e
M_LAST_TIME = 3  # time of the previous output (torque mean)
M_LAST_TORQUE_INTEGRAL = 4
M_U_MAX = 5  # max abs(u), abs(v) over the deployed nodes (dimensionless; bounds check)
M_V_MAX = 6
M_SLOPE_MAX = 7  # max abs(v_j+1 - v_j) / dx over the interior segments
M_SIZE = 8


@njit(cache=True)
def _equilibrium_hamiltonian(length, m, prm, memo, eq_q, eq_pos, eq_vel, eq_force, eq_eps, eq_d):
    """H_hat_e of the discrete equilibrium at l on m + 1 nodes (recomputed when (m, l) changes)."""
    if memo[M_EQ_M] == m and memo[M_EQ_LENGTH] == length:
        return memo[M_EQ_H]
    _discrete_equilibrium(length, m, prm, eq_q)
    for j in range(m + 1):
        eq_pos[j, 0] = eq_q[j]
        for c in range(1, NDIM):
            eq_pos[j, c] = 0.0
        for c in range(NDIM):
            eq_vel[j, c] = 0.0
    # own buffers: the work arrays hold the current state's strains
    T.diagnostics(eq_pos, eq_vel, m, length, 0.0, prm, eq_force, eq_eps, eq_d)
    memo[M_EQ_M] = m
    memo[M_EQ_LENGTH] = length
    memo[M_EQ_H] = eq_d[T.D_HAT_H]
    return eq_d[T.D_HAT_H]


@njit(cache=True)
def record_output(
    pos, vel, scalars, integers, prm_vec, units, force, eps, uv, eq_buf, d, memo, table, k
):
    """Fill column ``k`` of ``table`` (rows ``R_*``, SI) from the state; see the module doc.

    ``uv`` (2, n): u and v of every node (NaN beyond m); ``eq_buf`` (4, n, NDIM): work space
    of the equilibrium (positions, velocities, forces; the last slot its q_e and strains);
    ``d``: the state's diagnostics (layout ``tether.D_*``); ``memo``: layout ``M_*``.
    ``prm_vec``: the kernel parameters as the flat vector (``physics.layout``).
    Returns ``(H_hat_e, q_e[0])``.
    """
    prm = unpack(prm_vec)
    m = integers[I_M]
    length = scalars[S_LENGTH]
    rate = scalars[S_RATE]
    dx = prm.dx
    L = units[U_LENGTH]
    u = uv[0]
    v = uv[1]
    T.diagnostics(pos, vel, m, length, rate, prm, force, eps, d)
    T.displacements(pos, m, length, dx, u, v)
    eq_q = eq_buf[3, :, 0]
    eq_eps = eq_buf[3, :, 1]
    h_e = _equilibrium_hamiltonian(
        length, m, prm, memo, eq_q, eq_buf[0], eq_buf[1], eq_buf[2], eq_eps, np.empty(T.D_SIZE)
    )
    time = scalars[S_TIME]
    table[R_TIME, k] = time * units[U_TIME]
    table[R_LENGTH, k] = length * L
    table[R_LENGTH_RATE, k] = rate * units[U_VELOCITY]
    table[R_LIBRATION, k] = d[T.D_LIBRATION]
    table[R_LIBRATION_RATE, k] = d[T.D_LIBRATION_RATE] * units[U_RATE]
    table[R_HAMILTONIAN, k] = d[T.D_H]
    table[R_MODIFIED_HAMILTONIAN, k] = d[T.D_HAT_H]
    table[R_EQUILIBRIUM_HAMILTONIAN, k] = h_e
    table[R_U_SUBSATELLITE, k] = u[0] * L
    table[R_ELASTIC_U_SUBSATELLITE, k] = (d[T.D_DISTANCE] - eq_q[0]) * L
    # End tensions.  At the subsatellite the segment tensions (at the segment midpoints)
    # are extrapolated linearly (second order).  At the reel-out point the reel-out
    # segment's own tension is used: the static tension gradient there is
    # 3 Omega^2 (d cos(alpha) + x), nearly zero, so the midpoint value is closer to the
    # point value than a linear extrapolation through the curvature would be.
    law = prm.compression
    n0 = tension(eps[0], law)
    if m >= 1:
        n1 = tension(eps[1], law)
        t_sub = n0 + 0.5 * (n0 - n1)
    else:
        t_sub = n0
    t_sub = tension(t_sub, law)  # the extrapolation must not invent compression
    t_reel = tension(eps[m], law)
    table[R_TENSION_REELOUT, k] = t_reel * units[U_FORCE]
    table[R_TENSION_SUBSATELLITE, k] = t_sub * units[U_FORCE]
    # probe: linear interpolation in the material coordinate
    jp = min(units[U_PROBE], float(m))
    j0 = min(math.floor(jp), max(m - 1, 0))
    w = jp - j0
    table[R_ELASTIC_V_PROBE, k] = ((1 - w) * v[j0] + w * v[min(j0 + 1, m)]) * L
    seg = min(j0, m)
    delta = dx if seg < m else length - m * dx
    v_next = v[seg + 1] if seg < m else 0.0
    slope = (v[seg] - v_next) / delta
    table[R_STRAIN_RATIO_PROBE, k] = 0.5 * slope * slope / eps[seg] if eps[seg] != 0 else np.nan
    table[R_STRAIN_MIN, k] = d[T.D_EPS_MIN]
    table[R_STRAIN_MAX, k] = d[T.D_EPS_MAX]
    table[R_SLACK, k] = 1.0 if d[T.D_EPS_MIN] <= 0.0 else 0.0
    table[R_TORQUE, k] = scalars[S_TORQUE] * units[U_TORQUE]
    elapsed = time - memo[M_LAST_TIME]
    integral = scalars[S_TORQUE_INTEGRAL]
    if elapsed > 0:
        mean = (integral - memo[M_LAST_TORQUE_INTEGRAL]) / elapsed
    else:
        mean = scalars[S_TORQUE]
    table[R_TORQUE_MEAN, k] = mean * units[U_TORQUE]
    memo[M_LAST_TIME] = time
    memo[M_LAST_TORQUE_INTEGRAL] = integral
    table[R_MISSION_DISSIPATION, k] = scalars[S_DISSIPATION]
    table[R_REEL_WORK, k] = scalars[S_REEL_WORK]
    table[R_ENERGY_INFLOW, k] = scalars[S_INFLOW]
    table[R_DEPLOYED_NODES, k] = m + 1
    # maxima for the physical-bounds check
    u_max = 0.0
    v_max = 0.0
    for j in range(m + 1):  # NaN-ignoring, as numpy's nanmax
        a = abs(u[j])
        if a > u_max:
            u_max = a
        a = abs(v[j])
        if a > v_max:
            v_max = a
    s_max = 0.0
    for j in range(m):
        a = abs(v[j + 1] - v[j]) / dx
        if a > s_max:
            s_max = a
    memo[M_U_MAX] = u_max
    memo[M_V_MAX] = v_max
    memo[M_SLOPE_MAX] = s_max
    return h_e, eq_q[0]
