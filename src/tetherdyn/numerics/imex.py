"""IMEX time stepping: elastic forces implicit (trapezoidal), the rest exact, O(n) per step.

The elastic force is the only stiff term (longitudinal waves at c = 1, and the
large-deflection coupling of the transverse slope into the strain).  Each step applies
the trapezoidal rule (Newmark average acceleration, beta = 1/4, gamma = 1/2) to the
whole system, solved by two simplified-Newton iterations with one Jacobian per step:
the block-tridiagonal tangent stiffness of every segment in the tether frame (both
du/ds and dv/ds: the 2x2 Hessian of W(eps)), the gravity-gradient and Coriolis terms
(linear, local) and the reel coordinate l bordered onto the last block (the paper's
gains make the controlled reel a stiff spring on the reel-out segment).  What the
Jacobian leaves out (the rotation of the tether frame with the subsatellite and the
-dE/dTheta/rho force it carries, both soft) is picked up by the second iteration, whose
residual is exact; this keeps the scheme second order.

Per step: two force evaluations, one block factorization (NDIM x NDIM blocks, rebuilt
every ``REFACTOR_EVERY`` steps), two substitutions.  The gravity-gradient and Coriolis
terms come from :mod:`tetherdyn.physics.environment` (its acceleration, and its Jacobian in
the local blocks ``M (I - dt^2/4 J_r - dt/2 J_v)``), evaluated at the step's midpoint time.  The trapezoidal rule is A-stable: the step
is limited by accuracy (transverse waves, libration), not by the acoustic limit.

Speed (docs/performance.md): the force passes are fused with what the step does with the
forces and run over flat views of the node arrays, so that they vectorize; the
substitutions, latency-bound recurrences, use explicit fused multiply-adds and advance two
nodes per link (3-D: three, on four-lane vectors, :func:`_solve3`).  The fused passes (:func:`_fused_forces`, the tangents of
:func:`_tangents`) are variants of the reference :func:`tetherdyn.physics.tether.elastic_forces_into`
and :func:`tetherdyn.physics.strain.segment_tangent`; ``tests/test_kernels.py`` checks that
they agree to round-off.  The block-tridiagonal elimination and substitutions
(:func:`block_factorize`, :func:`block_solve`) work for any block size (the length of the
``proto`` tuple they take; NDIM here).  No ``fastmath``: the results must not depend on how numba compiled.
"""

from __future__ import annotations

import warnings

import numpy as np
from numba import njit, types
from numba.core.errors import NumbaIRAssumptionWarning
from numba.extending import overload

from ..physics import environment, force_terms, reel
from ..physics.force_terms import WORK_SLOTS
from ..physics.layout import unpack
from ..physics.strain import (
    LARGE_DEFLECTION,
    half_square_sum,
    reel_force,
    reel_force_gradient,
    segment_tangent,
    segment_tangent_numerators,
    strain,
    tension,
    tension_slope,
)
from ..physics.tether import (
    axis_frame_as,
    elastic_forces_nd,
    frame_of,
    frame_power_nd,
    node_mass,
    node_masses,
    project,
)
from ..physics.vector import (
    ZERO2,
    ZERO3,
    _matmul3,
    flat,
    fma,
    load,
    matmul_fma,
    matvec,
    matvec_acc,
    matvec_plain,
    row_as,
    store,
    tuple_setitem,
    v4_add,
    v4_fill,
    v4_lane,
    v4_load,
    v4_load3,
    v4_matmul_cm,
    v4_matvec,
    v4_matvec_acc,
    v4_mul,
    v4_of,
    v4_store3,
    v4_store_cm,
    v4_sub,
    zero_mat,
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
    node_event_nd,
    reel_terms,
)
from .mesh import (
    INTEGERS,
    SCALARS,
    STATUS_NONFINITE,
    STATUS_REELED_IN,
    STATUS_REELED_OUT,
    add_term_work,
)

# numba's SSA pass warns that the frame variables of the inlined 3-D helpers are "not in
# scope" (NumbaIRAssumptionWarning) on the first compile of the 3-D kernels; the inlining is
# intended and the kernels are tested (tests/test_3d.py), so the notice is not shown to users
warnings.filterwarnings(
    "ignore", message=r"(?s).*is not in scope", category=NumbaIRAssumptionWarning
)

__all__ = ["advance_imex", "advance_imex_3d", "block_factorize", "block_solve", "fma"]

ORDER_TIME = 2
ORDER_SPACE = 2
NEWTON_ITERATIONS = 2
#: The Jacobian is rebuilt every REFACTOR_EVERY steps, when a node is deployed or wound,
#: and at the start of each call; in between the simplified-Newton iterations reuse it.
REFACTOR_EVERY = 4
# No fastmath: with contraction or reassociation the machine code (and the last bits of
# the results) depended on the order in which numba compiled and cached the kernels.


@njit(cache=True, inline="always")
def _to_cartesian(frame, k):
    """K = Q k Q^T with Q = [e_x e_y ...] (columns the frame's basis vectors, ``frame`` as
    in :func:`tetherdyn.physics.tether.frame_of`), for the flat tether-frame tangent k."""
    NDIM = 2 if len(frame) == 4 else 3
    a = k  # Q k (every entry is overwritten)
    for c in range(NDIM):
        for b in range(NDIM):
            t = frame[c] * k[b]
            for i in range(1, NDIM):
                t += frame[i * NDIM + c] * k[i * NDIM + b]
            a = tuple_setitem(a, c * NDIM + b, t)
    out = k  # (Q k) Q^T
    for c in range(NDIM):
        for d in range(NDIM):
            t = a[c * NDIM] * frame[d]
            for b in range(1, NDIM):
                t += a[c * NDIM + b] * frame[b * NDIM + d]
            out = tuple_setitem(out, c * NDIM + d, t)
    return out


def _cartesian_tangent3(frame, eps, t, inv_delta, model, compression):  # pragma: no cover
    """The Cartesian tangent ``Q k Q^T`` of :func:`_to_cartesian` for a 3-D segment (``frame``
    a flat 3 x 3 tuple) of reference length ``1 / inv_delta``, in closed form: with
    ``k = dN/deps s sl^T + N diag(0, 1, 1)`` (:func:`tetherdyn.physics.strain.segment_tangent_numerators`),
    ``K = (dN/deps g gl^T + N (e_y e_y^T + e_z e_z^T)) / delta``, ``g = Q s``, ``gl = Q sl``.
    Equal to the rotated numerators to round-off, in a third of the operations."""
    raise NotImplementedError("compiled only (numba)")


def _cartesian_tangent3_impl(frame, eps, t, inv_delta, model, compression):
    n = tension(eps, compression) * inv_delta
    w2 = tension_slope(eps, compression) * inv_delta
    t1 = t[0]
    t2 = t[len(t) - 1]
    l1 = 0.0  # the linear strain does not see the transverse coordinates
    l2 = 0.0
    if model == LARGE_DEFLECTION:
        l1 = t1
        l2 = t2
    ex0, ex1, ex2, ey0, ey1, ey2, ez0, ez1, ez2 = frame
    g0 = ex0 + t1 * ey0 + t2 * ez0
    g1 = ex1 + t1 * ey1 + t2 * ez1
    g2 = ex2 + t1 * ey2 + t2 * ez2
    h0 = w2 * (ex0 + l1 * ey0 + l2 * ez0)
    h1 = w2 * (ex1 + l1 * ey1 + l2 * ez1)
    h2 = w2 * (ex2 + l1 * ey2 + l2 * ez2)
    return (
        g0 * h0 + n * (ey0 * ey0 + ez0 * ez0),
        g0 * h1 + n * (ey0 * ey1 + ez0 * ez1),
        g0 * h2 + n * (ey0 * ey2 + ez0 * ez2),
        g1 * h0 + n * (ey1 * ey0 + ez1 * ez0),
        g1 * h1 + n * (ey1 * ey1 + ez1 * ez1),
        g1 * h2 + n * (ey1 * ey2 + ez1 * ez2),
        g2 * h0 + n * (ey2 * ey0 + ez2 * ez0),
        g2 * h1 + n * (ey2 * ey1 + ez2 * ez1),
        g2 * h2 + n * (ey2 * ey2 + ez2 * ez2),
    )


def _cartesian_tangent3_unused(frame, eps, t, inv_delta, model, compression):
    return frame  # the planar specialization never takes the 3-D branch


@overload(_cartesian_tangent3, inline="always")
def _cartesian_tangent3_overload(frame, eps, t, inv_delta, model, compression):
    count = frame.count if isinstance(frame, types.UniTuple) else len(frame.types)
    return _cartesian_tangent3_impl if count == 9 else _cartesian_tangent3_unused


@njit(cache=True, inline="always")
def _local_block(env, r, v, j, q4, half_dt):
    """``I - q4 J_r - (dt/2) J_v`` of node j (row-major): the mass-relative local part of the
    trapezoidal step's matrix, from the environment's Jacobian (mass, gravity gradient,
    Coriolis)."""
    NDIM = len(r)
    jr, jv = environment.jacobian(env, r, v, j)
    loc = jr  # every entry is overwritten
    for c in range(NDIM):
        for d in range(NDIM):
            eye = 1.0 if c == d else 0.0
            loc = tuple_setitem(
                loc, c * NDIM + d, (eye - q4 * jr[c * NDIM + d]) - half_dt * jv[c * NDIM + d]
            )
    return loc


MODE_TRIAL = 0
MODE_COMMIT = 1


