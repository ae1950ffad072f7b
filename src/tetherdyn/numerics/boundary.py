"""The moving reel-out boundary and the reel coordinate, shared by the time steppers.

On the Lagrangian mesh the segment next to the reel-out point O has reference length
``h = l - m dx``, kept in ``[(1 - eta) dx, (2 + eta) dx]`` (``eta`` =
``ACTIVATION_HYSTERESIS``, so the final state never sits on a threshold).  Deploying a
node places it on the segment O -> m at its material position, with the velocity
interpolated between node m and the material at O (moving with the reel along the
segment): momentum and strain energy are conserved exactly.  Winding node m onto the
drum hands the mass h/2 of node m to node m-1 with its momentum share; the rest goes
to the drum (an inelastic loss of second order in the velocity difference).
"""

from __future__ import annotations

import math

from numba import njit

from ..physics import reel
from ..physics.tether import P_DCOSA, P_MD, P_MS, P_OMEGA, P_RD
from .mesh import (
    ACTIVATION_HYSTERESIS,
    I_M,
    I_NODE_STEPS,
    I_STATUS,
    I_STEP,
    S_DISSIPATION,
    S_INFLOW,
    S_LENGTH,
    S_RATE,
    S_REEL_WORK,
    S_TIME,
    S_TORQUE,
    S_TORQUE_INTEGRAL,
    STATUS_NONFINITE,
)


def activation_thresholds(dx: float) -> tuple[float, float]:
    """(h_lo, h_hi): wind node m when h < h_lo, deploy node m+1 when h >= h_hi."""
    return (1.0 - ACTIVATION_HYSTERESIS) * dx, (2.0 + ACTIVATION_HYSTERESIS) * dx


activation_thresholds = njit(cache=True)(activation_thresholds)


@njit(cache=True)
def deploy_node(pos, vel, m, h, dx, rate):
    """Deploy node m+1 on the segment O -> m; returns the new m."""
    frac = (h - dx) / h  # reference position of node m+1 on the segment, from O
    seg = math.sqrt(pos[m, 0] ** 2 + pos[m, 1] ** 2)
    ox = rate * pos[m, 0] / seg  # material at O moves with the reel along the segment
    oy = rate * pos[m, 1] / seg
    pos[m + 1, 0] = frac * pos[m, 0]
    pos[m + 1, 1] = frac * pos[m, 1]
    vel[m + 1, 0] = frac * vel[m, 0] + (1.0 - frac) * ox
    vel[m + 1, 1] = frac * vel[m, 1] + (1.0 - frac) * oy
    return m + 1


@njit(cache=True)
def wind_node(vel, m, h, dx):
    """Wind node m onto the drum; node m-1 takes the mass h/2 with its momentum share."""
    m_keep = dx
    m_take = 0.5 * h
    wsum = m_keep + m_take
    vel[m - 1, 0] = (m_keep * vel[m - 1, 0] + m_take * vel[m, 0]) / wsum
    vel[m - 1, 1] = (m_keep * vel[m - 1, 1] + m_take * vel[m, 1]) / wsum
    return m - 1


@njit(cache=True)
def reel_acceleration(ctrl, length, rate, q_l, prm):
    """(torque, l'', saturated) of the dynamic laws at the current reel state."""
    mass = reel.reel_mass(length, prm[P_MD])
    grav = reel.gravity_reel_force(length, prm[P_OMEGA], prm[P_DCOSA], prm[P_RD])
    eps_e = reel.equilibrium_reelout_strain(length, prm[P_OMEGA], prm[P_DCOSA], prm[P_MS])
    # the law feeds back the work-conjugate reel force -dE/dl = eps + eps^2/2 + ...; its
    # equilibrium value is eps_e + eps_e^2/2 (see physics.reel.reel_command)
    q_e = eps_e + 0.5 * eps_e * eps_e
    return reel.reel_command(ctrl, length, rate, q_l, mass, grav, q_e, prm[P_RD])


@njit(cache=True)
def holding_torque(length, q_l, prm):
    """Torque that holds a kinematic reel (l'' = 0), from Eq. (2a)."""
    grav = reel.gravity_reel_force(length, prm[P_OMEGA], prm[P_DCOSA], prm[P_RD])
    return prm[P_RD] * (q_l - grav)


@njit(cache=True)
def prescribed_length(ctrl, length, dt):
    """Length after one step of the kinematic reel: l' = rate until the stop length, exactly."""
    target = ctrl[reel.C_TARGET]
    new_length = length + dt * ctrl[reel.C_RATE]
    if ctrl[reel.C_RATE] > 0.0:
        return min(new_length, max(target, length))
    return max(new_length, min(target, length))


@njit(cache=True)
def end_of_step(scalars, integers, m, dt, torque0, rate0, rate, q_l0, q_l, k_gain, inflow_pot):
    """Trapezoidal running integrals and counters of one step (layout ``S_*``, ``I_*``)."""
    half = 0.5 * dt
    scalars[S_TORQUE_INTEGRAL] += half * (torque0 + scalars[S_TORQUE])
    scalars[S_DISSIPATION] += half * k_gain * (rate0 * rate0 + rate * rate)
    scalars[S_REEL_WORK] += half * (q_l0 * rate0 + q_l * rate)
    scalars[S_INFLOW] += half * (
        rate0 * (0.5 * rate0 * rate0 - inflow_pot) + rate * (0.5 * rate * rate - inflow_pot)
    )
    integers[I_STEP] += 1
    integers[I_NODE_STEPS] += m + 1
    scalars[S_TIME] += dt


@njit(cache=True)
def finish(pos, scalars, integers, m, length, rate):
    """Store the reel state and flag a non-finite node position; True when no fault."""
    integers[I_M] = m
    scalars[S_LENGTH] = length
    scalars[S_RATE] = rate
    if integers[I_STATUS] == 0:
        for j in range(m + 1):
            if not (math.isfinite(pos[j, 0]) and math.isfinite(pos[j, 1])):
                integers[I_STATUS] = STATUS_NONFINITE
                break
    return integers[I_STATUS] == 0
