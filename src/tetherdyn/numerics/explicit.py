"""Explicit central-difference time stepping (the paper's scheme), compiled with numba.

Written in kick-drift-kick form, which is algebraically the central-difference
scheme ``(r+ - 2r + r-)/dt^2 = a(r) - 2 Omega z x (r+ - r-)/(2 dt)``: the Coriolis
term uses the central velocity, so each node needs a closed-form 2x2 solve and the
scheme stays explicit.  Second order in time; stable for ``dt/dx < 1`` (the
longitudinal wave speed is 1 in the paper's units).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..physics.tether import (
    P_COMPRESSION,
    P_DCOSA,
    P_DX,
    P_MS,
    P_OMEGA,
    P_STRAIN,
    elastic_forces,
    first_segment_length,
    node_mass,
)

ORDER_TIME = 2
ORDER_SPACE = 2


@njit(cache=True)
def _accelerations(pos, m, length, prm, force, eps, acc):
    """Non-Coriolis accelerations (elastic + gravity gradient) of nodes 0..m."""
    dx = prm[P_DX]
    h = first_segment_length(length, m, dx)
    out = elastic_forces(pos, m, h, dx, int(prm[P_STRAIN]), int(prm[P_COMPRESSION]), force, eps)
    om2x3 = 3.0 * prm[P_OMEGA] ** 2
    dca = prm[P_DCOSA]
    ms = prm[P_MS]
    for j in range(m + 1):
        mj = node_mass(j, m, h, dx, ms)
        acc[j, 0] = force[j, 0] / mj + om2x3 * (dca + pos[j, 0])
        acc[j, 1] = force[j, 1] / mj
    return out


@njit(cache=True)
def advance_locked(pos, vel, scalars, integers, prm, dt, n_steps, force, eps, acc):
    """Advance ``n_steps`` with the reel locked (stationkeeping: l fixed, l' = 0).

    Arrays are updated in place.  Returns False if a non-finite value appeared.
    """
    m = integers[0]
    length = scalars[1]
    omega = prm[P_OMEGA]
    a = omega * dt
    inv = 1.0 / (1.0 + a * a)
    half = 0.5 * dt
    _accelerations(pos, m, length, prm, force, eps, acc)
    for _ in range(n_steps):
        for j in range(m + 1):
            vx = vel[j, 0] + half * (acc[j, 0] + 2.0 * omega * vel[j, 1])
            vy = vel[j, 1] + half * (acc[j, 1] - 2.0 * omega * vel[j, 0])
            vel[j, 0] = vx
            vel[j, 1] = vy
            pos[j, 0] += dt * vx
            pos[j, 1] += dt * vy
        _accelerations(pos, m, length, prm, force, eps, acc)
        for j in range(m + 1):
            bx = vel[j, 0] + half * acc[j, 0]
            by = vel[j, 1] + half * acc[j, 1]
            vel[j, 0] = (bx + a * by) * inv
            vel[j, 1] = (by - a * bx) * inv
        integers[1] += 1
        scalars[0] += dt
    ok = True
    for j in range(m + 1):
        if not (np.isfinite(pos[j, 0]) and np.isfinite(pos[j, 1])):
            ok = False
    return ok