@njit(cache=True, inline="always")
def _fused_forces(
    proto,
    mode,
    pos,
    vel,
    dr,
    m,
    h,
    dx,
    model,
    compression,
    force,
    eps_out,
    masses,
    rhs0,
    rhs,
    c0,
    env,
    half_dt,
    sc,
):
    """Elastic forces at ``pos + dr`` (the arithmetic of
    :func:`tetherdyn.physics.tether.elastic_forces_into` without the strain energy),
    fused with what the step does with them.

    ``MODE_TRIAL``: the Newton iterate ``pos + dr``; writes the corrected right-hand side
    ``rhs`` from ``rhs0`` and the forces at ``pos`` (``force``, unchanged), with ``c0 = q4``
    and the local blocks of the environment (``env``, ``half_dt``).  ``MODE_COMMIT``: the
    step's update: ``pos += dr``, ``vel = c0 dr - vel`` (trapezoidal velocities, c0 = 2/dt),
    ``force`` and ``eps_out`` at the new state.  Returns the reel force -dE/dl.

    The node arrays are read through flat views and the per-node quantities kept in the
    rows of ``sc`` (3 NDIM - 1, >= m + 2: q, v..., N, N t..., moment terms...), so that the
    passes are plain loops over contiguous memory that the compiler vectorizes; the moment
    sums dE/dTheta are split into four partial sums (so the forces agree with
    elastic_forces_into to rounding).
    """
    NDIM = len(proto)
    ZERO = proto
    ZERO_T = proto[1:]
    commit = mode == MODE_COMMIT
    q4 = c0
    p = flat(pos)
    w = flat(vel)
    d = flat(dr)
    f = flat(force)
    q = sc[0]  # projections on the tether frame: q = pos . e_x, v = pos . e_y
    n_seg = sc[NDIM]  # segment tension N (rows NDIM + k: N t_k)
    r_0 = ZERO
    if commit:
        for c in range(NDIM):
            p[c] += d[c]
            r_0 = tuple_setitem(r_0, c, p[c])
    else:
        for c in range(NDIM):
            r_0 = tuple_setitem(r_0, c, p[c] + d[c])
    frame, rho = frame_of(r_0)
    if commit:
        for i in range(NDIM * (m + 1)):
            w[i] = c0 * d[i] - w[i]
        for j in range(1, m + 1):
            r_j = ZERO
            for c in range(NDIM):
                p[NDIM * j + c] += d[NDIM * j + c]
                r_j = tuple_setitem(r_j, c, p[NDIM * j + c])
            for k in range(NDIM):
                t = r_j[0] * frame[k * NDIM]
                for c in range(1, NDIM):
                    t += r_j[c] * frame[k * NDIM + c]
                sc[k, j] = t
    else:
        for j in range(1, m + 1):
            r_j = ZERO
            for c in range(NDIM):
                r_j = tuple_setitem(r_j, c, p[NDIM * j + c] + d[NDIM * j + c])
            for k in range(NDIM):
                t = r_j[0] * frame[k * NDIM]
                for c in range(1, NDIM):
                    t += r_j[c] * frame[k * NDIM + c]
                sc[k, j] = t
    q[0] = rho
    for k in range(1, NDIM):
        sc[k, 0] = 0.0
    inv = 1.0 / dx
    for j in range(m):  # interior segments, reference length dx
        a_s = (q[j] - q[j + 1]) * inv - 1.0
        t_s = ZERO_T
        for k in range(1, NDIM):
            t_s = tuple_setitem(t_s, k - 1, (sc[k, j] - sc[k, j + 1]) * inv)
        e = strain(a_s, half_square_sum(t_s), model)
        n_j = tension(e, compression)
        n_seg[j] = n_j
        for k in range(1, NDIM):
            sc[NDIM + k, j] = n_j * t_s[k - 1]
        if commit:
            eps_out[j] = e
    # the reel-out segment, reference length h
    a_s = q[m] / h - 1.0
    t_o = ZERO_T
    for k in range(1, NDIM):
        t_o = tuple_setitem(t_o, k - 1, sc[k, m] / h)
    half_o = half_square_sum(t_o)
    eps_o = strain(a_s, half_o, model)
    n_o = tension(eps_o, compression)
    n_seg[m] = n_o
    for k in range(1, NDIM):
        sc[NDIM + k, m] = n_o * t_o[k - 1]
    if commit:
        eps_out[m] = eps_o
    # node forces: dE/dq_j = N_j - N_{j-1}, dE/dv_j = N_j t_j - N_{j-1} t_{j-1}
    r = flat(rhs)
    r0 = flat(rhs0)
    for j in range(1, m + 1):
        g = n_seg[j] - n_seg[j - 1]
        pt = ZERO_T
        for k in range(1, NDIM):
            pt = tuple_setitem(pt, k - 1, sc[NDIM + k, j] - sc[NDIM + k, j - 1])
        fj = ZERO
        for c in range(NDIM):
            t = g * frame[c]
            for k in range(1, NDIM):
                t += pt[k - 1] * frame[k * NDIM + c]
            fj = tuple_setitem(fj, c, -t)
        if NDIM == 2:  # (3-D: the moment terms are summed in :func:`_moment_sums`)
            for k in range(1, NDIM):
                sc[2 * NDIM + k - 1, j] = g * sc[k, j] - pt[k - 1] * q[j]
        if commit:
            for c in range(NDIM):
                f[NDIM * j + c] = fj[c]
        else:
            # Newton correction with the exact residual at the trial state.  Since
            # A dr = rhs0 held for the last solve, q4 (K dr - fh dl) = rhs0 - M_loc dr
            # (M_loc: mass, gravity-gradient and Coriolis terms), so the new
            # right-hand side needs only local terms.
            _trial_rhs(env, p, w, j, q4, half_dt, masses[j], d, fj, f, r0, r)
    # dE/dTheta at fixed node positions: four interleaved partial sums (independent
    # add chains; a single running sum is the longest chain of the pass)
    if NDIM == 2:
        torque = ZERO_T
        for k in range(1, NDIM):
            tq = sc[2 * NDIM + k - 1]
            t0 = t1 = t2 = t3 = 0.0
            j = 1
            while j + 3 <= m:
                t0 += tq[j]
                t1 += tq[j + 1]
                t2 += tq[j + 2]
                t3 += tq[j + 3]
                j += 4
            while j <= m:
                t0 += tq[j]
                j += 1
            torque = tuple_setitem(torque, k - 1, (t0 + t1) + (t2 + t3))
    else:
        torque = _moment_sums(sc, m, ZERO_T)
    # Theta depends on the subsatellite position: dTheta/dpos_0 = e_y / rho.
    g0 = n_seg[0]
    f0 = ZERO
    for c in range(NDIM):
        t = -g0 * frame[c]
        for k in range(1, NDIM):
            t -= torque[k - 1] / rho * frame[k * NDIM + c]
        f0 = tuple_setitem(f0, c, t)
    if commit:
        for c in range(NDIM):
            f[c] = f0[c]
    else:
        _trial_rhs(env, p, w, 0, q4, half_dt, masses[0], d, f0, f, r0, r)
    return reel_force(eps_o, half_o, model, compression)


@njit(cache=True, inline="always")
def _moment_sums(sc, m, proto_t):
    """dE/dTheta (and dE/dphi) at fixed node positions from the rows of ``sc`` that
    :func:`_fused_forces` fills (q, the transverse coordinates, N and N t): the moment terms
    ``(N_j - N_j-1) v_j - (N_j t_j - N_j-1 t_j-1) q_j`` of nodes 1..m, summed in four
    interleaved partial sums (independent add chains: lane i of a four-lane vector sums the
    nodes j = 1 + i mod 4, the remainder goes to lane 0), computed here rather than stored
    by the node pass, so that the node pass writes only its node arrays.  The same roundings
    as four scalar sums, four nodes per vector instruction."""
    NT = len(proto_t)
    nd = NT + 1
    q = sc[0]
    n_seg = sc[nd]
    torque = proto_t
    for k in range(1, nd):
        v = sc[k]
        nt = sc[nd + k]
        acc = v4_fill(0.0)
        j = 1
        while j + 3 <= m:
            dn = v4_sub(v4_load(n_seg, j), v4_load(n_seg, j - 1))
            dnt = v4_sub(v4_load(nt, j), v4_load(nt, j - 1))
            acc = v4_add(acc, v4_sub(v4_mul(dn, v4_load(v, j)), v4_mul(dnt, v4_load(q, j))))
            j += 4
        t0 = v4_lane(acc, 0)
        while j <= m:
            t0 += (n_seg[j] - n_seg[j - 1]) * v[j] - (nt[j] - nt[j - 1]) * q[j]
            j += 1
        t1 = v4_lane(acc, 1)
        t2 = v4_lane(acc, 2)
        t3 = v4_lane(acc, 3)
        torque = tuple_setitem(torque, k - 1, (t0 + t1) + (t2 + t3))
    return torque


def _local_times3(env, loc, x):  # pragma: no cover - compiled only (the overload below)
    """``loc x`` for a 3 x 3 local block (:func:`_local_block`) as ``loc[c,0] x_0 + loc[c,1]
    x_1 + loc[c,2] x_2``; outside the general frame the block's Z row and column are exact
    zeros but for Z Z, and the products with them are left out (the same numbers, up to the
    sign of a zero)."""
    raise NotImplementedError("compiled only (numba)")


def _local_times3_decoupled(env, loc, x):
    return (loc[0] * x[0] + loc[1] * x[1], loc[3] * x[0] + loc[4] * x[1], loc[8] * x[2])


