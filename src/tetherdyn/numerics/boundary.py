"""The moving reel-out boundary and the reel coordinate, shared by the time steppers.

On the Lagrangian mesh the segment next to the reel-out point O has reference length
``h = l - m dx``, kept in ``[(1 - eta) dx, (2 + eta) dx]`` (``eta`` =
``ACTIVATION_HYSTERESIS``, so the final state never sits on a threshold).  Deploying a
node places it on the segment O -> m at its material position, with the velocity
interpolated between node m and the material at O (moving with the reel along the
segment): momentum and strain energy are conserved exactly.  Winding node m onto the
drum hands the mass h/2 of node m to node m-1 with its momentum share; the rest goes
to the drum (an inelastic loss of second order in the velocity difference).

Both schemes take an event at the end of the step in which h crosses a threshold and
then correct the velocities next to it for the time since the crossing
(``node_event``, ``correct_event``), so that the event time is not quantized to the
step (second order in time with the boundary moving; docs/model.md, section 4.9).

Every function works for either dimension of the node arrays (a planar or a 3-D run):
the loops run over the arrays' component axis, and :func:`node_event_nd` takes the
run's ``proto`` zero tuple (:mod:`tetherdyn.physics.vector`).
"""

from __future__ import annotations

import math

from numba import njit

