"""Reel drum dynamics, Eq. (2a), and the drum-torque laws, Eqs. (14)-(15).

Compiled functions the time steppers call every step (the gravity-gradient force G(l) of
the wound tether is :func:`tetherdyn.physics.environment.reel_gravity_force`, the
equilibrium strain at O :func:`tetherdyn.physics.equilibrium.equilibrium_reelout_strain`).  The law objects users choose
live in :mod:`tetherdyn.control.laws`; they only fill the control vector (layout
``C_*``) read here.  Dimensionless: torque unit E_T A_T L, force unit E_T A_T.
"""

from __future__ import annotations

import numpy as np
from numba import njit

LOCKED = 0
PRESCRIBED_RATE = 1
PRESCRIBED_TORQUE = 2
MISSION_FUNCTION = 3

# layout of the control vector
C_LAW = 0
C_A1 = 1
C_A2 = 2
C_A3 = 3
C_P = 4
C_K = 5
C_TARGET = 6  # l_m (mission function) or the stop length (prescribed rate)
C_TORQUE = 7  # prescribed drum torque Tr
C_RATE = 8  # prescribed reel rate l'
C_TORQUE_LIMIT = 9  # |Tr| limit (inf: none)
C_SIZE = 10


@njit(cache=True)
def reel_mass(length: float, drum_mass: float) -> float:
    """Inertia of drum and wound tether on the reel coordinate, m_D/2 + 1 - l (Eq. 2a)."""
    return 0.5 * drum_mass + 1.0 - length


@njit(cache=True)
def reel_command(
    c: np.ndarray,
    length: float,
    rate: float,
    reel_force: float,
    mass: float,
    gravity: float,
    eps_e: float,
    r_d: float,
) -> tuple[float, float, bool]:
    """(drum torque Tr, reel acceleration l'', saturated) for the dynamic laws.

    Eq. (2a): ``mass l'' + gravity - reel_force + Tr / r_D = 0`` with ``reel_force`` the
    discrete, work-conjugate tension at the reel-out point (``-dE/dl``, eps_{L-l} to
    leading order; ERRATA pitfalls) and ``mass = m_D/2 + 1 - l``.  ``eps_e`` is the
    equilibrium value of the same fed-back quantity (the stepper passes
    ``eps_e + eps_e^2/2``), so that the closed loop rests exactly at l = l_m.

    Mission function, Eqs. (14)-(15)::

        Tr/r_D = (k/a1) l' mass - gravity + eps_{L-l}
                 + mass {(a2/a1) l^(p-1) (l - l_m) [(p/2)(l - l_m) + l]
                         + (a3/a1) (l'^2/2 - eps_{L-l} + eps_{e,L-l})}
    """
    law = int(c[C_LAW])
    if law == MISSION_FUNCTION:
        a1 = c[C_A1]
        lm = c[C_TARGET]
        p = c[C_P]
        shape = (
            c[C_A2] / a1 * length ** (p - 1.0) * (length - lm) * (0.5 * p * (length - lm) + length)
        )
        energy = c[C_A3] / a1 * (0.5 * rate * rate - reel_force + eps_e)
        free = c[C_K] / a1 * rate * mass  # Eq. (15) divided by r_D
        torque = r_d * (free - gravity + reel_force + mass * (shape + energy))
    elif law == PRESCRIBED_TORQUE:
        torque = c[C_TORQUE]
    else:
        torque = 0.0
    saturated = False
    limit = c[C_TORQUE_LIMIT]
    if torque > limit:
        torque = limit
        saturated = True
    elif torque < -limit:
        torque = -limit
        saturated = True
    return torque, (reel_force - torque / r_d - gravity) / mass, saturated