def _local_times3_full(env, loc, x):
    return (
        loc[0] * x[0] + loc[1] * x[1] + loc[2] * x[2],
        loc[3] * x[0] + loc[4] * x[1] + loc[5] * x[2],
        loc[6] * x[0] + loc[7] * x[1] + loc[8] * x[2],
    )


def _local_times3_unused(env, loc, x):
    return x  # the planar specialization never takes the 3-D branch


@overload(_local_times3, inline="always")
def _local_times3_overload(env, loc, x):
    count = x.count if isinstance(x, types.UniTuple) else len(x.types)
    if count != 3:
        return _local_times3_unused
    kind = env.types[env.fields.index("kind")] if hasattr(env, "fields") else None
    return _local_times3_full if isinstance(kind, types.Float) else _local_times3_decoupled


@njit(cache=True, inline="always")
def _trial_rhs(env, p, w, j, q4, half_dt, mj, d, fj, f, r0, r):
    """Node j's corrected right-hand side ``2 rhs0 - M_loc dr + q4 (F(pos + dr) - F(pos))``
    (all arrays flat views; ``p``, ``w`` the positions and velocities at the step's start)."""
    NDIM = len(fj)
    ZERO = fj
    loc = _local_block(env, load(p, NDIM * j, ZERO), load(w, NDIM * j, ZERO), j, q4, half_dt)
    dj = load(d, NDIM * j, ZERO)
    f_old = load(f, NDIM * j, ZERO)
    r0j = load(r0, NDIM * j, ZERO)
    if NDIM == 3:
        # (chosen by type in an overload: a branch on environment.general(env) here, in
        # this function inlined twice into the pass, gave node 0 wrong numbers)
        lt = _local_times3(env, loc, dj)
        for c in range(NDIM):
            r[NDIM * j + c] = 2.0 * r0j[c] - mj * lt[c] + q4 * (fj[c] - f_old[c])
    else:
        for c in range(NDIM):
            t = loc[c * NDIM] * dj[0]
            for e in range(1, NDIM):
                t += loc[c * NDIM + e] * dj[e]
            ml = mj * t
            r[NDIM * j + c] = 2.0 * r0j[c] - ml + q4 * (fj[c] - f_old[c])


@njit(cache=True)
def _reel_derivatives(law, ctrl, env, length, rate, q_l, prm, f0, terms, time):
    """Partial derivatives of l'' in l, l' and the reel force (forward differences).

    ``f0``: l'' at (l, l', reel force); ``terms``: ``boundary.reel_terms`` at l (both from
    the evaluation that ended the previous step, so only the shifted points are evaluated).
    """
    rd = prm.drum_radius
    mass, grav, q_e = terms
    dl = 1e-7
    dr = 1e-9 + 1e-7 * abs(rate)
    dq = 1e-10 + 1e-7 * abs(q_l)
    mass_l, grav_l, q_e_l = reel_terms(env, length + dl, prm)
    _, fl, _ = law_command(law, ctrl, length + dl, rate, q_l, mass_l, grav_l, q_e_l, rd, time)
    _, fr, _ = law_command(law, ctrl, length, rate + dr, q_l, mass, grav, q_e, rd, time)
    _, fq, _ = law_command(law, ctrl, length, rate, q_l + dq, mass, grav, q_e, rd, time)
    return (fl - f0) / dl, (fr - f0) / dr, (fq - f0) / dq


@njit(cache=True)
def _tangents(proto, pos, vel, m, h, dx, eps, model, compression, masses, env, q4, half_dt, kc, lb):
    """The per-node inputs of :func:`block_factorize`: the Cartesian tangent ``kc[j]``
    (row-major NDIM x NDIM) of every segment j = 0..m and the local blocks
    ``lb[j] = m_j (I - q4 J_r - dt/2 J_v)`` (:func:`_local_block`); returns the tether frame.

    The interior segments in one pass (independent per segment, so it vectorizes): the
    numerators of :func:`tetherdyn.physics.strain.segment_tangent` times ``1/dx`` (a variant
    of dividing by dx, equal to round-off); the reel-out segment with segment_tangent itself.
    """
    NDIM = len(proto)
    ZERO = proto
    ZERO_T = proto[1:]
    frame, _ = axis_frame_as(pos, proto)
    p = flat(pos)  # flat views: contiguous loads and stores, so the pass vectorizes
    w = flat(vel)
    k = flat(kc)
    lbf = flat(lb)
    inv_dx = 1.0 / dx
    nn = NDIM * NDIM
    v_j = ZERO_T  # transverse coordinates of node j (node 0: on the axis)
    for j in range(m):  # interior segments, reference length dx
        v_n = ZERO_T
        t = ZERO_T
        for kk in range(1, NDIM):
            vk = p[NDIM * (j + 1)] * frame[kk * NDIM]
            for c in range(1, NDIM):
                vk += p[NDIM * (j + 1) + c] * frame[kk * NDIM + c]
            v_n = tuple_setitem(v_n, kk - 1, vk)
            t = tuple_setitem(t, kk - 1, (v_j[kk - 1] - vk) * inv_dx)
        if NDIM == 3:
            kj = _cartesian_tangent3(frame, eps[j], t, inv_dx, model, compression)
        else:
            num = segment_tangent_numerators(eps[j], t, model, compression)
            kl = num
            for i in range(nn):
                kl = tuple_setitem(kl, i, num[i] * inv_dx)
            kj = _to_cartesian(frame, kl)
        loc = _local_block(env, load(p, NDIM * j, ZERO), load(w, NDIM * j, ZERO), j, q4, half_dt)
        mj = masses[j]
        for i in range(nn):
            k[nn * j + i] = kj[i]
            lbf[nn * j + i] = mj * loc[i]
        v_j = v_n
    t = ZERO_T
    for kk in range(1, NDIM):
        t = tuple_setitem(t, kk - 1, v_j[kk - 1] / h)
    if NDIM == 3:
        km = _cartesian_tangent3(frame, eps[m], t, 1.0 / h, model, compression)
    else:
        km = _to_cartesian(frame, segment_tangent(eps[m], t, h, model, compression))
    loc = _local_block(env, row_as(pos, m, proto), row_as(vel, m, proto), m, q4, half_dt)
    for i in range(nn):
        kc[m, i] = km[i]
        lb[m, i] = masses[m] * loc[i]
    return frame


def _inverse3(d):  # pragma: no cover - compiled only (the overload below)
    """``(adj, rdet, inv)`` of a 3 x 3 block (flat tuple of 9): its adjugate, the reciprocal
    of its determinant and ``inv = adj * rdet``."""
    raise NotImplementedError("compiled only (numba)")


def _inverse3_impl(d):
    # The nine cofactors (each a fused 2 x 2 determinant), the determinant by the first
    # row's expansion and a single division: on the elimination's chain d -> 1/det is
    # two products deep before the division.  Without Z coupling (d02 = d12 = d20 = d21 = 0:
    # a planar state) the XZ, YZ, ZX, ZY entries are exact zeros.
    d0, d1, d2, d3, d4, d5, d6, d7, d8 = d
    adj = (
        fma(d4, d8, -(d5 * d7)),
        fma(d2, d7, -(d1 * d8)),
        fma(d1, d5, -(d2 * d4)),
        fma(d5, d6, -(d3 * d8)),
        fma(d0, d8, -(d2 * d6)),
        fma(d2, d3, -(d0 * d5)),
        fma(d3, d7, -(d4 * d6)),
        fma(d1, d6, -(d0 * d7)),
        fma(d0, d4, -(d1 * d3)),
    )
    rdet = 1.0 / fma(d0, adj[0], fma(d1, adj[3], d2 * adj[6]))
    inv = (
        adj[0] * rdet,
        adj[1] * rdet,
        adj[2] * rdet,
        adj[3] * rdet,
        adj[4] * rdet,
        adj[5] * rdet,
        adj[6] * rdet,
        adj[7] * rdet,
        adj[8] * rdet,
    )
    return adj, rdet, inv


def _inverse3_unused(d):  # other block sizes never take the 3 x 3 branch
    return d, 1.0, d


@overload(_inverse3, inline="always")
def _inverse3_overload(d):
    count = d.count if isinstance(d, types.UniTuple) else len(d.types)
    return _inverse3_impl if count == 9 else _inverse3_unused


@njit(cache=True, inline="always")
def _block_inverse(d, proto_mat, n, work):
    """``(adj, rdet, inv)`` of the n x n block ``d`` (flat tuple): for n = 2 the adjugate, the
    reciprocal determinant (``fma(d00, d11, -d01 d10)``) and the inverse ``adj * rdet``; for
    n = 3 the same from the nine cofactors (:func:`_inverse3`); for other n Gauss-Jordan elimination with
    partial pivoting in ``work`` (n, 2n), returning ``(inv, 1.0, inv)``."""
    if n == 3:
        return _inverse3(d)
    if n == 2:
        rdet = 1.0 / fma(d[0], d[3], -(d[1] * d[2]))
        inv = proto_mat
        inv = tuple_setitem(inv, 0, d[3] * rdet)
        inv = tuple_setitem(inv, 1, -d[1] * rdet)
        inv = tuple_setitem(inv, 2, -d[2] * rdet)
        inv = tuple_setitem(inv, 3, d[0] * rdet)
        adj = proto_mat
        adj = tuple_setitem(adj, 0, d[3])
        adj = tuple_setitem(adj, 1, -d[1])
        adj = tuple_setitem(adj, 2, -d[2])
        adj = tuple_setitem(adj, 3, d[0])
        return adj, rdet, inv
    for a in range(n):
        for b in range(n):
            work[a, b] = d[a * n + b]
            work[a, n + b] = 1.0 if a == b else 0.0
    for col in range(n):
        piv = col
        for a in range(col + 1, n):
            if abs(work[a, col]) > abs(work[piv, col]):
                piv = a
        if piv != col:
            for b in range(2 * n):
                tmp = work[col, b]
                work[col, b] = work[piv, b]
                work[piv, b] = tmp
        pinv = 1.0 / work[col, col]
        for b in range(2 * n):
            work[col, b] *= pinv
        for a in range(n):
            if a != col:
                fac = work[a, col]
                for b in range(2 * n):
                    work[a, b] -= fac * work[col, b]
    inv = proto_mat
    for a in range(n):
        for b in range(n):
            inv = tuple_setitem(inv, a * n + b, work[a, n + b])
    return inv, 1.0, inv