from ..physics import environment, reel
from ..physics.equilibrium import equilibrium_reelout_strain
from ..physics.vector import ZERO, row_as, tuple_setitem
from .mesh import (
    ACTIVATION_HYSTERESIS,
    INTEGERS,
    SCALARS,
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
    seg2 = pos[m, 0] ** 2
    for c in range(1, pos.shape[1]):
        seg2 += pos[m, c] ** 2
    seg = math.sqrt(seg2)
    for c in range(pos.shape[1]):
        o = rate * pos[m, c] / seg  # material at O moves with the reel along the segment
        pos[m + 1, c] = frac * pos[m, c]
        vel[m + 1, c] = frac * vel[m, c] + (1.0 - frac) * o
    return m + 1


@njit(cache=True)
def wind_node(vel, m, h, dx):
    """Wind node m onto the drum; node m-1 takes the mass h/2 with its momentum share."""
    m_keep = dx
    m_take = 0.5 * h
    wsum = m_keep + m_take
    for c in range(vel.shape[1]):
        vel[m - 1, c] = (m_keep * vel[m - 1, c] + m_take * vel[m, c]) / wsum
    return m - 1


@njit(cache=True)
def node_event(kind, pos, vel, acc, m, h, dx, rate, l_acc, env):
    """:func:`node_event_nd` of a planar state."""
    return node_event_nd(ZERO, kind, pos, vel, acc, m, h, dx, rate, l_acc, env)


@njit(cache=True)
def node_event_nd(proto, kind, pos, vel, acc, m, h, dx, rate, l_acc, env):
    """Deploy (kind +1) or wind (-1) a node at the end of a step; returns (m, old) where
    ``old`` (two tuples like ``proto``) holds what ``correct_event`` needs of the old mesh.

    ``acc``: the non-Coriolis accelerations on the old mesh at the step's end; ``l_acc``
    the reel's l'' (0 for a kinematic reel); ``env`` the environment
    (:func:`tetherdyn.physics.environment.at`), for the Coriolis term.  Deploying: node m's
    acceleration and the full acceleration of the new node's material point on the old
    straight segment, r = f r_m with f = 1 - dx/h (h grows with l), f a_m + 2 f' v_m + f'' r_m
    with f' = dx l'/h^2, f'' = dx l''/h^2 - 2 dx l'^2/h^3 (a_m with its Coriolis part).
    Winding: the merged node's momentum-weighted acceleration, and the velocity change
    that its momentum share h/2 / (dx + h/2) taken at h = h_lo (where it would have
    merged) makes.  (docs/model.md, section 4.9)
    """
    a0 = proto
    a1 = proto
    if kind == 1:
        frac = (h - dx) / h
        f1 = dx * rate / (h * h)
        f2 = dx * l_acc / (h * h) - 2.0 * dx * rate * rate / (h * h * h)
        cor = environment.coriolis(env, row_as(vel, m, proto))
        for c in range(len(proto)):
            a0 = tuple_setitem(a0, c, acc[m, c])
            tot = frac * (acc[m, c] + cor[c]) + 2.0 * f1 * vel[m, c] + f2 * pos[m, c]
            a1 = tuple_setitem(a1, c, tot)
        return deploy_node(pos, vel, m, h, dx, rate), (a0, a1)
    w = 0.5 * h / (dx + 0.5 * h)
    h_lo = activation_thresholds(dx)[0]
    dw = 0.5 * h_lo / (dx + 0.5 * h_lo) - w
    for c in range(len(proto)):
        a0 = tuple_setitem(a0, c, (1.0 - w) * acc[m - 1, c] + w * acc[m, c])
        a1 = tuple_setitem(a1, c, dw * (vel[m, c] - vel[m - 1, c]))
    return wind_node(vel, m, h, dx), (a0, a1)


@njit(cache=True)
def correct_event(kind, tau, vel, acc, m, env, old):
    """Make a node event taken at the step's end act as if at its crossing, ``tau`` earlier.

    ``acc``: the non-Coriolis accelerations on the new mesh, ``m`` the new last node.  The
    nodes whose acceleration jumps at the event (m-1 and m after deploying, m after
    winding) get the velocity they would have gained on the new mesh meanwhile,
    ``tau (a_new - a_old)``; without it the event time is quantized to the step, an
    O(dt) error in their velocities (their positions are O(dt^2) off either way).
    """
    a0, a1 = old
    if kind == 1:
        for c in range(len(a0)):
            vel[m - 1, c] += tau * (acc[m - 1, c] - a0[c])
        cor = environment.coriolis(env, row_as(vel, m, a0))
        for c in range(len(a0)):
            vel[m, c] = vel[m, c] + tau * (acc[m, c] + cor[c] - a1[c])
    else:
        for c in range(len(a0)):
            vel[m, c] += a1[c] + tau * (acc[m, c] - a0[c])


@njit(cache=True)
def crossing_time(h_start, h, h_lo, h_hi, dt):
    """Time from the threshold crossing to the step's end (h linear over a kinematic step;
    its curvature is an O(dt^2) correction for a dynamic one)."""
    threshold = h_hi if h >= h_hi else h_lo
    return dt * min(1.0, max(0.0, (h - threshold) / (h - h_start)))


@njit(cache=True, inline="always")
def reel_terms(env, length, prm):
    """(reel mass, gravity term G(l), equilibrium reel force Q_e) at ``length``: the
    l-dependent inputs of a torque law (``physics.reel`` interface), ``env`` the environment
    (:func:`tetherdyn.physics.environment.at`).

    The laws feed back the work-conjugate reel force -dE/dl = eps + eps^2/2 + ...; its
    equilibrium value is Q_e = eps_e + eps_e^2/2 with eps_e from Eqs. (6)-(7), so that a law
    that aims at equilibrium rests exactly there.
    """
    mass = reel.reel_mass(length, prm.drum_mass)
    grav = environment.reel_gravity_force(env, length, prm.drum_radius)
    eps_e = equilibrium_reelout_strain(length, env.omega, env.offset, prm.subsatellite_mass)
    return mass, grav, eps_e + 0.5 * eps_e * eps_e


@njit(cache=True)
def law_command(law, ctrl, length, rate, q_l, mass, grav, q_e, r_d, time):
    """(torque, l'', saturated) of a torque law ``law[0]`` (its inputs given) within the
    motor's limits (:func:`tetherdyn.physics.reel.motor_command`), Eq. (2a)."""
    torque = law[0](ctrl, length, rate, q_l, mass, grav, q_e, r_d, time, 0.0)
    return reel.motor_command(torque, ctrl, rate, q_l, mass, grav, r_d)


@njit(cache=True)
def reel_acceleration(law, ctrl, env, length, rate, q_l, prm, time):
    """(torque, l'', saturated) of a torque law at the current reel state and time."""
    mass, grav, q_e = reel_terms(env, length, prm)
    return law_command(law, ctrl, length, rate, q_l, mass, grav, q_e, prm.drum_radius, time)


@njit(cache=True)
def holding_torque(env, length, q_l, prm):
    """Torque that holds a kinematic reel (l'' = 0), from Eq. (2a)."""
    grav = environment.reel_gravity_force(env, length, prm.drum_radius)
    return prm.drum_radius * (q_l - grav)


@njit(cache=True)
def kinematic_length(law, ctrl, length, rate, prm, time, dt):
    """Length at ``time + dt`` of a kinematic law ``law[1]`` (l' prescribed), the step held
    to ``|l(t + dt) - l| <= rate_limit dt``."""
    new = law[1](ctrl, length, rate, 0.0, 0.0, 0.0, 0.0, prm.drum_radius, time, dt)
    step = ctrl[reel.CONTROL.rate_limit] * dt
    if new - length > step:  # never with an infinite rate limit
        new = length + step
    elif length - new > step:
        new = length - step
    return new


@njit(cache=True)
def end_of_step(
    scalars,
    integers,
    m,
    dt,
    torque0,
    rate0,
    rate,
    q_l0,
    q_l,
    k_gain,
    inflow_pot0,
    inflow_pot,
    ctrl,
    r_d,
):
    """Trapezoidal running integrals and counters of one step (layout ``S_*``, ``I_*``).

    ``inflow_pot0``/``inflow_pot``: minus the environment's potential per unit mass at O at
    the step's start and end (:func:`tetherdyn.physics.environment.inflow_potential`);
    ``ctrl`` the control vector (the motor's efficiencies), ``r_d`` the drum radius.
    """
    half = 0.5 * dt
    scalars[SCALARS.motor_energy] += half * (
        reel.electrical_power(torque0, rate0, r_d, ctrl)
        + reel.electrical_power(scalars[SCALARS.torque], rate, r_d, ctrl)
    )
    scalars[SCALARS.torque_integral] += half * (torque0 + scalars[SCALARS.torque])
    scalars[SCALARS.dissipation] += half * k_gain * (rate0 * rate0 + rate * rate)
    scalars[SCALARS.reel_work] += half * (q_l0 * rate0 + q_l * rate)
    scalars[SCALARS.inflow] += half * (
        rate0 * (0.5 * rate0 * rate0 - inflow_pot0) + rate * (0.5 * rate * rate - inflow_pot)
    )
    integers[INTEGERS.step] += 1
    integers[INTEGERS.node_steps] += m + 1
    scalars[SCALARS.time] += dt


@njit(cache=True)
def finish(pos, scalars, integers, m, length, rate):
    """Store the reel state and flag a non-finite node position; True when no fault."""
    integers[INTEGERS.m] = m
    scalars[SCALARS.length] = length
    scalars[SCALARS.rate] = rate
    if integers[INTEGERS.status] == 0:
        for j in range(m + 1):
            finite = True
            for c in range(pos.shape[1]):
                finite = finite and math.isfinite(pos[j, c])
            if not finite:
                integers[INTEGERS.status] = STATUS_NONFINITE
                break
    return integers[INTEGERS.status] == 0
