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

The same source runs planar and 3-D runs (docs/model_3d.md, section 3D.6): :func:`advance`
is the planar specialization, :func:`advance_3d` the three-dimensional one, both the
generic :func:`advance_nd` with the run's ``proto`` zero tuple.  In 3-D the Coriolis term
still needs only the closed-form 2x2 solve in (X, Y); the Z component is an ordinary kick
with ``a_Z = F_Z / m - Omega^2 Z`` (:mod:`tetherdyn.physics.environment`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.extending import overload

from ..physics import environment, force_terms, reel
from ..physics.force_terms import WORK_SLOTS
from ..physics.layout import unpack
from ..physics.tether import elastic_forces_nd, frame_power_nd, node_mass
from ..physics.vector import ZERO2, ZERO3, row_as, tuple_setitem
from .boundary import (
    activation_thresholds,
    correct_event,
    crossing_time,
    end_of_step,
    finish,
    holding_torque,
    kinematic_length,
    law_command,
    node_event_nd,
    reel_acceleration,
    reel_terms,
)
from .mesh import (
    INTEGERS,
    JAC_ROWS,
    SCALARS,
    STATUS_NONFINITE,
    STATUS_REELED_IN,
    STATUS_REELED_OUT,
    add_term_work,
)

ORDER_TIME = 2
ORDER_SPACE = 2


@njit(cache=True, inline="always")
def _node_acceleration(proto, pos, vel, j, env, force, inv_mass):
    """Node j's acceleration ``force[j] / m_j`` plus the environment's (a tuple of
    ``len(proto)``; no Coriolis term)."""
    a = proto
    for c in range(len(proto)):
        a = tuple_setitem(a, c, force[j, c] * inv_mass[j])
    return environment.add_acceleration(env, row_as(pos, j, proto), row_as(vel, j, proto), j, a)


@njit(cache=True, inline="always")
def _node_accelerations(proto, pos, vel, m, env, force, inv_mass, acc):
    """``acc[j]`` = :func:`_node_acceleration` of nodes 0..m (ndim = ``len(proto)``)."""
    for j in range(m + 1):
        a = _node_acceleration(proto, pos, vel, j, env, force, inv_mass)
        for c in range(len(proto)):
            acc[j, c] = a[c]


def _power_of_node(f_nc, j, c, v):  # pragma: no cover - compiled only (the overload below)
    """``f_nc[j, c] * v``, or 0.0 when ``f_nc`` is None (a pass without the power: the
    unused sum is dead code and compiled away)."""
    raise NotImplementedError("compiled only (numba)")


@overload(_power_of_node, inline="always")
def _power_of_node_overload(f_nc, j, c, v):
    if isinstance(f_nc, types.NoneType):
        return lambda f_nc, j, c, v: 0.0
    return lambda f_nc, j, c, v: f_nc[j, c] * v


@njit(cache=True, inline="always")
def _accelerations_and_kick(proto, pos, vel, m, env, force, inv_mass, acc, half, f_nc):
    """:func:`_node_accelerations` fused with the step's second half kick: node j's
    acceleration into ``acc[j]``, then ``vel[j]`` kicked by ``half`` of it with the Coriolis
    term taken implicitly (:func:`tetherdyn.physics.environment.coriolis_solve`).  The
    arithmetic of the two passes one after the other, in one pass over the nodes.  Returns
    ``(f_nc . v, f_nc . v')`` before and after the kick, each summed in the order of
    :func:`tetherdyn.physics.force_terms.power_of` (the same numbers as two passes; (0, 0)
    for ``f_nc`` None)."""
    pa = 0.0
    pb = 0.0
    for j in range(m + 1):
        a = _node_acceleration(proto, pos, vel, j, env, force, inv_mass)
        b = proto
        for c in range(len(proto)):
            acc[j, c] = a[c]
            pa += _power_of_node(f_nc, j, c, vel[j, c])
            b = tuple_setitem(b, c, vel[j, c] + half * a[c])
        v_new = environment.coriolis_solve(env, half, b)
        for c in range(len(proto)):
            vel[j, c] = v_new[c]
            pb += _power_of_node(f_nc, j, c, v_new[c])
    return pa, pb


@njit(cache=True, inline="always")
def _kick_drift(proto, pos, vel, m, env, acc, half, dt, f_nc):
    """The step's first half kick (the Coriolis term at the current velocity) and the drift
    of nodes 0..m; returns ``f_nc . v`` at the kicked velocities, summed in the order of
    :func:`tetherdyn.physics.force_terms.power_of` (0 for ``f_nc`` None)."""
    p = 0.0
    for j in range(m + 1):
        v = row_as(vel, j, proto)
        cor = environment.coriolis(env, v)
        v_h = proto
        for c in range(len(proto)):
            v_h = tuple_setitem(v_h, c, v[c] + half * (acc[j, c] + cor[c]))
        for c in range(len(proto)):
            vel[j, c] = v_h[c]
            pos[j, c] += dt * v_h[c]
            p += _power_of_node(f_nc, j, c, v_h[c])
    return p


@njit(cache=True)
def _term_forces(t, fdata, findex, pos, vel, mass, m, force, f_nc, f_slot, scale, dummy):
    """The force terms' share of ``force`` on nodes 0..m: the conservative terms at every
    step; the non-conservative ones into ``f_nc`` (rows 0..m) times ``scale`` and added,
    or, with ``scale`` = 0 (a step between two multirate kicks), not evaluated at all.
    With ``scale`` = 1 the arithmetic of :func:`tetherdyn.physics.force_terms.add_forces`.
    With several work slots (``f_slot.shape[0]`` > 1) each slot's share, times ``scale``,
    is also kept in ``f_slot[s]`` (``f_nc`` their sum: the per-term work)."""
    ndim = pos.shape[1]
    if not force_terms.has_nonconservative(findex):
        force_terms.call_terms(t, fdata, findex, pos, vel, mass, m, force, dummy, dummy, 1, -1)
        return
    if force_terms.has_conservative(findex):
        force_terms.call_terms(t, fdata, findex, pos, vel, mass, m, force, dummy, dummy, 1, 1)
    if scale == 0.0:
        return
    if f_slot.shape[0] > 1:  # several work slots: each slot's force apart, then the sum
        for s in range(f_slot.shape[0]):
            for j in range(m + 1):
                for c in range(ndim):
                    f_slot[s, j, c] = 0.0
        force_terms.slot_forces(t, fdata, findex, pos, vel, mass, m, f_slot, dummy, 0)
        for j in range(m + 1):
            for c in range(ndim):
                total = 0.0
                for s in range(f_slot.shape[0]):
                    f_slot[s, j, c] *= scale
                    total += f_slot[s, j, c]
                f_nc[j, c] = total
                force[j, c] += total
        return
    f_nc[: m + 1] = 0.0  # rows 0..m are contiguous: one fill
    force_terms.call_terms(t, fdata, findex, pos, vel, mass, m, f_nc, dummy, dummy, 1, 0)
    if scale != 1.0:  # scaled and added in one pass
        for j in range(m + 1):
            for c in range(ndim):
                f_nc[j, c] *= scale
                force[j, c] += f_nc[j, c]
    else:
        for j in range(m + 1):
            for c in range(ndim):
                force[j, c] += f_nc[j, c]


@njit(cache=True)
def _reopen(f_nc, f_slot, acc, inv_mass, m, ratio):
    """The multirate kick's second half for a window of another length: ``f_nc`` and its
    share of ``acc`` (nodes 0..m) times ``ratio`` (the new over the old window length);
    with several work slots their shares ``f_slot`` too."""
    for j in range(m + 1):
        for c in range(f_nc.shape[1]):
            extra = (ratio - 1.0) * f_nc[j, c]
            acc[j, c] += extra * inv_mass[j]
            f_nc[j, c] += extra
    if f_slot.shape[0] > 1:
        for s in range(f_slot.shape[0]):
            for j in range(m + 1):
                for c in range(f_nc.shape[1]):
                    f_slot[s, j, c] *= ratio


@njit(cache=True)
def _slot_powers(f_nc, f_slot, vel, m, out):
    """``out[s]`` = the power of work slot s's share of the non-conservative forces at
    ``vel`` (one slot: ``f_nc``'s)."""
    if f_slot.shape[0] > 1:
        for s in range(f_slot.shape[0]):
            out[s] = force_terms.power_of(f_slot[s], vel, m)
    else:
        out[0] = force_terms.power_of(f_nc, vel, m)


@njit(cache=True)
def _node_forces(
    proto,
    pos,
    vel,
    m,
    length,
    prm,
    env,
    force,
    eps,
    scratch,
    mass,
    fdata,
    findex,
    f_nc,
    f_slot,
    scale,
):
    """Elastic forces and the force terms ``fdata``/``findex`` on nodes 0..m into ``force``
    (:class:`tetherdyn.physics.force_terms.ForceSet`; None for both without terms, and
    the branch is compiled away; ``mass``: the node masses; the non-conservative terms'
    share, times ``scale`` (the multirate kick: k or 0, :func:`_term_forces`; -1 when no
    term acts at this step), also in ``f_nc``).  Returns ``-dE/dl``, the work-conjugate tension at O."""
    dx = prm.dx
    h = length - m * dx
    out = elastic_forces_nd(
        proto, pos, m, h, dx, prm.strain_model, prm.compression, force, eps, scratch
    )
    if findex is not None and scale >= 0.0:  # (scale < 0: no term acts at this step)
        # the Jacobian arguments are never touched without F_JACOBIAN (the interface)
        dummy = force
        _term_forces(env.time, fdata, findex, pos, vel, mass, m, force, f_nc, f_slot, scale, dummy)
    return out[3]


@njit(cache=True)
def accelerations(
    proto,
    pos,
    vel,
    m,
    length,
    prm,
    env,
    force,
    eps,
    inv_mass,
    acc,
    scratch,
    mass,
    fdata,
    findex,
    f_nc,
    f_slot,
    scale,
):
    """Non-Coriolis accelerations (elastic + environment + force terms) of nodes 0..m,
    ndim = ``len(proto)`` (:func:`_node_forces`, then :func:`_node_accelerations`).

    ``env``: the environment at the time of ``pos`` (:func:`tetherdyn.physics.environment.at`);
    ``scale``: the non-conservative terms' multirate factor (:func:`_term_forces`).
    Returns ``-dE/dl``, the work-conjugate tension at the reel-out point.
    """
    q_l = _node_forces(
        proto,
        pos,
        vel,
        m,
        length,
        prm,
        env,
        force,
        eps,
        scratch,
        mass,
        fdata,
        findex,
        f_nc,
        f_slot,
        scale,
    )
    _node_accelerations(proto, pos, vel, m, env, force, inv_mass, acc)
    return q_l


@njit(cache=True)
def _fill_inverse_masses(m, length, prm, inv_mass, mass):
    """``inv_mass[j] = 1 / m_j`` and ``mass[j] = m_j`` (the masses, for the force terms)."""
    dx = prm.dx
    h = length - m * dx
    for j in range(m + 1):
        inv_mass[j] = 1.0 / node_mass(j, m, h, dx, prm.subsatellite_mass)
        mass[j] = node_mass(j, m, h, dx, prm.subsatellite_mass)


@njit(cache=True)
def _event(
    proto,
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
    mass,
    fdata,
    findex,
    f_nc,
    f_slot,
    scale,
):
    """Deploy (kind +1) or wind (-1) a node at the end of a step (positions and velocities
    at one time level), ``tau`` after the threshold was crossed (``boundary.node_event``,
    ``boundary.correct_event``); refresh the masses, accelerations, torque and l''.

    Returns (m, l'', q_l); a tether reeled fully out or in sets ``integers[INTEGERS.status]``
    and leaves the mesh as it was.
    """
    dx = prm.dx
    env = environment.at(scalars[SCALARS.time], prm)
    if kind == 1 and m + 1 >= pos.shape[0]:
        integers[INTEGERS.status] = STATUS_REELED_OUT
        return m, l_acc, 0.0
    if kind == -1 and m <= 1:
        integers[INTEGERS.status] = STATUS_REELED_IN
        return m, l_acc, 0.0
    m, old = node_event_nd(
        proto, kind, pos, vel, acc, m, length - m * dx, dx, rate, 0.0 if kinematic else l_acc, env
    )
    if kind == 1:
        integers[INTEGERS.activations] += 1
    else:
        integers[INTEGERS.deactivations] += 1
    _fill_inverse_masses(m, length, prm, inv_mass, mass)
    q_l = accelerations(
        proto,
        pos,
        vel,
        m,
        length,
        prm,
        env,
        force,
        eps,
        inv_mass,
        acc,
        scratch,
        mass,
        fdata,
        findex,
        f_nc,
        f_slot,
        scale,
    )
    correct_event(kind, tau, vel, acc, m, env, old)
    if kinematic:
        scalars[SCALARS.torque] = holding_torque(env, length, q_l, prm)
    else:
        torque, l_acc, _ = reel_acceleration(
            law, ctrl, env, length, rate, q_l, prm, scalars[SCALARS.time]
        )
        scalars[SCALARS.torque] = torque
    return m, l_acc, q_l


@njit(cache=True)
def advance(
    pos,
    vel,
    scalars,
    integers,
    prm_vec,
    ctrl,
    law_addresses,
    dt,
    n_steps,
    force,
    eps,
    acc,
    jac,
    jstate,
    fdata,
    findex,
    orbit,
):
    """Advance a planar state (node arrays of shape (n, 2)): :func:`advance_nd`."""
    return advance_nd(
        ZERO2,
        pos,
        vel,
        scalars,
        integers,
        prm_vec,
        ctrl,
        law_addresses,
        dt,
        n_steps,
        force,
        eps,
        acc,
        jac,
        jstate,
        fdata,
        findex,
        orbit,
    )


@njit(cache=True)
def advance_3d(
    pos,
    vel,
    scalars,
    integers,
    prm_vec,
    ctrl,
    law_addresses,
    dt,
    n_steps,
    force,
    eps,
    acc,
    jac,
    jstate,
    fdata,
    findex,
    orbit,
):
    """Advance a 3-D state (node arrays of shape (n, 3)): :func:`advance_nd`."""
    return advance_nd(
        ZERO3,
        pos,
        vel,
        scalars,
        integers,
        prm_vec,
        ctrl,
        law_addresses,
        dt,
        n_steps,
        force,
        eps,
        acc,
        jac,
        jstate,
        fdata,
        findex,
        orbit,
    )


@njit(cache=True)
def advance_nd(
    proto,
    pos,
    vel,
    scalars,
    integers,
    prm_vec,
    ctrl,
    law_addresses,
    dt,
    n_steps,
    force,
    eps,
    acc,
    jac,
    jstate,
    fdata,
    findex,
    orbit,
):
    """Advance the state ``n_steps`` steps of ``dt`` in place (any reel law: ``ctrl`` and
    ``law_addresses`` are its vector and functions, :class:`tetherdyn.physics.reel.ReelControl`;
    ``prm_vec`` the kernel parameters as the flat vector of :mod:`tetherdyn.physics.layout`;
    ``fdata``/``findex`` the force terms, :class:`tetherdyn.physics.force_terms.ForceSet`,
    or None when there are none).

    ``jac``/``jstate`` are the implicit schemes' persistent work arrays (unused here).

    Nodes are deployed or wound after a whole step, with positions and velocities at the
    same time level, and the velocities of the nodes next to the event are corrected for
    the time since the threshold was crossed (``_event``): the scheme stays second order
    in time with the boundary moving.  (Splitting the step at the crossing does the same
    but is unstable at the paper's Courant number: two kick-drift-kick maps of different
    steps near the stability limit do not compose to a stable one.)

    Stops early, setting ``integers[INTEGERS.status]``, on a non-finite state or when the
    tether is reeled fully in or out.  Returns True when no fault occurred.
    """
    prm = unpack(prm_vec, orbit)  # the parameters by name (physics.layout)
    n_nodes = pos.shape[0]
    dx = prm.dx
    half = 0.5 * dt
    law = reel.law_functions(law_addresses)
    kinematic = ctrl[reel.CONTROL.kinematic] != 0.0
    held = ctrl[reel.CONTROL.held] != 0.0
    k_gain = ctrl[reel.CONTROL.dissipation]
    h_lo, h_hi = activation_thresholds(dx)
    NDIM = len(proto)  # the specialization's dimension (shadows the planar constant)
    inv_mass = np.empty(n_nodes)
    mass = np.empty(n_nodes)
    # the non-conservative force terms' share of the node forces (their work is accounted)
    force_work = False
    if findex is not None:
        force_work = force_terms.has_nonconservative(findex)
    f_nc = np.zeros((n_nodes if force_work else 1, NDIM))
    # with several work slots, each slot's share of f_nc (the per-term work)
    slots = 1
    if findex is not None:  # (the power arrays only exist in the variant with terms)
        if force_work:
            slots = force_terms.slot_count(findex)
        pw = np.zeros((3, WORK_SLOTS))
        pa = pw[0]  # per slot: f_nc . v before a half kick, after it, and at the step's start
        pb = pw[1]
        ps = pw[2]
    f_slot = np.zeros((slots, n_nodes, NDIM) if slots > 1 else (1, 1, NDIM))
    scratch = np.empty((n_nodes + 1, 2 * NDIM))
    # multirate (docs/model.md section 4.14): the call's steps are cut into windows of
    # `slow` steps (the last one shorter); the non-conservative terms are evaluated at the
    # windows' ends only and act there as two half kicks, each of the adjacent window's
    # length (f_nc holds that length times their force), so that the state at the call's end
    # (an output time) has closed its last window
    slow = 1
    idle = 0.0  # the scale of a step inside a window: -1 when no term acts there at all
    if findex is not None:
        slow = force_terms.slow_steps(findex)
        if force_work and not force_terms.has_conservative(findex):
            idle = -1.0
    last_b = 0  # the step (counted from the call's start) of the last window end
    kicked = True  # f_nc acts at the current step boundary (a window end)
    scale = float(max(1, min(slow, n_steps)))  # the length of the window it opens

    m = integers[INTEGERS.m]
    length = scalars[SCALARS.length]
    rate = scalars[SCALARS.rate]
    if held:
        rate = 0.0
    env = environment.at(scalars[SCALARS.time], prm)
    _fill_inverse_masses(m, length, prm, inv_mass, mass)
    q_l = accelerations(
        proto,
        pos,
        vel,
        m,
        length,
        prm,
        env,
        force,
        eps,
        inv_mass,
        acc,
        scratch,
        mass,
        fdata,
        findex,
        f_nc,
        f_slot,
        scale,
    )
    l_acc = 0.0
    reel.observe(ctrl, pos, vel)  # the chord's angles, for a law that reads them
    if not kinematic:
        torque, l_acc, _ = reel_acceleration(
            law, ctrl, env, length, rate, q_l, prm, scalars[SCALARS.time]
        )
        scalars[SCALARS.torque] = torque
    else:
        scalars[SCALARS.torque] = holding_torque(env, length, q_l, prm)
    if findex is not None:
        if force_work and kicked:
            _slot_powers(f_nc, f_slot, vel, m, ps)
    frame_p0 = frame_power_nd(proto, env, pos, vel, m, length, rate, prm)
    for i in range(n_steps):
        h_start = length - m * dx
        # kick (half) with the Coriolis term at the current velocity, and drift
        if findex is None:
            _kick_drift(proto, pos, vel, m, env, acc, half, dt, None)
        elif force_work and kicked:
            # work of the non-conservative terms per half kick: f . (v + v')/2, where they act
            # (ps: f_nc . v at the step's start, the last step's end)
            if slots == 1:  # the power at the kicked velocities taken in the same pass
                pb[0] = _kick_drift(proto, pos, vel, m, env, acc, half, dt, f_nc)
            else:
                _kick_drift(proto, pos, vel, m, env, acc, half, dt, None)
                _slot_powers(f_nc, f_slot, vel, m, pb)
            add_term_work(scalars, 0.25 * dt, ps, pb, slots)
        else:
            _kick_drift(proto, pos, vel, m, env, acc, half, dt, None)
        rate0 = rate
        q_l0 = q_l
        torque0 = scalars[SCALARS.torque]
        inflow_pot0 = environment.inflow_potential(env)
        t_start = scalars[SCALARS.time]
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
            inv_mass[m] = 1.0 / node_mass(m, m, length - m * dx, dx, prm.subsatellite_mass)
            if findex is not None:
                mass[m] = node_mass(m, m, length - m * dx, dx, prm.subsatellite_mass)
        env = environment.at(t_end, prm)
        close = 0  # the length of the window the step's end closes (0: inside a window)
        if findex is not None:
            if i + 1 - last_b == slow or i + 1 == n_steps:
                close = i + 1 - last_b
            kicked = close > 0
            scale = float(close) if kicked else idle
        q_l = _node_forces(
            proto,
            pos,
            vel,
            m,
            length,
            prm,
            env,
            force,
            eps,
            scratch,
            mass,
            fdata,
            findex,
            f_nc,
            f_slot,
            scale,
        )
        # accelerations, and the second half kick with the Coriolis term at the central
        # velocity (the environment's implicit solve), in one pass (at a window end with
        # one work slot, f_nc . v before and after the kick in the same pass)
        fused = False
        if findex is None:
            _accelerations_and_kick(proto, pos, vel, m, env, force, inv_mass, acc, half, None)
        elif force_work and kicked:
            if slots == 1:
                pa[0], pb[0] = _accelerations_and_kick(
                    proto, pos, vel, m, env, force, inv_mass, acc, half, f_nc
                )
                fused = True
            else:
                _slot_powers(f_nc, f_slot, vel, m, pa)
                _accelerations_and_kick(proto, pos, vel, m, env, force, inv_mass, acc, half, None)
        else:
            _accelerations_and_kick(proto, pos, vel, m, env, force, inv_mass, acc, half, None)
        reel.observe(ctrl, pos, vel)
        if kinematic:
            rate = rate_half
            scalars[SCALARS.torque] = holding_torque(env, length, q_l, prm)
        else:
            # implicit half kick of the reel (the law depends on l'): fixed point, contraction ~ dt
            # (the l-dependent inputs of the law once: the law is an opaque call)
            mass_r, grav_r, q_e = reel_terms(env, length, prm)
            r_d = prm.drum_radius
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
            scalars[SCALARS.torque] = torque
            if sat:
                integers[INTEGERS.saturated] += 1
        inflow_pot = environment.inflow_potential(env)
        if findex is not None:
            if force_work and kicked:
                if not fused:
                    _slot_powers(f_nc, f_slot, vel, m, pb)
                add_term_work(scalars, 0.25 * dt, pa, pb, slots)
                for s in range(slots):
                    ps[s] = pb[s]
            if kicked:  # a window end: the next window opens with its own length
                last_b = i + 1
                opening = min(slow, n_steps - last_b)
                if opening > 0 and opening != close:
                    ratio = opening / close
                    _reopen(f_nc, f_slot, acc, inv_mass, m, ratio)
                    for s in range(slots):
                        ps[s] *= ratio
                scale = float(opening)
        if env.kind is not None:  # an eccentric orbit's frame: trapezoidal in dH_hat/dt
            frame_p1 = frame_power_nd(proto, env, pos, vel, m, length, rate, prm)
            scalars[SCALARS.frame_work] += half * (frame_p0 + frame_p1)
            frame_p0 = frame_p1
        end_of_step(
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
            prm.drum_radius,
        )
        # moving boundary: deploy or wind a node, at the step's end
        h = length - m * dx
        kind = 1 if h >= h_hi else (-1 if h < h_lo else 0)
        if kind != 0:
            tau = crossing_time(h_start, h, h_lo, h_hi, dt)
            m, l_acc, q_l = _event(
                proto,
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
                mass,
                fdata,
                findex,
                f_nc,
                f_slot,
                scale,
            )
            if integers[INTEGERS.status] != 0:
                break
            if findex is not None:
                if force_work and kicked:  # the forces on the new mesh
                    _slot_powers(f_nc, f_slot, vel, m, ps)
        finite = np.isfinite(rate)
        for c in range(NDIM):
            finite = finite and np.isfinite(pos[0, c])
        if not finite:
            integers[INTEGERS.status] = STATUS_NONFINITE
            break
    return finish(pos, scalars, integers, m, length, rate)


def advance_locked(pos, vel, scalars, integers, prm_vec, dt, n_steps, force, eps, acc):
    """Advance with the reel locked (stationkeeping: l fixed, l' = 0), no force terms;
    either dimension."""
    held = reel.held_reel()
    ndim = pos.shape[1]
    kernel = advance_3d if ndim == 3 else advance
    return kernel(
        pos,
        vel,
        scalars,
        integers,
        prm_vec,
        held.vector,
        held.addresses,
        dt,
        n_steps,
        force,
        eps,
        acc,
        np.zeros((JAC_ROWS, 1, ndim * ndim)),
        np.zeros(2 + ndim * ndim),
        None,
        None,
        None,
    )