@njit(cache=True, inline="always")
def _adj_times(adj, d, bm, proto_mat, n):
    """``adj(D) B``: for n = 2 in the closed form ``fma(d11, b00, -(d01 b10))``, ... (the
    diagonal term fused); otherwise the fused product of :func:`matmul_fma`."""
    if n == 2:
        a = proto_mat
        a = tuple_setitem(a, 0, fma(d[3], bm[0], -(d[1] * bm[2])))
        a = tuple_setitem(a, 1, fma(d[3], bm[1], -(d[1] * bm[3])))
        a = tuple_setitem(a, 2, fma(d[0], bm[2], -(d[2] * bm[0])))
        a = tuple_setitem(a, 3, fma(d[0], bm[3], -(d[2] * bm[1])))
        return a
    return matmul_fma(adj, bm, proto_mat, n)


@njit(cache=True, inline="always")
def _scaled9(q4, arr, j):
    """``q4 * arr[j]`` of a row of nine (a flat 3 x 3 block) as a tuple."""
    return (
        q4 * arr[j, 0],
        q4 * arr[j, 1],
        q4 * arr[j, 2],
        q4 * arr[j, 3],
        q4 * arr[j, 4],
        q4 * arr[j, 5],
        q4 * arr[j, 6],
        q4 * arr[j, 7],
        q4 * arr[j, 8],
    )


@njit(cache=True, inline="always")
def _store_t9(arr, j, x):
    """Store the row-major 3 x 3 tuple ``x`` column-major into row j of an (n, 9) array."""
    for a in range(3):
        for c in range(3):
            arr[j, 3 * c + a] = x[3 * a + c]


@njit(cache=True)
def _factorize3(m, q4, lb, kc, dinv, fw, bw, gp, hp, plast):
    """:func:`block_factorize` for 3 x 3 blocks, written out, in three passes.

    First the diagonal blocks without their Schur terms, ``lb[j] + (kq[j] + kq[j-1])``
    (``kq = q4 kc = -B``; independent per entry, vectorized), held in ``hp`` until the last
    pass overwrites them.  Then the elimination, the chain through the Schur term
    ``P_j = kq_j adj(D_j) kq_j / det_j``, which carries only ``P``: each block ``D_j`` is
    inverted by its adjugate and one division (:func:`_inverse3`), ``adj(D) kq`` and
    ``kq adj(D) kq`` are formed while the division runs, and the pass stores ``adj(D_j)`` in
    ``dinv``, ``a = adj(D) kq`` in ``bw``, ``1/det_j`` in ``hp[j, 0]`` (read: its row is
    consumed) and ``kq`` in ``gp``: on the chain only what the next node needs.  Last, off
    the chain and on four-lane vectors (:func:`tetherdyn.physics.vector.v4_matmul_cm`), the
    scalings ``dinv = adj / det``, ``bw = a / det`` (the roundings of scalar products),
    ``fw = kq dinv`` and the three-node products the substitutions read:
    ``gp[j] = fw[j+2] fw[j+1] fw[j]`` for j a multiple of 3 and
    ``hp[j] = bw[j] bw[j+1] bw[j+2]`` for j of m's remainder (:func:`_solve3` links nodes
    j, j + 3 from node 0 forward and from node m back).  The stored blocks are column-major
    (:func:`_store_t9`), so that the substitutions read their columns as vectors."""
    nn = 9
    kf = flat(kc)
    lf = flat(lb)
    ef = flat(hp)
    for i in range(nn):
        ef[i] = lf[i] + (q4 * kf[i] + 0.0)
    for i in range(nn * m):  # (indices from the loop counter up: no wraparound test)
        ef[i + nn] = lf[i + nn] + (q4 * kf[i + nn] + q4 * kf[i])
    p_s = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for j in range(m + 1):
        e = row_as(hp, j, p_s)
        d = (
            e[0] - p_s[0],
            e[1] - p_s[1],
            e[2] - p_s[2],
            e[3] - p_s[3],
            e[4] - p_s[4],
            e[5] - p_s[5],
            e[6] - p_s[6],
            e[7] - p_s[7],
            e[8] - p_s[8],
        )
        if j == m:
            for i in range(9):
                plast[i] = p_s[i]
        adj, rdet, inv = _inverse3(d)
        if j < m:
            # with B = -kq: a = adj(D) kq = -adj(D) B, P = B a' / det = kq a / det,
            # bw = -a' / det = a / det (negations are exact)
            kq = _scaled9(q4, kc, j)
            a = _matmul3(adj, kq)
            bma = _matmul3(kq, a)
            p_s = (
                bma[0] * rdet,
                bma[1] * rdet,
                bma[2] * rdet,
                bma[3] * rdet,
                bma[4] * rdet,
                bma[5] * rdet,
                bma[6] * rdet,
                bma[7] * rdet,
                bma[8] * rdet,
            )
            _store_t9(dinv, j, adj)  # scaled by rdet in the last pass
            _store_t9(bw, j, a)
            _store_t9(gp, j, kq)
            hp[j, 0] = rdet
        else:
            _store_t9(dinv, j, inv)
    # off the chain: dinv = adj rdet, bw = a rdet, fw = -B dinv = kq dinv and the
    # three-node products gp, hp; the products on vectors: a block's columns in a vector
    # each, the other factor's entries broadcast from memory (both column-major); the same
    # roundings as _matmul3
    g = flat(gp)
    di = flat(dinv)
    f = flat(fw)
    w = flat(bw)
    h = flat(hp)
    for j in range(m):
        i = 9 * j
        rd = v4_fill(h[i])
        v4_store_cm(
            di,
            i,
            v4_mul(v4_load(di, i), rd),
            v4_mul(v4_load(di, i + 3), rd),
            v4_mul(v4_load(di, i + 6), rd),
        )
        v4_store_cm(
            w,
            i,
            v4_mul(v4_load(w, i), rd),
            v4_mul(v4_load(w, i + 3), rd),
            v4_mul(v4_load(w, i + 6), rd),
        )
        f0, f1, f2 = v4_matmul_cm(v4_load(g, i), v4_load(g, i + 3), v4_load(g, i + 6), di, i)
        v4_store_cm(f, i, f0, f1, f2)
        if j % 3 == 2:  # gp[j-2] = fw[j] fw[j-1] fw[j-2], j - 2 a multiple of 3
            u0, u1, u2 = v4_matmul_cm(f0, f1, f2, f, i - 9)
            q0, q1, q2 = v4_matmul_cm(u0, u1, u2, f, i - 18)
            v4_store_cm(g, i - 18, q0, q1, q2)
        if j >= 2 and (j - 2 - m) % 3 == 0:  # hp[j-2] = bw[j-2] bw[j-1] bw[j], of m's parity
            k = i - 18
            u0, u1, u2 = v4_matmul_cm(v4_load(w, k), v4_load(w, k + 3), v4_load(w, k + 6), w, i - 9)
            q0, q1, q2 = v4_matmul_cm(u0, u1, u2, w, i)
            v4_store_cm(h, k, q0, q1, q2)


