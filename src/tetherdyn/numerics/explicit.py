"""Explicit central-difference time stepping (the paper's scheme), compiled with numba.

Written in kick-drift-kick form, which is algebraically the central-difference scheme
``(r+ - 2r + r-)/dt^2 = a(r) - 2 Omega z x (r+ - r-)/(2 dt)``: the Coriolis term uses
the central velocity, so each node needs a closed-form 2x2 solve and the scheme stays
explicit.  Second order in time and space; stable for ``c dt/dx < 1`` (c = 1 here).

The reel coordinate l is stepped the same way (Eq. 2a, torque from the control
vector), and the moving reel-out boundary is handled on the Lagrangian mesh: the
segment next to the reel-out point has reference length ``h = l - m dx``; when it
grows past ``(2 + eta) dx`` the next node is deployed on that segment (position and
velocity interpolated linearly between O and node m: momentum and strain energy are
conserved exactly), and when it shrinks below ``(1 - eta) dx`` node m is wound onto the
drum (its momentum shared with node m-1 in proportion to the mass each takes).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..physics import reel
from ..physics.tether import (
    P_COMPRESSION,
    P_DCOSA,
    P_DX,
    P_MS,
    P_OMEGA,
    P_RD,
    P_STRAIN,
    elastic_forces_into,
    node_mass,
)
from .boundary import (
    activation_thresholds,
    correct_event,
    crossing_time,
    end_of_step,
    finish,
    holding_torque,
    kinematic_length,
    law_command,
    node_event,
    reel_acceleration,
    reel_terms,
)
from .mesh import (
    I_ACTIVATIONS,
    I_DEACTIVATIONS,
    I_M,
    I_SATURATED,
    I_STATUS,
    S_LENGTH,
    S_RATE,
    S_TIME,
    S_TORQUE,
    STATUS_NONFINITE,
    STATUS_REELED_IN,
    STATUS_REELED_OUT,
)

ORDER_TIME = 2
ORDER_SPACE = 2


@njit(cache=True)
def accelerations(pos, m, length, prm, force, eps, inv_mass, acc, scratch):
    """Non-Coriolis accelerations (elastic + gravity gradient) of nodes 0..m.

    Returns ``-dE/dl``, the work-conjugate tension at the reel-out point.
    """
    dx = prm[P_DX]
    h = length - m * dx
    out = elastic_forces_into(
        pos, m, h, dx, int(prm[P_STRAIN]), int(prm[P_COMPRESSION]), force, eps, scratch
    )
    om2x3 = 3.0 * prm[P_OMEGA] ** 2
    dca = prm[P_DCOSA]
    for j in range(m + 1):
        acc[j, 0] = force[j, 0] * inv_mass[j] + om2x3 * (dca + pos[j, 0])
        acc[j, 1] = force[j, 1] * inv_mass[j]
    return out[3]


@njit(cache=True)
def _fill_inverse_masses(m, length, prm, inv_mass):
    dx = prm[P_DX]
    h = length - m * dx
    for j in range(m + 1):
        inv_mass[j] = 1.0 / node_mass(j, m, h, dx, prm[P_MS])


@njit(cache=True)
def _event(
    kind,
    tau,
    pos,
    vel,
    m,
    length,
    rate,
    l_acc,
    prm,
    ctrl,
    law,
    kinematic,
    inv_mass,
    force,
    eps,
    acc,
    scratch,
    scalars,
    integers,
):
    """Deploy (kind +1) or wind (-1) a node at the end of a step (positions and velocities
    at one time level), ``tau`` after the threshold was crossed (``boundary.node_event``,
    ``boundary.correct_event``); refresh the masses, accelerations, torque and l''.

    Returns (m, l'', q_l); a tether reeled fully out or in sets ``integers[I_STATUS]``
    and leaves the mesh as it was.
    """
    dx = prm[P_DX]
    omega = prm[P_OMEGA]
    if kind == 1 and m + 1 >= pos.shape[0]:
        integers[I_STATUS] = STATUS_REELED_OUT
        return m, l_acc, 0.0
    if kind == -1 and m <= 1:
        integers[I_STATUS] = STATUS_REELED_IN
        return m, l_acc, 0.0
    m, old = node_event(
        kind, pos, vel, acc, m, length - m * dx, dx, rate, 0.0 if kinematic else l_acc, omega
    )
    if kind == 1:
        integers[I_ACTIVATIONS] += 1
    else:
        integers[I_DEACTIVATIONS] += 1
    _fill_inverse_masses(m, length, prm, inv_mass)
    q_l = accelerations(pos, m, length, prm, force, eps, inv_mass, acc, scratch)
    correct_event(kind, tau, vel, acc, m, omega, old)
    if kinematic:
        scalars[S_TORQUE] = holding_torque(length, q_l, prm)
    else:
        torque, l_acc, _ = reel_acceleration(law, ctrl, length, rate, q_l, prm, scalars[S_TIME])
        scalars[S_TORQUE] = torque
    return m, l_acc, q_l


@njit(cache=True)
def advance(
    pos, vel, scalars, integers, prm, ctrl, law_addresses, dt, n_steps, force, eps, acc, jac, jstate
):
    """Advance the state ``n_steps`` steps of ``dt`` in place (any reel law: ``ctrl`` and
    ``law_addresses`` are its vector and functions, :class:`tetherdyn.physics.reel.ReelControl`).

    ``jac``/``jstate`` are the implicit schemes' persistent work arrays (unused here).

    Nodes are deployed or wound after a whole step, with positions and velocities at the
    same time level, and the velocities of the nodes next to the event are corrected for
    the time since the threshold was crossed (``_event``): the scheme stays second order
    in time with the boundary moving.  (Splitting the step at the crossing does the same
    but is unstable at the paper's Courant number: two kick-drift-kick maps of different
    steps near the stability limit do not compose to a stable one.)

    Stops early, setting ``integers[I_STATUS]``, on a non-finite state or when the
    tether is reeled fully in or out.  Returns True when no fault occurred.
    """
    n_nodes = pos.shape[0]
    dx = prm[P_DX]
    omega = prm[P_OMEGA]
    dca = prm[P_DCOSA]
    a = omega * dt
    inv = 1.0 / (1.0 + a * a)
    half = 0.5 * dt
    law = reel.law_functions(law_addresses)
    kinematic = ctrl[reel.C_KINEMATIC] != 0.0
    held = ctrl[reel.C_HELD] != 0.0
    k_gain = ctrl[reel.C_DISSIPATION]
    inflow_pot = 1.5 * omega * omega * dca * dca
    h_lo, h_hi = activation_thresholds(dx)
    inv_mass = np.empty(n_nodes)
    scratch = np.empty((n_nodes + 1, 4))

    m = integers[I_M]
    length = scalars[S_LENGTH]
    rate = scalars[S_RATE]
    if held:
        rate = 0.0
    _fill_inverse_masses(m, length, prm, inv_mass)
    q_l = accelerations(pos, m, length, prm, force, eps, inv_mass, acc, scratch)
    l_acc = 0.0
    if not kinematic:
        torque, l_acc, _ = reel_acceleration(law, ctrl, length, rate, q_l, prm, scalars[S_TIME])
        scalars[S_TORQUE] = torque
    else:
        scalars[S_TORQUE] = holding_torque(length, q_l, prm)
    for _ in range(n_steps):
        h_start = length - m * dx
        # kick (half) and drift
        for j in range(m + 1):
            vx = vel[j, 0] + half * (acc[j, 0] + 2.0 * omega * vel[j, 1])
            vy = vel[j, 1] + half * (acc[j, 1] - 2.0 * omega * vel[j, 0])
            vel[j, 0] = vx
            vel[j, 1] = vy
            pos[j, 0] += dt * vx
            pos[j, 1] += dt * vy
        rate0 = rate
        q_l0 = q_l
        torque0 = scalars[S_TORQUE]
        t_start = scalars[S_TIME]
        t_end = t_start + dt
        if held:
            rate_half = 0.0
            new_length = length
        elif kinematic:
            new_length = kinematic_length(law, ctrl, length, rate, prm, t_start, dt)
            rate_half = (new_length - length) / dt
        else:
            rate_half = rate + half * l_acc
            new_length = length + dt * rate_half
        length = new_length
        if not held:
            # node m's lumped mass (dx + h)/2 follows the reel
            inv_mass[m] = 1.0 / node_mass(m, m, length - m * dx, dx, prm[P_MS])
        q_l = accelerations(pos, m, length, prm, force, eps, inv_mass, acc, scratch)
        # kick (half), Coriolis with the central velocity: closed-form 2x2 solve
        for j in range(m + 1):
            bx = vel[j, 0] + half * acc[j, 0]
            by = vel[j, 1] + half * acc[j, 1]
            vel[j, 0] = (bx + a * by) * inv
            vel[j, 1] = (by - a * bx) * inv
        if kinematic:
            rate = rate_half
            scalars[S_TORQUE] = holding_torque(length, q_l, prm)
        else:
            # implicit half kick of the reel (the law depends on l'): fixed point, contraction ~ dt
            # (the l-dependent inputs of the law once: the law is an opaque call)
            mass_r, grav_r, q_e = reel_terms(length, prm)
            r_d = prm[P_RD]
            y = rate_half + half * l_acc
            for _it in range(4):
                torque, l_acc, sat = law_command(
                    law, ctrl, length, y, q_l, mass_r, grav_r, q_e, r_d, t_end
                )
                y = rate_half + half * l_acc
            rate = y
            # l'' at the final rate: what a fresh call would compute from this state
            torque, l_acc, sat = law_command(
                law, ctrl, length, rate, q_l, mass_r, grav_r, q_e, r_d, t_end
            )
            scalars[S_TORQUE] = torque
            if sat:
                integers[I_SATURATED] += 1
        end_of_step(scalars, integers, m, dt, torque0, rate0, rate, q_l0, q_l, k_gain, inflow_pot)
        # moving boundary: deploy or wind a node, at the step's end
        h = length - m * dx
        kind = 1 if h >= h_hi else (-1 if h < h_lo else 0)
        if kind != 0:
            tau = crossing_time(h_start, h, h_lo, h_hi, dt)
            m, l_acc, q_l = _event(
                kind,
                tau,
                pos,
                vel,
                m,
                length,
                rate,
                l_acc,
                prm,
                ctrl,
                law,
                kinematic,
                inv_mass,
                force,
                eps,
                acc,
                scratch,
                scalars,
                integers,
            )
            if integers[I_STATUS] != 0:
                break
        if not (np.isfinite(pos[0, 0]) and np.isfinite(pos[0, 1]) and np.isfinite(rate)):
            integers[I_STATUS] = STATUS_NONFINITE
            break
    return finish(pos, scalars, integers, m, length, rate)


def advance_locked(pos, vel, scalars, integers, prm, dt, n_steps, force, eps, acc):
    """Advance with the reel locked (stationkeeping: l fixed, l' = 0)."""
    held = reel.held_reel()
    return advance(
        pos,
        vel,
        scalars,
        integers,
        prm,
        held.vector,
        held.addresses,
        dt,
        n_steps,
        force,
        eps,
        acc,
        np.zeros((4, 1, 4)),
        np.zeros(6),
    )
