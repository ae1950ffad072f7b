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

Per step: two force evaluations, one block factorization (2x2 blocks, rebuilt every
``REFACTOR_EVERY`` steps), two substitutions.  The trapezoidal rule is A-stable: the step
is limited by accuracy (transverse waves, libration), not by the acoustic limit.

Speed (docs/performance.md): the force passes are fused with what the step does with the
forces and run over flat views of the node arrays, so that they vectorize; the
substitutions, latency-bound recurrences, use explicit fused multiply-adds and advance two
nodes per link.  No ``fastmath``: the results must not depend on how numba compiled.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from ..physics import reel
from ..physics.strain import (
    LARGE_DEFLECTION,
    reel_force,
    reel_force_gradient,
    segment_tangent,
    strain,
    tension,
    tension_slope,
)
from ..physics.tether import (
    P_COMPRESSION,
    P_DCOSA,
    P_DX,
    P_MD,
    P_MS,
    P_OMEGA,
    P_RD,
    P_STRAIN,
    axis,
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
NEWTON_ITERATIONS = 2
#: The Jacobian is rebuilt every REFACTOR_EVERY steps, when a node is deployed or wound,
#: and at the start of each call; in between the simplified-Newton iterations reuse it.
REFACTOR_EVERY = 4
# No fastmath: with contraction or reassociation the machine code (and the last bits of
# the results) depended on the order in which numba compiled and cached the kernels.


@intrinsic
def _fma_intrinsic(typingctx, a, b, c):
    """a * b + c rounded once (LLVM's llvm.fma: the FMA instruction where there is one)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fnty = ir.FunctionType(f64, [f64, f64, f64])
        fn = builder.module.declare_intrinsic("llvm.fma", [f64], fnty)
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, inline="always")
def fma(a, b, c):
    """Fused a * b + c.  Explicit, so the machine code (and the last bits) do not depend
    on the compiler's choices: the substitutions are latency-bound chains, and a fused
    multiply-add shortens each link by one rounding step."""
    return _fma_intrinsic(float(a), float(b), float(c))


@njit(cache=True, inline="always")
def _to_cartesian(c, s, kqq, kqv, kvq, kvv):
    """K = Q k Q^T with Q = [e_x e_y] = [[c, -s], [s, c]]."""
    a00 = c * kqq - s * kvq
    a01 = c * kqv - s * kvv
    a10 = s * kqq + c * kvq
    a11 = s * kqv + c * kvv
    return a00 * c - a01 * s, a00 * s + a01 * c, a10 * c - a11 * s, a10 * s + a11 * c


MODE_TRIAL = 0
MODE_COMMIT = 1


@njit(cache=True, inline="always")
def _fused_forces(
    mode, pos, vel, dr, m, h, dx, model, compression, force, eps_out, masses, rhs0, rhs, k, sc
):
    """Elastic forces at ``pos + dr`` (the arithmetic of
    :func:`tetherdyn.physics.tether.elastic_forces_into` without the strain energy),
    fused with what the step does with them.

    ``MODE_TRIAL``: the Newton iterate ``pos + dr``; writes the corrected right-hand side
    ``rhs`` from ``rhs0`` and the forces at ``pos`` (``force``, unchanged), with
    ``k = (q4, g3, od)``.  ``MODE_COMMIT``: the step's update: ``pos += dr``,
    ``vel = k[0] dr - vel`` (trapezoidal velocities), ``force`` and ``eps_out`` at the new
    state.  Returns the reel force -dE/dl.

    The node arrays are read through flat views and the per-node quantities kept in the
    rows of ``sc`` (5, >= m + 2), so that the passes are plain loops over contiguous
    memory that the compiler vectorizes; the moment sum dE/dTheta is split into four
    partial sums (so the forces agree with elastic_forces_into to rounding).
    """
    commit = mode == MODE_COMMIT
    c0, c1, c2 = k
    p = pos.reshape(-1)
    w = vel.reshape(-1)
    d = dr.reshape(-1)
    f = force.reshape(-1)
    q = sc[0]  # projections on the tether frame: q = pos . e_x, v = pos . e_y
    v = sc[1]
    n_seg = sc[2]  # segment tension N and N t
    p_seg = sc[3]
    tq = sc[4]  # moment terms of the nodes
    if commit:
        p[0] += d[0]
        p[1] += d[1]
        x = p[0]
        y = p[1]
    else:
        x = p[0] + d[0]
        y = p[1] + d[1]
    rho = math.sqrt(x * x + y * y)
    cth = x / rho
    sth = y / rho
    if commit:
        for i in range(2 * (m + 1)):
            w[i] = c0 * d[i] - w[i]
        for j in range(1, m + 1):
            p[2 * j] += d[2 * j]
            p[2 * j + 1] += d[2 * j + 1]
            x = p[2 * j]
            y = p[2 * j + 1]
            q[j] = x * cth + y * sth
            v[j] = -x * sth + y * cth
    else:
        for j in range(1, m + 1):
            x = p[2 * j] + d[2 * j]
            y = p[2 * j + 1] + d[2 * j + 1]
            q[j] = x * cth + y * sth
            v[j] = -x * sth + y * cth
    q[0] = rho
    v[0] = 0.0
    inv = 1.0 / dx
    for j in range(m):  # interior segments, reference length dx
        a_s = (q[j] - q[j + 1]) * inv - 1.0
        t_s = (v[j] - v[j + 1]) * inv
        e = strain(a_s, t_s, model)
        n_j = tension(e, compression)
        n_seg[j] = n_j
        p_seg[j] = n_j * t_s
        if commit:
            eps_out[j] = e
    # the reel-out segment, reference length h
    a_s = q[m] / h - 1.0
    t_o = v[m] / h
    eps_o = strain(a_s, t_o, model)
    n_o = tension(eps_o, compression)
    n_seg[m] = n_o
    p_seg[m] = n_o * t_o
    if commit:
        eps_out[m] = eps_o
    # node forces: dE/dq_j = N_j - N_{j-1}, dE/dv_j = N_j t_j - N_{j-1} t_{j-1}
    if commit:
        for j in range(1, m + 1):
            g = n_seg[j] - n_seg[j - 1]
            pt = p_seg[j] - p_seg[j - 1]
            f[2 * j] = -(g * cth - pt * sth)
            f[2 * j + 1] = -(g * sth + pt * cth)
            tq[j] = g * v[j] - pt * q[j]
    else:
        # Newton correction with the exact residual at the trial state.  Since
        # A dr = rhs0 held for the last solve, q4 (K dr - fh dl) = rhs0 - M_loc dr
        # (M_loc: mass, gravity-gradient and Coriolis terms), so the new
        # right-hand side needs only local terms.
        r0 = rhs0.reshape(-1)
        r = rhs.reshape(-1)
        for j in range(1, m + 1):
            g = n_seg[j] - n_seg[j - 1]
            pt = p_seg[j] - p_seg[j - 1]
            f0 = -(g * cth - pt * sth)
            f1 = -(g * sth + pt * cth)
            tq[j] = g * v[j] - pt * q[j]
            mj = masses[j]
            ml0 = mj * ((1.0 - c0 * c1) * d[2 * j] - c2 * d[2 * j + 1])
            ml1 = mj * (c2 * d[2 * j] + d[2 * j + 1])
            r[2 * j] = 2.0 * r0[2 * j] - ml0 + c0 * (f0 - f[2 * j])
            r[2 * j + 1] = 2.0 * r0[2 * j + 1] - ml1 + c0 * (f1 - f[2 * j + 1])
    # dE/dTheta at fixed node positions: four interleaved partial sums (independent
    # add chains; a single running sum is the longest chain of the pass)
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
    torque = (t0 + t1) + (t2 + t3)
    # Theta depends on the subsatellite position: dTheta/dpos_0 = e_y / rho.
    g0 = n_seg[0]
    f0 = -g0 * cth + torque / rho * sth
    f1 = -g0 * sth - torque / rho * cth
    if commit:
        f[0] = f0
        f[1] = f1
    else:
        mj = masses[0]
        ml0 = mj * ((1.0 - c0 * c1) * d[0] - c2 * d[1])
        ml1 = mj * (c2 * d[0] + d[1])
        r[0] = 2.0 * r0[0] - ml0 + c0 * (f0 - f[0])
        r[1] = 2.0 * r0[1] - ml1 + c0 * (f1 - f[1])
    return reel_force(eps_o, t_o, model, compression)


@njit(cache=True, inline="always")
def _reel_terms(length, prm):
    """The l-dependent inputs of the reel law, as :func:`boundary.reel_acceleration` forms them."""
    mass = reel.reel_mass(length, prm[P_MD])
    grav = reel.gravity_reel_force(length, prm[P_OMEGA], prm[P_DCOSA], prm[P_RD])
    eps_e = reel.equilibrium_reelout_strain(length, prm[P_OMEGA], prm[P_DCOSA], prm[P_MS])
    return mass, grav, eps_e + 0.5 * eps_e * eps_e


@njit(cache=True)
def _reel_derivatives(law, ctrl, length, rate, q_l, prm, f0, terms, time):
    """Partial derivatives of l'' in l, l' and the reel force (forward differences).

    ``f0``: l'' at (l, l', reel force); ``terms``: :func:`_reel_terms` at l (both from the
    evaluation that ended the previous step, so only the shifted points are evaluated).
    """
    rd = prm[P_RD]
    mass, grav, q_e = terms
    dl = 1e-7
    dr = 1e-9 + 1e-7 * abs(rate)
    dq = 1e-10 + 1e-7 * abs(q_l)
    mass_l, grav_l, q_e_l = _reel_terms(length + dl, prm)
    _, fl, _ = law_command(law, ctrl, length + dl, rate, q_l, mass_l, grav_l, q_e_l, rd, time)
    _, fr, _ = law_command(law, ctrl, length, rate + dr, q_l, mass, grav, q_e, rd, time)
    _, fq, _ = law_command(law, ctrl, length, rate, q_l + dq, mass, grav, q_e, rd, time)
    return (fl - f0) / dl, (fr - f0) / dr, (fq - f0) / dq


@njit(cache=True)
def _factorize(
    pos, m, h, dx, eps, model, compression, masses, q4, g3, od, kc, dinv, fw, bw, gp, hp, plast
):
    """Block LU of A = M (1 - q4 G + Omega dt J) + q4 K, eliminating from node 0 to m.

    Stores the Cartesian tangent ``kc[j]`` of segment j, the inverse ``dinv[j]`` of the
    eliminated diagonal block, and the negated products ``fw[j] = -B_j dinv[j]`` and
    ``bw[j] = -dinv[j] B_j`` (``B_j = -q4 kc[j]``) that the substitutions need, and their
    products over two nodes ``gp[j] = fw[j+1] fw[j]``, ``hp[j] = bw[j] bw[j+1]``.

    Two passes: the segment tangents (independent per segment, over flat views so that
    they vectorize), then the elimination, a recurrence through the Schur complement
    ``P_j = B dinv_j B`` kept short: ``B adj(D) B`` is formed while the determinant's
    reciprocal is computed.
    """
    cth, sth, _ = axis(pos)
    p = pos.reshape(-1)
    k = kc.reshape(-1)
    inv_dx = 1.0 / dx
    large = model == LARGE_DEFLECTION
    v_j = 0.0
    for j in range(m):  # interior segments, reference length dx (the tangent of strain.py)
        v_n = -p[2 * j + 2] * sth + p[2 * j + 3] * cth
        t = (v_j - v_n) * inv_dx
        e = eps[j]
        n = tension(e, compression)
        w2 = tension_slope(e, compression)
        tl = t if large else 0.0
        kqq = w2 * inv_dx
        kqv = w2 * tl * inv_dx
        kvq = w2 * t * inv_dx
        kvv = (w2 * t * tl + n) * inv_dx
        k00, k01, k10, k11 = _to_cartesian(cth, sth, kqq, kqv, kvq, kvv)
        k[4 * j] = k00
        k[4 * j + 1] = k01
        k[4 * j + 2] = k10
        k[4 * j + 3] = k11
        v_j = v_n
    kqq, kqv, kvq, kvv = segment_tangent(eps[m], v_j / h, h, model, compression)
    k00, k01, k10, k11 = _to_cartesian(cth, sth, kqq, kqv, kvq, kvv)
    kc[m, 0] = k00
    kc[m, 1] = k01
    kc[m, 2] = k10
    kc[m, 3] = k11
    a00_loc = 1.0 - q4 * g3
    p00 = p01 = p10 = p11 = 0.0
    c00 = c01 = c10 = c11 = 0.0  # q4 kc[j - 1]: the segment towards the subsatellite
    g00 = g01 = g10 = g11 = 0.0  # fw[j - 1] and bw[j - 1]
    h00 = h01 = h10 = h11 = 0.0
    for j in range(m + 1):
        mj = masses[j]
        k00 = q4 * kc[j, 0]
        k01 = q4 * kc[j, 1]
        k10 = q4 * kc[j, 2]
        k11 = q4 * kc[j, 3]
        d00 = (mj * a00_loc + (k00 + c00)) - p00
        d01 = (-mj * od + (k01 + c01)) - p01
        d10 = (mj * od + (k10 + c10)) - p10
        d11 = (mj + (k11 + c11)) - p11
        if j == m:
            plast[0] = p00
            plast[1] = p01
            plast[2] = p10
            plast[3] = p11
        rdet = 1.0 / fma(d00, d11, -(d01 * d10))
        i00 = d11 * rdet
        i01 = -d01 * rdet
        i10 = -d10 * rdet
        i11 = d00 * rdet
        dinv[j, 0] = i00
        dinv[j, 1] = i01
        dinv[j, 2] = i10
        dinv[j, 3] = i11
        if j < m:
            b00 = -k00
            b01 = -k01
            b10 = -k10
            b11 = -k11
            # a = adj(D) B, then P = B a / det (the next block's Schur term), bw = a / det
            a00 = fma(d11, b00, -(d01 * b10))
            a01 = fma(d11, b01, -(d01 * b11))
            a10 = fma(d00, b10, -(d10 * b00))
            a11 = fma(d00, b11, -(d10 * b01))
            p00 = fma(b00, a00, b01 * a10) * rdet
            p01 = fma(b00, a01, b01 * a11) * rdet
            p10 = fma(b10, a00, b11 * a10) * rdet
            p11 = fma(b10, a01, b11 * a11) * rdet
            w00 = -a00 * rdet
            w01 = -a01 * rdet
            w10 = -a10 * rdet
            w11 = -a11 * rdet
            f00 = -fma(b00, i00, b01 * i10)
            f01 = -fma(b00, i01, b01 * i11)
            f10 = -fma(b10, i00, b11 * i10)
            f11 = -fma(b10, i01, b11 * i11)
            bw[j, 0] = w00
            bw[j, 1] = w01
            bw[j, 2] = w10
            bw[j, 3] = w11
            fw[j, 0] = f00
            fw[j, 1] = f01
            fw[j, 2] = f10
            fw[j, 3] = f11
            if j > 0:  # the two-node products with the previous segment (off the chain)
                gp[j - 1, 0] = fma(f00, g00, f01 * g10)
                gp[j - 1, 1] = fma(f00, g01, f01 * g11)
                gp[j - 1, 2] = fma(f10, g00, f11 * g10)
                gp[j - 1, 3] = fma(f10, g01, f11 * g11)
                hp[j - 1, 0] = fma(h00, w00, h01 * w10)
                hp[j - 1, 1] = fma(h00, w01, h01 * w11)
                hp[j - 1, 2] = fma(h10, w00, h11 * w10)
                hp[j - 1, 3] = fma(h10, w01, h11 * w11)
            g00, g01, g10, g11 = f00, f01, f10, f11
            h00, h01, h10, h11 = w00, w01, w10, w11
            c00 = k00
            c01 = k01
            c10 = k10
            c11 = k11
    return cth, sth


@njit(cache=True)
def _refresh_last(
    pos, m, h, cth, sth, eps, model, compression, masses, q4, g3, od, kc, dinv, plast
):
    """Rebuild the last block (node m and the reel-out segment, which change with h every step)."""
    v_m = -pos[m, 0] * sth + pos[m, 1] * cth
    kqq, kqv, kvq, kvv = segment_tangent(eps[m], v_m / h, h, model, compression)
    k00, k01, k10, k11 = _to_cartesian(cth, sth, kqq, kqv, kvq, kvv)
    kc[m, 0] = k00
    kc[m, 1] = k01
    kc[m, 2] = k10
    kc[m, 3] = k11
    mj = masses[m]
    c00 = c01 = c10 = c11 = 0.0
    if m > 0:
        c00 = q4 * kc[m - 1, 0]
        c01 = q4 * kc[m - 1, 1]
        c10 = q4 * kc[m - 1, 2]
        c11 = q4 * kc[m - 1, 3]
    # the expressions of _factorize
    d00 = (mj * (1.0 - q4 * g3) + (q4 * k00 + c00)) - plast[0]
    d01 = (-mj * od + (q4 * k01 + c01)) - plast[1]
    d10 = (mj * od + (q4 * k10 + c10)) - plast[2]
    d11 = (mj + (q4 * k11 + c11)) - plast[3]
    rdet = 1.0 / fma(d00, d11, -(d01 * d10))
    dinv[m, 0] = d11 * rdet
    dinv[m, 1] = -d01 * rdet
    dinv[m, 2] = -d10 * rdet
    dinv[m, 3] = d00 * rdet


@njit(cache=True)
def _solve(m, q4, dinv, fw, bw, gp, hp, rhs, bp, dr, fh0, fh1, border):
    """Solve A dr = rhs with the stored factorization; the reel bordered at node m.

    ``border = (active, qr0, qr1, alpha, reel_rhs, f_q)``: when active, the reel row
    ``alpha dl - q4 f_q (qr . dr_m) = reel_rhs`` and the node-m column ``-q4 fh dl`` are
    included and dl is returned; otherwise dl = reel_rhs is imposed (kinematic reel).
    On return ``bp`` holds dinv * (eliminated rhs).

    Both substitutions are recurrences through one 2x2 product per node; they advance two
    nodes per link (``b_j+2 = r_j+2 + fw_j+1 r_j+1 + gp_j b_j``, and the same with ``hp``
    going back), computing the node in between off the chain, which halves the
    latency-bound chain.
    """
    r = rhs.reshape(-1)
    y = bp.reshape(-1)
    x = dr.reshape(-1)
    f = fw.reshape(-1)
    w = bw.reshape(-1)
    g = gp.reshape(-1)
    hh = hp.reshape(-1)
    di = dinv.reshape(-1)
    b0 = r[0]
    b1 = r[1]
    j = 0
    while j + 2 <= m:
        i = 4 * j
        n = i + 4
        ra0 = r[2 * j + 2]
        ra1 = r[2 * j + 3]
        rb0 = r[2 * j + 4]
        rb1 = r[2 * j + 5]
        # node j + 1, off the chain
        c0 = fma(f[i], b0, fma(f[i + 1], b1, ra0))
        c1 = fma(f[i + 2], b0, fma(f[i + 3], b1, ra1))
        y[2 * j] = fma(di[i], b0, di[i + 1] * b1)
        y[2 * j + 1] = fma(di[i + 2], b0, di[i + 3] * b1)
        y[2 * j + 2] = fma(di[n], c0, di[n + 1] * c1)
        y[2 * j + 3] = fma(di[n + 2], c0, di[n + 3] * c1)
        # node j + 2: the chain
        s0 = fma(f[n], ra0, fma(f[n + 1], ra1, rb0))
        s1 = fma(f[n + 2], ra0, fma(f[n + 3], ra1, rb1))
        nb0 = fma(g[i], b0, fma(g[i + 1], b1, s0))
        b1 = fma(g[i + 2], b0, fma(g[i + 3], b1, s1))
        b0 = nb0
        j += 2
    if j + 1 <= m:
        i = 4 * j
        y[2 * j] = fma(di[i], b0, di[i + 1] * b1)
        y[2 * j + 1] = fma(di[i + 2], b0, di[i + 3] * b1)
        nb0 = fma(f[i], b0, fma(f[i + 1], b1, r[2 * j + 2]))
        b1 = fma(f[i + 2], b0, fma(f[i + 3], b1, r[2 * j + 3]))
        b0 = nb0
    y0 = fma(dinv[m, 0], b0, dinv[m, 1] * b1)
    y1 = fma(dinv[m, 2], b0, dinv[m, 3] * b1)
    active, qr0, qr1, alpha, reel_rhs, f_q = border
    z0 = q4 * (dinv[m, 0] * fh0 + dinv[m, 1] * fh1)
    z1 = q4 * (dinv[m, 2] * fh0 + dinv[m, 3] * fh1)
    if active:
        c_y = q4 * f_q * (qr0 * y0 + qr1 * y1)
        c_z = q4 * f_q * (qr0 * z0 + qr1 * z1)
        d_len = (reel_rhs + c_y) / (alpha - c_z)
    else:
        d_len = reel_rhs
    x0 = y0 + z0 * d_len
    x1 = y1 + z1 * d_len
    x[2 * m] = x0
    x[2 * m + 1] = x1
    k = m
    while k >= 2:
        j = k - 2
        i = 4 * j
        n = i + 4
        ya0 = y[2 * j + 2]
        ya1 = y[2 * j + 3]
        # node k - 1, off the chain
        x[2 * j + 2] = fma(w[n], x0, fma(w[n + 1], x1, ya0))
        x[2 * j + 3] = fma(w[n + 2], x0, fma(w[n + 3], x1, ya1))
        # node k - 2: the chain
        s0 = fma(w[i], ya0, fma(w[i + 1], ya1, y[2 * j]))
        s1 = fma(w[i + 2], ya0, fma(w[i + 3], ya1, y[2 * j + 1]))
        nx0 = fma(hh[i], x0, fma(hh[i + 1], x1, s0))
        x1 = fma(hh[i + 2], x0, fma(hh[i + 3], x1, s1))
        x0 = nx0
        x[2 * j] = x0
        x[2 * j + 1] = x1
        k = j
    if k == 1:
        x[0] = fma(w[0], x0, fma(w[1], x1, y[0]))
        x[1] = fma(w[2], x0, fma(w[3], x1, y[1]))
    return d_len


@njit(cache=True)
def _edge_accelerations(pos, force, m, h, dx, ms, g3, dca, out):
    """Non-Coriolis accelerations of nodes m-1 and m (elastic + gravity gradient), for
    ``boundary.node_event`` and ``boundary.correct_event``."""
    for j in range(max(0, m - 1), m + 1):
        mj = node_mass(j, m, h, dx, ms)
        out[j, 0] = force[j, 0] / mj + g3 * (dca + pos[j, 0])
        out[j, 1] = force[j, 1] / mj


@njit(cache=True)
def advance_imex(
    pos, vel, scalars, integers, prm, ctrl, law_addresses, dt, n_steps, force, eps, acc, jac, jstate
):
    """Advance the state ``n_steps`` IMEX steps of ``dt`` in place (same contract as explicit).

    ``jac`` (6, n, 4): segment tangents, block inverses, the two substitution products
    and their two-node products of the last factorization; ``jstate``: [node count it was built for, steps since,
    the last block's Schur term (4)]; ``jstate[0] = -1`` forces a rebuild.
    """
    n_nodes = pos.shape[0]
    dx = prm[P_DX]
    omega = prm[P_OMEGA]
    dca = prm[P_DCOSA]
    ms = prm[P_MS]
    model = int(prm[P_STRAIN])
    compression = int(prm[P_COMPRESSION])
    law = reel.law_functions(law_addresses)
    kinematic = ctrl[reel.C_KINEMATIC] != 0.0
    held = ctrl[reel.C_HELD] != 0.0
    k_gain = ctrl[reel.C_DISSIPATION]
    inflow_pot = 1.5 * omega * omega * dca * dca
    h_lo, h_hi = activation_thresholds(dx)
    q4 = 0.25 * dt * dt
    g3 = 3.0 * omega * omega
    od = omega * dt
    # the Jacobian factorization persists across calls (and checkpoints), so the
    # solution does not depend on where the run is cut into output intervals
    kc = jac[0]
    dinv = jac[1]
    fw = jac[2]
    bw = jac[3]
    gp = jac[4]
    hp = jac[5]
    plast = jstate[2:6]
    fact_m = int(jstate[0])
    since = int(jstate[1])
    mass_m = -1  # node count the local mass array was filled for
    bp = np.empty((n_nodes, 2))
    dr = np.empty((n_nodes, 2))
    rhs0 = np.empty((n_nodes, 2))
    rhs = np.empty((n_nodes, 2))
    masses = np.empty(n_nodes)
    scratch = np.empty((n_nodes + 1, 4))
    sc = np.empty((5, n_nodes + 1))
    acc_ev = np.zeros((n_nodes, 2))  # accelerations next to a node event
    # The event-time correction is an explicit kick tau (a_new - a_old) with the stiff
    # elastic accelerations: beyond the acoustic limit (c dt/dx > 1, c = 1 here) it is
    # unstable (the retrieval diverged at dt >= 1.25 s), so there the event stays at the
    # step's end (first order in time at fixed dx, below the step's other errors there).
    event_correction = dt <= dx
    k_trial = (q4, g3, od)

    m = integers[I_M]
    length = scalars[S_LENGTH]
    rate = 0.0 if held else scalars[S_RATE]
    h = length - m * dx
    _, _, _, q_l = elastic_forces_into(pos, m, h, dx, model, compression, force, eps, scratch)
    l_acc = 0.0
    terms = (0.0, 0.0, 0.0)
    if not kinematic:
        terms = _reel_terms(length, prm)
        torque, l_acc, sat = law_command(
            law, ctrl, length, rate, q_l, *terms, prm[P_RD], scalars[S_TIME]
        )
        scalars[S_TORQUE] = torque
    else:
        scalars[S_TORQUE] = holding_torque(length, q_l, prm)

    for _ in range(n_steps):
        h = length - m * dx
        h_start = h
        if m != mass_m:
            for j in range(m + 1):
                masses[j] = node_mass(j, m, h, dx, ms)
            mass_m = m
        else:
            masses[m] = node_mass(m, m, h, dx, ms)  # the reel-out segment's half follows h
        if m != fact_m or since >= REFACTOR_EVERY:
            cth, sth = _factorize(
                pos,
                m,
                h,
                dx,
                eps,
                model,
                compression,
                masses,
                q4,
                g3,
                od,
                kc,
                dinv,
                fw,
                bw,
                gp,
                hp,
                plast,
            )
            fact_m = m
            since = 0
        else:
            cth, sth, _ = axis(pos)
            _refresh_last(
                pos, m, h, cth, sth, eps, model, compression, masses, q4, g3, od, kc, dinv, plast
            )
        since += 1
        # reel-out segment: coupling of the reel force and node m
        v_m = -pos[m, 0] * sth + pos[m, 1] * cth
        dq_q, dq_v, dq_h, df_q, df_v = reel_force_gradient(eps[m], v_m / h, h, model, compression)
        qr0 = cth * dq_q - sth * dq_v
        qr1 = sth * dq_q + cth * dq_v
        fh0 = cth * df_q - sth * df_v
        fh1 = sth * df_q + cth * df_v
        # right-hand side of the linearized trapezoidal step
        p = pos.reshape(-1)
        w = vel.reshape(-1)
        f = force.reshape(-1)
        r0 = rhs0.reshape(-1)
        for j in range(m + 1):
            mj = masses[j]
            r0[2 * j] = dt * mj * w[2 * j] + 0.5 * dt * dt * (f[2 * j] + mj * g3 * (dca + p[2 * j]))
            r0[2 * j + 1] = dt * mj * w[2 * j + 1] + 0.5 * dt * dt * f[2 * j + 1]
        rate0 = rate
        q_l0 = q_l
        torque0 = scalars[S_TORQUE]
        f_l = f_r = f_q = alpha = reel_rhs0 = 0.0
        t_start = scalars[S_TIME]
        t_end = t_start + dt
        if held:
            d_len = 0.0
        elif kinematic:
            d_len = kinematic_length(law, ctrl, length, rate, prm, t_start, dt) - length
        else:
            f_l, f_r, f_q = _reel_derivatives(
                law, ctrl, length, rate, q_l, prm, l_acc, terms, t_start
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
                    k_trial,
                    sc,
                )
                src = rhs
                if not kinematic:
                    rate1 = 2.0 * d_len / dt - rate
                    mass1, grav1, q_e1 = _reel_terms(length + d_len, prm)
                    _, acc1, _ = law_command(
                        law, ctrl, length + d_len, rate1, q1, mass1, grav1, q_e1, prm[P_RD], t_end
                    )
                    dq_lin = qr0 * dr[m, 0] + qr1 * dr[m, 1] + dq_h * d_len
                    lin = l_acc + f_l * d_len + f_r * (rate1 - rate) + f_q * dq_lin
                    reel_rhs = reel_rhs0 + q4 * (acc1 - lin)
            if kinematic:
                reel_rhs = d_len
            border = (not kinematic, qr0, qr1, alpha, reel_rhs, f_q)
            d_len = _solve(m, q4, dinv, fw, bw, gp, hp, src, bp, dr, fh0, fh1, border)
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
                (inv_half, 0.0, 0.0),
                sc,
            )
        else:
            for j in range(m + 1):
                pos[j, 0] += dr[j, 0]
                pos[j, 1] += dr[j, 1]
                vel[j, 0] = inv_half * dr[j, 0] - vel[j, 0]
                vel[j, 1] = inv_half * dr[j, 1] - vel[j, 1]
            # (a NaN h takes neither branch; the finiteness check stops)
            kind = 1 if h >= h_hi else (-1 if h < h_lo else 0)
            if kind == 1 and m + 1 >= n_nodes:
                integers[I_STATUS] = STATUS_REELED_OUT
                break
            if kind == -1 and m <= 1:
                integers[I_STATUS] = STATUS_REELED_IN
                break
            tau = 0.0
            if kind != 0:
                if event_correction:  # the event corrected to its crossing time (as explicit)
                    elastic_forces_into(pos, m, h, dx, model, compression, force, eps, scratch)
                    _edge_accelerations(pos, force, m, h, dx, ms, g3, dca, acc_ev)
                    tau = crossing_time(h_start, h, h_lo, h_hi, dt)
                lacc = 0.0 if kinematic else l_acc
                m, old = node_event(kind, pos, vel, acc_ev, m, h, dx, rate, lacc, omega)
                if kind == 1:
                    integers[I_ACTIVATIONS] += 1
                else:
                    integers[I_DEACTIVATIONS] += 1
            h = length - m * dx
            _, _, _, q_l = elastic_forces_into(
                pos, m, h, dx, model, compression, force, eps, scratch
            )
            if kind != 0 and event_correction:
                _edge_accelerations(pos, force, m, h, dx, ms, g3, dca, acc_ev)
                correct_event(kind, tau, vel, acc_ev, m, omega, old)
        if kinematic:
            scalars[S_TORQUE] = holding_torque(length, q_l, prm)
        else:
            terms = _reel_terms(length, prm)
            torque, l_acc, sat = law_command(law, ctrl, length, rate, q_l, *terms, prm[P_RD], t_end)
            scalars[S_TORQUE] = torque
            if sat:
                integers[I_SATURATED] += 1
        end_of_step(scalars, integers, m, dt, torque0, rate0, rate, q_l0, q_l, k_gain, inflow_pot)
        if not (np.isfinite(pos[0, 0]) and np.isfinite(pos[0, 1]) and np.isfinite(rate)):
            integers[I_STATUS] = STATUS_NONFINITE
            break
    jstate[0] = fact_m
    jstate[1] = since
    return finish(pos, scalars, integers, m, length, rate)