@njit(cache=True)
def block_factorize(m, q4, lb, kc, dinv, fw, bw, gp, hp, plast, proto, proto_mat, work):
    """Block LU of the block-tridiagonal ``A``, eliminating from node 0 to m; blocks of
    n = len(proto) (``proto``/``proto_mat``: zero tuples of n and n^2), stored row-major in
    the rows of the (>= m + 1, n^2) arrays.

    ``A[j, j] = lb[j] + q4 (kc[j] + kc[j-1])`` (``kc[-1] = 0``; ``kc[m]`` the reel-out
    segment, on node m's block only), ``A[j, j+1] = A[j+1, j] = B_j = -q4 kc[j]``.  Stores
    the inverse ``dinv[j]`` of the eliminated diagonal block, the negated products
    ``fw[j] = -B_j dinv[j]`` and ``bw[j] = -dinv[j] B_j`` that the substitutions need, their
    products over two nodes ``gp[j] = fw[j+1] fw[j]``, ``hp[j] = bw[j] bw[j+1]`` (n = 3:
    over three nodes, the blocks column-major, :func:`_factorize3`), and in
    ``plast`` the Schur term of node m (for :func:`_refresh_last`); ``work`` (n, 2n) scratch
    of the block inverse for n != 2.

    The elimination is a recurrence through the Schur complement ``P_j = B dinv_j B`` kept
    short: ``B adj(D) B`` is formed while the determinant's reciprocal is computed.  The
    carried blocks are tuples (in registers).
    """
    n = len(proto)
    if n == 3:
        _factorize3(m, q4, lb, kc, dinv, fw, bw, gp, hp, plast)
        return
    nn = n * n
    pm = proto_mat
    p_s = pm  # Schur term of the current node
    c_p = pm  # q4 kc[j - 1]: the segment towards the subsatellite
    g_p = pm  # fw[j - 1] and bw[j - 1]
    h_p = pm
    # row-wise (2-D) indexing: with the row the loop counter, no index arithmetic per entry
    for j in range(m + 1):
        kq = pm
        for i in range(nn):
            kq = tuple_setitem(kq, i, q4 * kc[j, i])
        d = pm
        for i in range(nn):
            d = tuple_setitem(d, i, (lb[j, i] + (kq[i] + c_p[i])) - p_s[i])
        if j == m:
            for i in range(nn):
                plast[i] = p_s[i]
        adj, rdet, inv = _block_inverse(d, pm, n, work)
        for i in range(nn):
            dinv[j, i] = inv[i]
        if j < m:
            bm = pm
            for i in range(nn):
                bm = tuple_setitem(bm, i, -kq[i])
            # a = adj(D) B, then P = B a / det (the next block's Schur term), bw = a / det
            a = _adj_times(adj, d, bm, pm, n)
            bma = matmul_fma(bm, a, pm, n)
            bmi = matmul_fma(bm, inv, pm, n)
            w_j = pm
            f_j = pm
            for i in range(nn):
                p_s = tuple_setitem(p_s, i, bma[i] * rdet)
                w_j = tuple_setitem(w_j, i, -a[i] * rdet)
                f_j = tuple_setitem(f_j, i, -bmi[i])
            for i in range(nn):
                bw[j, i] = w_j[i]
                fw[j, i] = f_j[i]
            if j > 0:  # the two-node products with the previous segment (off the chain)
                gpj = matmul_fma(f_j, g_p, pm, n)
                hpj = matmul_fma(h_p, w_j, pm, n)
                for i in range(nn):
                    gp[j - 1, i] = gpj[i]
                    hp[j - 1, i] = hpj[i]
            g_p = f_j
            h_p = w_j
            c_p = kq


@njit(cache=True)
def _refresh_last(
    proto, pos, m, h, frame, eps, model, compression, lb_m, q4, kc, dinv, plast, work
):
    """Rebuild the last block (node m and the reel-out segment, which change with h every
    step) with the expressions of :func:`_tangents` and :func:`block_factorize`; ``lb_m``
    node m's local block (flat tuple)."""
    NDIM = len(proto)
    ZERO_T = proto[1:]
    ZERO_MAT = lb_m
    nn = NDIM * NDIM
    t = ZERO_T
    for kk in range(1, NDIM):
        t = tuple_setitem(t, kk - 1, project(pos, m, frame, kk) / h)
    if NDIM == 3:
        km = _cartesian_tangent3(frame, eps[m], t, 1.0 / h, model, compression)
    else:
        km = _to_cartesian(frame, segment_tangent(eps[m], t, h, model, compression))
    for i in range(nn):
        kc[m, i] = km[i]
    d = ZERO_MAT
    for i in range(nn):
        c_p = q4 * kc[m - 1, i] if m > 0 else 0.0
        d = tuple_setitem(d, i, (lb_m[i] + (q4 * km[i] + c_p)) - plast[i])
    _, _, inv = _block_inverse(d, ZERO_MAT, NDIM, work)
    if NDIM == 3:  # the 3 x 3 factorization stores its blocks column-major
        for a in range(NDIM):
            for c in range(NDIM):
                dinv[m, NDIM * c + a] = inv[NDIM * a + c]
    else:
        for i in range(nn):
            dinv[m, i] = inv[i]


@njit(cache=True, inline="always")
def _border_step(m, q4, di, ym, fh, border, proto):
    """The reel row of :func:`block_solve`: ``(zm, d_len)`` with ``zm = q4 dinv_m fh`` the
    node-m column and d_len the reel's step (or the imposed one)."""
    n = len(proto)
    nn = n * n
    active, qr, alpha, reel_rhs, f_q = border
    zm = matvec_plain(di, nn * m, fh)
    for a in range(n):
        zm = tuple_setitem(zm, a, q4 * zm[a])
    if active:
        sy = qr[0] * ym[0]
        sz = qr[0] * zm[0]
        for a in range(1, n):
            sy += qr[a] * ym[a]
            sz += qr[a] * zm[a]
        c_y = q4 * f_q * sy
        c_z = q4 * f_q * sz
        d_len = (reel_rhs + c_y) / (alpha - c_z)
    else:
        d_len = reel_rhs
    return zm, d_len


@njit(cache=True)
def _solve3(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border):
    """:func:`block_solve` for 3 x 3 blocks stored column-major (:func:`_factorize3`), each
    block-vector product three vector FMAs on the block's columns
    (:func:`tetherdyn.physics.vector.v4_matvec_acc`, the roundings of the scalar
    products), the carried 3-vector in the lanes 0-2 of one vector register.  The links
    span three nodes (``b_j+3 = gp_j b_j + fw_j+2 (fw_j+1 r_j+1 + r_j+2) + r_j+3``, and
    ``x_k-3 = hp_k-3 x_k + ...`` back), the nodes in between off the chain: a vector link is
    a lane splat and three FMAs deep, and with the products on vectors the third node costs
    less than the chain it shortens (docs/performance.md)."""
    r = flat(rhs)
    y = flat(bp)
    x = flat(dr)
    f = flat(fw)
    w = flat(bw)
    g = flat(gp)
    hh = flat(hp)
    di = flat(dinv)
    b = v4_load3(r, 0)
    j = 0
    while j + 3 <= m:  # three nodes per link: b_j+3 = gp_j b_j + (the rest, off the chain)
        i = 9 * j
        j1 = j + 1
        j2 = j + 2
        r1 = v4_load3(r, 3 * j1)
        r2 = v4_load3(r, 3 * j2)
        r3 = v4_load3(r, 3 * j + 9)
        c1 = v4_matvec_acc(f, i, b, r1)  # nodes j + 1, j + 2 off the chain
        c2 = v4_matvec_acc(f, 9 * j1, c1, r2)
        v4_store3(y, 3 * j, v4_matvec(di, i, b))
        v4_store3(y, 3 * j1, v4_matvec(di, 9 * j1, c1))
        v4_store3(y, 3 * j2, v4_matvec(di, 9 * j2, c2))
        s = v4_matvec_acc(f, 9 * j2, v4_matvec_acc(f, 9 * j1, r1, r2), r3)
        b = v4_matvec_acc(g, i, b, s)  # node j + 3: the chain
        j += 3
    while j + 1 <= m:
        i = 9 * j
        v4_store3(y, 3 * j, v4_matvec(di, i, b))
        b = v4_matvec_acc(f, i, b, v4_load3(r, 3 * j + 3))
        j += 1
    # node m: its block is the last of the array, read without the lane beyond it; the
    # reel border as in :func:`_border_step` (dinv_m fh with separate roundings)
    i = 9 * m
    b0 = v4_lane(b, 0)
    b1 = v4_lane(b, 1)
    b2 = v4_lane(b, 2)
    ym = (
        fma(di[i], b0, fma(di[i + 3], b1, di[i + 6] * b2)),
        fma(di[i + 1], b0, fma(di[i + 4], b1, di[i + 7] * b2)),
        fma(di[i + 2], b0, fma(di[i + 5], b1, di[i + 8] * b2)),
    )
    zm = (
        q4 * (di[i] * fh[0] + di[i + 3] * fh[1] + di[i + 6] * fh[2]),
        q4 * (di[i + 1] * fh[0] + di[i + 4] * fh[1] + di[i + 7] * fh[2]),
        q4 * (di[i + 2] * fh[0] + di[i + 5] * fh[1] + di[i + 8] * fh[2]),
    )
    active, qr, alpha, reel_rhs, f_q = border
    if active:
        sy = qr[0] * ym[0] + qr[1] * ym[1] + qr[2] * ym[2]
        sz = qr[0] * zm[0] + qr[1] * zm[1] + qr[2] * zm[2]
        d_len = (reel_rhs + q4 * f_q * sy) / (alpha - q4 * f_q * sz)
    else:
        d_len = reel_rhs
    for a in range(3):
        y[3 * m + a] = ym[a]
    xv = v4_of(ym[0] + zm[0] * d_len, ym[1] + zm[1] * d_len, ym[2] + zm[2] * d_len)
    v4_store3(x, 3 * m, xv)
    k = m
    while k >= 3:  # x_k-3 = hp_k-3 x_k + (the rest, off the chain)
        j = k - 3
        y1 = v4_load3(y, 3 * k - 3)
        y2 = v4_load3(y, 3 * k - 6)
        x1 = v4_matvec_acc(w, 9 * (k - 1), xv, y1)  # nodes k - 1, k - 2 off the chain
        v4_store3(x, 3 * k - 3, x1)
        v4_store3(x, 3 * k - 6, v4_matvec_acc(w, 9 * (k - 2), x1, y2))
        s = v4_matvec_acc(w, 9 * j, v4_matvec_acc(w, 9 * (k - 2), y1, y2), v4_load3(y, 3 * j))
        xv = v4_matvec_acc(hh, 9 * j, xv, s)  # node k - 3: the chain
        v4_store3(x, 3 * j, xv)
        k = j
    while k >= 1:
        xv = v4_matvec_acc(w, 9 * (k - 1), xv, v4_load3(y, 3 * (k - 1)))
        v4_store3(x, 3 * (k - 1), xv)
        k -= 1
    return d_len


def _solve_3d(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border):  # pragma: no cover
    """:func:`_solve3` for a 3-D border (``fh`` a 3-tuple); other sizes never call it."""
    raise NotImplementedError("compiled only (numba)")


def _solve_3d_unused(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border):
    return 0.0


def _solve_3d_impl(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border):
    return _solve3(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border)


@overload(_solve_3d, inline="always")
def _solve_3d_overload(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border):
    count = fh.count if isinstance(fh, types.UniTuple) else len(fh.types)
    return _solve_3d_impl if count == 3 else _solve_3d_unused


@njit(cache=True)
def block_solve(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border, proto):
    """Solve A dr = rhs with the stored factorization (:func:`block_factorize`, blocks of
    n = len(proto)); the reel bordered at node m.

    ``border = (active, qr, alpha, reel_rhs, f_q)`` (``qr`` an n tuple): when active, the
    reel row ``alpha dl - q4 f_q (qr . dr_m) = reel_rhs`` and the node-m column
    ``-q4 fh dl`` are included and dl is returned; otherwise dl = reel_rhs is imposed
    (kinematic reel).  On return ``bp`` holds dinv * (eliminated rhs).

    Both substitutions are recurrences through one block product per node; they advance
    two nodes per link (``b_j+2 = r_j+2 + fw_j+1 r_j+1 + gp_j b_j``, and the same with
    ``hp`` going back), computing the node in between off the chain, which halves the
    latency-bound chain.  The carried vectors are tuples (in registers).  For n = 3 the
    blocks are stored column-major and the links span three nodes (:func:`_solve3`).
    """
    n = len(proto)
    if n == 3:
        return _solve_3d(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh, border)
    nn = n * n
    r = flat(rhs)
    y = flat(bp)
    x = flat(dr)
    f = flat(fw)
    w = flat(bw)
    g = flat(gp)
    hh = flat(hp)
    di = flat(dinv)
    b = load(r, 0, proto)
    j = 0
    while j + 2 <= m:
        i = nn * j
        j1 = j + 1  # (indices of node j + 1 and j + 2 from their own node numbers)
        j2 = j + 2
        ra = load(r, n * j1, proto)
        rb = load(r, n * j2, proto)
        # node j + 1, off the chain
        c = matvec_acc(f, i, b, ra)
        store(y, n * j, matvec(di, i, b))
        store(y, n * j1, matvec(di, nn * j1, c))
        # node j + 2: the chain
        s = matvec_acc(f, nn * j1, ra, rb)
        b = matvec_acc(g, i, b, s)
        j = j2
    if j + 1 <= m:
        i = nn * j
        store(y, n * j, matvec(di, i, b))
        b = matvec_acc(f, i, b, load(r, n * j + n, proto))
    ym = matvec(di, nn * m, b)
    zm, d_len = _border_step(m, q4, di, ym, fh, border, proto)
    xv = proto
    for a in range(n):
        xv = tuple_setitem(xv, a, ym[a] + zm[a] * d_len)
    store(x, n * m, xv)
    k = m
    while k >= 2:
        j = k - 2
        i = nn * j
        j1 = k - 1  # node k - 1
        ya = load(y, n * j1, proto)
        # node k - 1, off the chain
        store(x, n * j1, matvec_acc(w, nn * j1, xv, ya))
        # node k - 2: the chain
        s = matvec_acc(w, i, ya, load(y, n * j, proto))
        xv = matvec_acc(hh, i, xv, s)
        store(x, n * j, xv)
        k = j
    if k == 1:
        store(x, 0, matvec_acc(w, 0, xv, load(y, 0, proto)))
    return d_len


@njit(cache=True)
def _subtract_force_blocks(lb, fblk, m):
    """The force terms' Jacobian blocks join the local blocks: ``lb[j] -= fblk[j]``
    (ndim x ndim blocks, row-major)."""
    for j in range(m + 1):
        for i in range(lb.shape[1]):
            lb[j, i] -= fblk[j, i]


@njit(cache=True)
def _force_pass(t, fdata, findex, pos, vel, masses, m, q4, half_dt, ext, fjr, fjv, fblk):
    """The step's own force terms (the conservative ones and the implicit non-conservative
    ones, ``force_terms.IN_STEP``) at ``pos``, ``vel`` and time t: force ``ext``, Jacobian
    blocks and their share ``fblk = q4 J_r + dt/2 J_v`` (force units) of the trapezoidal
    step's matrix (ndim x ndim blocks, ndim = ``pos.shape[1]``)."""
    force_terms.selected_forces_and_jacobians(
        t, fdata, findex, pos, vel, masses, m, ext, fjr, fjv, force_terms.IN_STEP
    )
    for j in range(m + 1):
        for i in range(fblk.shape[1]):
            fblk[j, i] = q4 * fjr[j, i] + half_dt * fjv[j, i]


@njit(cache=True)
def _add_force_rhs(proto, r0, ext, fjv, vel, m, dt):
    """The force terms in the predictor's right-hand side: ``dt^2/2 (f - J_v v)``
    (ndim = ``len(proto)``)."""
    for j in range(m + 1):
        vj = row_as(vel, j, proto)
        jv_v = matvec_plain(fjv[j], 0, vj)
        for c in range(len(proto)):
            r0[j, c] += 0.5 * dt * dt * (ext[j, c] - jv_v[c])


@njit(cache=True)
def _add_force_residual(proto, rhs, fblk, dr, m):
    """The force terms' linear part in the Newton correction: ``rhs[j] += fblk[j] dr[j]``
    (:func:`_trial_rhs` subtracts the local blocks without them; ndim = ``len(proto)``)."""
    for j in range(m + 1):
        x = matvec_plain(fblk[j], 0, row_as(dr, j, proto))
        for c in range(len(proto)):
            rhs[j, c] += x[c]


@njit(cache=True)
def _edge_accelerations(proto, pos, vel, force, m, h, dx, ms, env, out, ext, has_forces):
    """Non-Coriolis accelerations of nodes m-1 and m (elastic + environment + the force
    terms ``ext`` when ``has_forces``; ndim = ``len(proto)``), for ``boundary.node_event``
    and ``boundary.correct_event``."""
    for j in range(max(0, m - 1), m + 1):
        mj = node_mass(j, m, h, dx, ms)
        a = proto
        for c in range(len(proto)):
            fc = force[j, c] + ext[j, c] if has_forces else force[j, c]
            a = tuple_setitem(a, c, fc / mj)
        a = environment.add_acceleration(env, row_as(pos, j, proto), row_as(vel, j, proto), j, a)
        for c in range(len(proto)):
            out[j, c] = a[c]


@njit(cache=True)
def _slow_forces(t, fdata, findex, pos, vel, m, h, dx, ms, f_kick, kmass, dummy):
    """The multirate kick's forces: the kicked non-conservative terms
    (``force_terms.KICKED``) at ``pos``, ``vel`` and time t, each work slot's share into
    ``f_kick[s]`` (rows 0..m), with the node masses of the current mesh in ``kmass``."""
    node_masses(m, h, dx, ms, kmass)
    for s in range(f_kick.shape[0]):
        for j in range(m + 1):
            for c in range(f_kick.shape[2]):
                f_kick[s, j, c] = 0.0
    force_terms.slot_forces(t, fdata, findex, pos, vel, kmass, m, f_kick, dummy, force_terms.KICKED)


@njit(cache=True)
def _half_kick(f_kick, kmass, vel, m, tau, scalars, pa, pb):
    """One half of the multirate kick (docs/model.md section 4.14): ``vel[j] += tau
    f_j / m_j`` (f the sum of the slots of ``f_kick``) and its work, per work slot
    ``tau f_s . (v + v')/2`` (the kinetic energy the kick adds, slot by slot), into
    ``scalars`` (``mesh.add_term_work``)."""
    slots = f_kick.shape[0]
    ndim = f_kick.shape[2]
    for s in range(slots):
        pa[s] = 0.0
        pb[s] = 0.0
    for j in range(m + 1):
        g = tau / kmass[j]
        for c in range(ndim):
            v0 = vel[j, c]
            if slots == 1:
                f = f_kick[0, j, c]
                v1 = v0 + g * f
                pa[0] += f * v0
                pb[0] += f * v1
            else:
                f = 0.0
                for s in range(slots):
                    f += f_kick[s, j, c]
                v1 = v0 + g * f
                for s in range(slots):
                    pa[s] += f_kick[s, j, c] * v0
                    pb[s] += f_kick[s, j, c] * v1
            vel[j, c] = v1
    add_term_work(scalars, 0.5 * tau, pa, pb, slots)


@njit(cache=True)
def advance_imex(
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
    """Advance a planar state (node arrays of shape (n, 2)): :func:`advance_imex_nd`."""
    return advance_imex_nd(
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
def advance_imex_3d(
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
    """Advance a 3-D state (node arrays of shape (n, 3)): :func:`advance_imex_nd`."""
    return advance_imex_nd(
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
def advance_imex_nd(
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
    """Advance the state ``n_steps`` IMEX steps of ``dt`` in place (same contract as explicit).

    The force terms (``fdata``/``findex``, :class:`tetherdyn.physics.force_terms.ForceSet`):
    the conservative ones, and the non-conservative ones of ``X_EVERY`` = 0 (a stiff force,
    ``numerics.implicit_forces``), are evaluated once per step at its start and midpoint
    time, with their Jacobian blocks in the local blocks, linearized as the environment is
    (their work trapezoidal in their power at the step ends).  The other non-conservative
    terms (drag, the Lorentz force: slow) act as the multirate kick of docs/model.md
    section 4.14: the call's steps are cut into windows of k = ``X_EVERY`` steps (the last
    one shorter), the terms are evaluated at the windows' ends only, at the step-end state,
    and act there as an impulse, half of each adjacent window's length (``_half_kick``, the
    closing half before the reel law reads the state, the opening half after the step's
    accounting); between two windows the steps are the unperturbed scheme's.  The work is
    the kinetic energy the half kicks add.

    ``jac`` (``mesh.JAC_ROWS`` = 6, n, NDIM^2): segment tangents, block inverses, the two substitution products
    and their two-node products of the last factorization; ``jstate``: [node count it was
    built for, steps since, the last block's Schur term (NDIM^2)]; ``jstate[0] = -1``
    forces a rebuild.  ndim = ``len(proto)``: in 3-D the blocks are the 3 x 3 Cartesian
    tangents (3D.37) with ``+Omega^2 m_j`` on the ZZ diagonal from the environment's
    Jacobian, and the reel border (3D.38) has three components.
    """
    NDIM = len(proto)
    ZERO = proto
    ZERO_T = proto[1:]
    ZERO_MAT = zero_mat(proto)
    prm = unpack(prm_vec, orbit)  # the parameters by name (physics.layout)
    n_nodes = pos.shape[0]
    nn = NDIM * NDIM
    dx = prm.dx
    ms = prm.subsatellite_mass
    model = prm.strain_model
    compression = prm.compression
    law = reel.law_functions(law_addresses)
    kinematic = ctrl[reel.CONTROL.kinematic] != 0.0
    held = ctrl[reel.CONTROL.held] != 0.0
    k_gain = ctrl[reel.CONTROL.dissipation]
    h_lo, h_hi = activation_thresholds(dx)
    q4 = 0.25 * dt * dt
    half_dt = 0.5 * dt
    # the Jacobian factorization persists across calls (and checkpoints), so the
    # solution does not depend on where the run is cut into output intervals
    kc = jac[0]
    dinv = jac[1]
    fw = jac[2]
    bw = jac[3]
    gp = jac[4]
    hp = jac[5]
    plast = jstate[2 : 2 + nn]
    fact_m = int(jstate[0])
    since = int(jstate[1])
    mass_m = -1  # node count the local mass array was filled for
    bp = np.empty((n_nodes, NDIM))
    dr = np.empty((n_nodes, NDIM))
    rhs0 = np.empty((n_nodes, NDIM))
    rhs = np.empty((n_nodes, NDIM))
    masses = np.empty(n_nodes)
    lb = np.empty((n_nodes, nn))  # local blocks masses * (I - q4 J_r - dt/2 J_v)
    scratch = np.empty((n_nodes + 1, 2 * NDIM))
    sc = np.empty((3 * NDIM - 1, n_nodes + 1))
    acc_ev = np.zeros((n_nodes, NDIM))  # accelerations next to a node event
    work = np.empty((NDIM, 2 * NDIM))  # block inverses other than 2 x 2
    # The event-time correction is an explicit kick tau (a_new - a_old) with the stiff
    # elastic accelerations: beyond the acoustic limit (c dt/dx > 1, c = 1 here) it is
    # unstable (the retrieval diverged at dt >= 1.25 s), so there the event stays at the
    # step's end (first order in time at fixed dx, below the step's other errors there).
    event_correction = dt <= dx
    # force terms ([[forces]]; None without force terms: numba compiles the kernel without
    # the findex branches).  The step's own terms (conservative, implicit): their force,
    # Jacobian blocks and share of the local blocks; the kicked ones: their force per work
    # slot at the windows' ends
    has_forces = False  # the step has force terms of its own (ext, fblk)
    implicit_work = False  # ... among them non-conservative ones (their power integrated)
    kick = False  # kicked non-conservative terms
    slots = 1
    slow = 1
    n_f = 1
    if findex is not None:  # (the arrays below only exist in the variant with terms)
        has_forces = force_terms.has_selected(findex, force_terms.IN_STEP)
        implicit_work = force_terms.has_selected(findex, force_terms.IMPLICIT)
        kick = force_terms.has_selected(findex, force_terms.KICKED)
        slots = max(1, force_terms.slot_count(findex))
        slow = force_terms.slow_steps(findex)
        n_f = n_nodes if has_forces else 1
        n_k = n_nodes if (kick or has_forces) else 1
        f_kick = np.zeros((slots if kick else 1, n_k, NDIM))
        kmass = np.zeros(n_k)  # node masses of the current mesh (kicks, implicit power)
        dummy = np.zeros((1, nn))
        pw = np.zeros((4, WORK_SLOTS))
        pa = pw[0]  # per slot: f . v before and after a half kick
        pb = pw[1]
        pw0 = pw[2]  # the implicit terms' power at the step's start and end, per slot
        pw1 = pw[3]
    ext = np.zeros((n_f, NDIM))
    fjr = np.zeros((n_f, nn))
    fjv = np.zeros((n_f, nn))
    fblk = np.zeros((n_f, nn))
    last_b = 0  # the step (counted from the call's start) of the last window end

    m = integers[INTEGERS.m]
    length = scalars[SCALARS.length]
    rate = 0.0 if held else scalars[SCALARS.rate]
    h = length - m * dx
    env1 = environment.at(scalars[SCALARS.time], prm)
    _, _, _, q_l = elastic_forces_nd(proto, pos, m, h, dx, model, compression, force, eps, scratch)
    l_acc = 0.0
    terms = (0.0, 0.0, 0.0)
    reel.observe(ctrl, pos, vel)  # the chord's angles, for a law that reads them
    if not kinematic:
        terms = reel_terms(env1, length, prm)
        torque, l_acc, sat = law_command(
            law, ctrl, length, rate, q_l, *terms, prm.drum_radius, scalars[SCALARS.time]
        )
        scalars[SCALARS.torque] = torque
    else:
        scalars[SCALARS.torque] = holding_torque(env1, length, q_l, prm)

    if findex is not None:
        if kick:  # the call starts on a closed window: the first one opens
            t0 = scalars[SCALARS.time]
            _slow_forces(t0, fdata, findex, pos, vel, m, h, dx, ms, f_kick, kmass, dummy)
            tau = 0.5 * dt * min(slow, n_steps)
            _half_kick(f_kick, kmass, vel, m, tau, scalars, pa, pb)
        if implicit_work:
            node_masses(m, h, dx, ms, kmass)
            force_terms.slot_power(
                scalars[SCALARS.time],
                fdata,
                findex,
                pos,
                vel,
                kmass,
                m,
                dummy,
                force_terms.IMPLICIT,
                pw0,
            )
    frame_p0 = frame_power_nd(proto, env1, pos, vel, m, length, rate, prm)
    for i_step in range(n_steps):
        t_start = scalars[SCALARS.time]
        env0 = env1
        env = environment.at(t_start + half_dt, prm)  # the step's midpoint
        env1 = environment.at(t_start + dt, prm)
        h = length - m * dx
        h_start = h
        t_end = t_start + dt
        # the length at the step's end: exact for a kinematic law, predicted to O(dt^3)
        # for the reel dynamics (it only sets node m's mass at the step's end)
        if held:
            d_len = 0.0
        elif kinematic:
            d_len = kinematic_length(law, ctrl, length, rate, prm, t_start, dt) - length
        else:
            d_len = dt * rate + 0.5 * dt * dt * l_acc
        if m != mass_m:
            for j in range(m):
                masses[j] = node_mass(j, m, h, dx, ms)
            mass_m = m
        # node m's lumped mass (dx + h)/2 follows the reel: the trapezoidal rule for
        # a = F/m(t) + g, multiplied by the step-end mass m1, weighs node m's start force
        # by m1/m0 (``mass_ratio``); the matrix and the environment terms take m1
        mass_start = node_mass(m, m, h, dx, ms)
        masses[m] = node_mass(m, m, h + d_len, dx, ms)
        mass_ratio = masses[m] / mass_start
        if findex is not None and has_forces:  # force terms at the step's start, midpoint time
            _force_pass(
                t_start + half_dt,
                fdata,
                findex,
                pos,
                vel,
                masses,
                m,
                q4,
                half_dt,
                ext,
                fjr,
                fjv,
                fblk,
            )
        if m != fact_m or since >= REFACTOR_EVERY:
            frame = _tangents(
                proto, pos, vel, m, h, dx, eps, model, compression, masses, env, q4, half_dt, kc, lb
            )
            if findex is not None and has_forces:
                _subtract_force_blocks(lb, fblk, m)
            block_factorize(m, q4, lb, kc, dinv, fw, bw, gp, hp, plast, ZERO, ZERO_MAT, work)
            fact_m = m
            since = 0
        else:
            frame, _ = axis_frame_as(pos, proto)
            loc = _local_block(env, row_as(pos, m, proto), row_as(vel, m, proto), m, q4, half_dt)
            lb_m = ZERO_MAT
            for i in range(nn):
                lb_m = tuple_setitem(lb_m, i, masses[m] * loc[i])
                if findex is not None and has_forces:
                    lb_m = tuple_setitem(lb_m, i, lb_m[i] - fblk[m, i])
            _refresh_last(
                proto, pos, m, h, frame, eps, model, compression, lb_m, q4, kc, dinv, plast, work
            )
        since += 1
        # reel-out segment: coupling of the reel force and node m
        t_m = ZERO_T
        for kk in range(1, NDIM):
            t_m = tuple_setitem(t_m, kk - 1, project(pos, m, frame, kk) / h)
        dq_f, dq_h, df_f = reel_force_gradient(eps[m], t_m, h, model, compression)
        qr = ZERO  # the frame-coordinate gradients in Cartesian components
        fh = ZERO
        for c in range(NDIM):
            sq = frame[c] * dq_f[0]
            sf = frame[c] * df_f[0]
            for kk in range(1, NDIM):
                sq += frame[kk * NDIM + c] * dq_f[kk]
                sf += frame[kk * NDIM + c] * df_f[kk]
            qr = tuple_setitem(qr, c, sq)
            fh = tuple_setitem(fh, c, sf)
        # right-hand side of the linearized trapezoidal step
        p = flat(pos)  # flat views, so that the pass vectorizes
        w = flat(vel)
        f = flat(force)
        r0 = flat(rhs0)
        for j in range(m + 1):
            mj = masses[j]
            vj = load(w, NDIM * j, ZERO)
            fj = environment.add_predictor_force(
                env, load(p, NDIM * j, ZERO), vj, j, mj, load(f, NDIM * j, ZERO)
            )
            for c in range(NDIM):
                r0[NDIM * j + c] = dt * mj * vj[c] + 0.5 * dt * dt * fj[c]
        if findex is not None and has_forces:
            _add_force_rhs(proto, rhs0, ext, fjv, vel, m, dt)
        # node m: dt^2/4 (m1/m0 + 1) F0 in place of dt^2/2 F0 (elastic and force terms)
        f_weight = 0.25 * dt * dt * (mass_ratio - 1.0)
        for c in range(NDIM):
            fm = force[m, c] + ext[m, c] if has_forces else force[m, c]
            rhs0[m, c] += f_weight * fm
        rate0 = rate
        q_l0 = q_l
        torque0 = scalars[SCALARS.torque]
        f_l = f_r = f_q = alpha = reel_rhs0 = 0.0
        if not (held or kinematic):
            f_l, f_r, f_q = _reel_derivatives(
                law, ctrl, env0, length, rate, q_l, prm, l_acc, terms, t_start
            )
            alpha = 1.0 - q4 * (f_l + f_q * dq_h) - 0.5 * dt * f_r
            reel_rhs0 = dt * rate + 0.5 * dt * dt * l_acc - 0.5 * dt * dt * f_r * rate
            d_len = 0.0
        for it in range(NEWTON_ITERATIONS):
            if it == 0:
                reel_rhs = reel_rhs0
                src = rhs0
            else:
                h1 = length + d_len - m * dx
                q1 = _fused_forces(
                    proto,
                    MODE_TRIAL,
                    pos,
                    vel,
                    dr,
                    m,
                    h1,
                    dx,
                    model,
                    compression,
                    force,
                    eps,
                    masses,
                    rhs0,
                    rhs,
                    q4,
                    env,
                    half_dt,
                    sc,
                )
                if findex is not None and has_forces:
                    _add_force_residual(proto, rhs, fblk, dr, m)
                src = rhs
                if not kinematic:
                    rate1 = 2.0 * d_len / dt - rate
                    mass1, grav1, q_e1 = reel_terms(env1, length + d_len, prm)
                    _, acc1, _ = law_command(
                        law,
                        ctrl,
                        length + d_len,
                        rate1,
                        q1,
                        mass1,
                        grav1,
                        q_e1,
                        prm.drum_radius,
                        t_end,
                    )
                    dq_lin = qr[0] * dr[m, 0]
                    for c in range(1, NDIM):
                        dq_lin += qr[c] * dr[m, c]
                    dq_lin += dq_h * d_len
                    lin = l_acc + f_l * d_len + f_r * (rate1 - rate) + f_q * dq_lin
                    reel_rhs = reel_rhs0 + q4 * (acc1 - lin)
            if kinematic:
                reel_rhs = d_len
            border = (not kinematic, qr, alpha, reel_rhs, f_q)
            d_len = block_solve(m, q4, dinv, fw, bw, gp, hp, src, bp, dr, fh, border, ZERO)
        # --- update: trapezoidal velocities, the moving boundary, the forces
        inv_half = 2.0 / dt
        length += d_len
        if kinematic:
            rate = d_len / dt
        else:
            rate = inv_half * d_len - rate
        h = length - m * dx
        if h_lo <= h < h_hi:  # no node event: the update fused with the force pass
            q_l = _fused_forces(
                proto,
                MODE_COMMIT,
                pos,
                vel,
                dr,
                m,
                h,
                dx,
                model,
                compression,
                force,
                eps,
                masses,
                rhs0,
                rhs,
                inv_half,
                env,
                half_dt,
                sc,
            )
        else:
            for j in range(m + 1):
                for c in range(NDIM):
                    pos[j, c] += dr[j, c]
                    vel[j, c] = inv_half * dr[j, c] - vel[j, c]
            # (a NaN h takes neither branch; the finiteness check stops)
            kind = 1 if h >= h_hi else (-1 if h < h_lo else 0)
            if kind == 1 and m + 1 >= n_nodes:
                integers[INTEGERS.status] = STATUS_REELED_OUT
                break
            if kind == -1 and m <= 1:
                integers[INTEGERS.status] = STATUS_REELED_IN
                break
            tau = 0.0
            old = (ZERO, ZERO)
            if kind != 0:
                if event_correction:  # the event corrected to its crossing time (as explicit)
                    elastic_forces_nd(proto, pos, m, h, dx, model, compression, force, eps, scratch)
                    if findex is not None and has_forces:
                        _force_pass(
                            t_end,
                            fdata,
                            findex,
                            pos,
                            vel,
                            masses,
                            m,
                            q4,
                            half_dt,
                            ext,
                            fjr,
                            fjv,
                            fblk,
                        )
                    _edge_accelerations(
                        proto, pos, vel, force, m, h, dx, ms, env1, acc_ev, ext, has_forces
                    )
                    tau = crossing_time(h_start, h, h_lo, h_hi, dt)
                lacc = 0.0 if kinematic else l_acc
                m, old = node_event_nd(proto, kind, pos, vel, acc_ev, m, h, dx, rate, lacc, env1)
                if kind == 1:
                    integers[INTEGERS.activations] += 1
                else:
                    integers[INTEGERS.deactivations] += 1
            h = length - m * dx
            _, _, _, q_l = elastic_forces_nd(
                proto, pos, m, h, dx, model, compression, force, eps, scratch
            )
            if kind != 0 and event_correction:
                if findex is not None and has_forces:
                    node_masses(m, h, dx, ms, kmass)
                    _force_pass(
                        t_end,
                        fdata,
                        findex,
                        pos,
                        vel,
                        kmass,
                        m,
                        q4,
                        half_dt,
                        ext,
                        fjr,
                        fjv,
                        fblk,
                    )
                _edge_accelerations(
                    proto, pos, vel, force, m, h, dx, ms, env1, acc_ev, ext, has_forces
                )
                correct_event(kind, tau, vel, acc_ev, m, env1, old)
        h = length - m * dx
        # the step's end state (before a kick): the trapezoids of the frame's power and of the
        # implicit terms' power end here
        if env1.kind is not None:  # an eccentric orbit's frame: trapezoidal in dH_hat/dt
            frame_p1 = frame_power_nd(proto, env1, pos, vel, m, length, rate, prm)
            scalars[SCALARS.frame_work] += half_dt * (frame_p0 + frame_p1)
            frame_p0 = frame_p1
        close = 0  # the length of the window the step's end closes (0: inside a window)
        if findex is not None:
            if implicit_work:  # trapezoidal in the implicit terms' power at the step ends
                node_masses(m, h, dx, ms, kmass)
                force_terms.slot_power(
                    t_end, fdata, findex, pos, vel, kmass, m, dummy, force_terms.IMPLICIT, pw1
                )
                add_term_work(scalars, half_dt, pw0, pw1, slots)
                pw0[:] = pw1
            if kick and (i_step + 1 - last_b == slow or i_step + 1 == n_steps):
                close = i_step + 1 - last_b
                _slow_forces(t_end, fdata, findex, pos, vel, m, h, dx, ms, f_kick, kmass, dummy)
                _half_kick(f_kick, kmass, vel, m, 0.5 * dt * close, scalars, pa, pb)
        reel.observe(ctrl, pos, vel)
        if kinematic:
            scalars[SCALARS.torque] = holding_torque(env1, length, q_l, prm)
        else:
            terms = reel_terms(env1, length, prm)
            torque, l_acc, sat = law_command(
                law, ctrl, length, rate, q_l, *terms, prm.drum_radius, t_end
            )
            scalars[SCALARS.torque] = torque
            if sat:
                integers[INTEGERS.saturated] += 1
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
            environment.inflow_potential(env0),
            environment.inflow_potential(env1),
            ctrl,
            prm.drum_radius,
        )
        if findex is not None:
            if close > 0:  # a window end: the next window opens with its own length
                last_b = i_step + 1
                opening = min(slow, n_steps - last_b)
                if opening > 0:
                    _half_kick(f_kick, kmass, vel, m, 0.5 * dt * opening, scalars, pa, pb)
                    # the next step starts from the kicked state
                    if env1.kind is not None:
                        frame_p0 = frame_power_nd(proto, env1, pos, vel, m, length, rate, prm)
                    if implicit_work:
                        force_terms.slot_power(
                            t_end,
                            fdata,
                            findex,
                            pos,
                            vel,
                            kmass,
                            m,
                            dummy,
                            force_terms.IMPLICIT,
                            pw0,
                        )
        finite = np.isfinite(rate)
        for c in range(NDIM):
            finite = finite and np.isfinite(pos[0, c])
        if not finite:
            integers[INTEGERS.status] = STATUS_NONFINITE
            break
    jstate[0] = fact_m
    jstate[1] = since
    return finish(pos, scalars, integers, m, length, rate)
