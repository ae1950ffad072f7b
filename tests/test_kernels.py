"""Unit tests of the kernels' parts (fast; no full runs).

* The IMEX block-tridiagonal factorization and solve (:func:`imex.block_factorize`,
  :func:`imex.block_solve`) against a dense numpy solve of random well-conditioned block
  systems, block sizes 2 and 3, with and without the bordered reel row; the per-step
  refresh of the last block against a full factorization.
* The fused or vectorized variants kept for speed against the reference implementation
  on random states: the IMEX force passes (:func:`imex._fused_forces`, commit and trial)
  against :func:`tether.elastic_forces_into`, the IMEX tangent pass against
  :func:`strain.segment_tangent`; and the reference tangents and reel-force gradient
  against central differences of what they differentiate.
* The environment (:mod:`tetherdyn.physics.environment`): acceleration = -grad of its
  potential, the Jacobian against central differences of the acceleration, the Coriolis
  term's implicit solve, on random positions and velocities.
* Node activation and deactivation on their own (:func:`boundary.node_event`) on a state
  just past the threshold: node count, position on the segment, mass and momentum
  bookkeeping (docs/model.md, section 4.10), strain energy; and one step of each scheme
  across a threshold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tetherdyn.config import load_scenario
from tetherdyn.control.prescribed_rate import PrescribedRate
from tetherdyn.numerics import boundary, imex
from tetherdyn.numerics.mesh import (
    INTEGERS,
    SCALARS,
)
from tetherdyn.numerics.schemes import SCHEMES, Workspace
from tetherdyn.physics import environment, strain, tether
from tetherdyn.physics.equilibrium import equilibrium_reelout_strain, equilibrium_strain
from tetherdyn.physics.vector import NDIM, ZERO, ZERO3, ZERO_MAT
from tetherdyn.simulate import Problem

MODELS = [strain.LARGE_DEFLECTION, strain.LINEAR]
LAWS = [strain.COMPRESSION_ALLOWED, strain.COMPRESSION_NONE]


def _problem(name="stationkeep", overrides=()):
    return Problem.from_scenario(load_scenario(name, ["numerics.dx=1000", *overrides]))


def _random_state(rng, pb, v_scale=2e-4, u_scale=2e-5):
    """The scenario's initial state with random displacements (both signs of strain)."""
    st = pb.state.copy()
    m = st.m
    st.pos[: m + 1] += rng.normal(size=(m + 1, NDIM)) * np.array([u_scale, v_scale])
    st.vel[: m + 1] = rng.normal(size=(m + 1, NDIM)) * 1e-4
    return st


# ------------------------------------------------------------- block-tridiagonal solver


def _dense(m, n, q4, lb, kc):
    """The dense matrix of block_factorize's documented block-tridiagonal A."""
    size = (m + 1) * n
    a = np.zeros((size, size))
    for j in range(m + 1):
        blk = lb[j].reshape(n, n) + q4 * kc[j].reshape(n, n)
        if j > 0:
            blk = blk + q4 * kc[j - 1].reshape(n, n)
        a[j * n : (j + 1) * n, j * n : (j + 1) * n] = blk
        if j < m:
            off = -q4 * kc[j].reshape(n, n)
            a[j * n : (j + 1) * n, (j + 1) * n : (j + 2) * n] = off
            a[(j + 1) * n : (j + 2) * n, j * n : (j + 1) * n] = off
    return a


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("m", [1, 2, 3, 7, 8, 9])
@pytest.mark.parametrize("active", [True, False])
def test_block_solver_matches_dense_solve(n, m, active):
    rng = np.random.default_rng(100 * n + 10 * m + active)
    q4 = 0.3
    rows = m + 3  # arrays longer than the system, as in the stepper
    # well conditioned: mass-like local blocks plus nonsymmetric stiffness couplings
    lb = np.array(
        [(2.0 + rng.random()) * np.eye(n) + 0.3 * rng.normal(size=(n, n)) for _ in range(rows)]
    )
    lb = lb.reshape(rows, n * n)
    kc = rng.normal(size=(rows, n * n))
    jac = np.zeros((5, rows, n * n))
    plast = np.zeros(n * n)
    proto, proto_mat = (0.0,) * n, (0.0,) * (n * n)
    imex.block_factorize(m, q4, lb, kc, *jac, plast, proto, proto_mat, np.empty((n, 2 * n)))
    rhs = rng.normal(size=(rows, n))
    fh = tuple(rng.normal(size=n))
    qr = tuple(rng.normal(size=n))
    alpha, reel_rhs, f_q = 1.7, 0.4, 0.8
    bp, dr = np.zeros((rows, n)), np.zeros((rows, n))
    d_len = imex.block_solve(
        m,
        q4,
        jac[0],
        jac[1],
        jac[2],
        jac[3],
        jac[4],
        rhs,
        bp,
        dr,
        fh,
        (active, qr, alpha, reel_rhs, f_q),
        proto,
    )
    a = _dense(m, n, q4, lb, kc)
    size = (m + 1) * n
    if active:  # the reel row and column bordered onto node m
        big = np.zeros((size + 1, size + 1))
        big[:size, :size] = a
        big[size - n : size, size] = -q4 * np.array(fh)
        big[size, size - n : size] = -q4 * f_q * np.array(qr)
        big[size, size] = alpha
        x = np.linalg.solve(big, np.concatenate([rhs[: m + 1].ravel(), [reel_rhs]]))
        want_dr, want_dl = x[:size], x[size]
    else:  # dl imposed
        b = rhs[: m + 1].ravel().copy()
        b[size - n :] += q4 * np.array(fh) * reel_rhs
        want_dr, want_dl = np.linalg.solve(a, b), reel_rhs
    scale = np.max(np.abs(want_dr))
    np.testing.assert_allclose(dr[: m + 1].ravel(), want_dr, rtol=0, atol=1e-12 * scale)
    assert d_len == pytest.approx(want_dl, rel=1e-12, abs=1e-14)
    # the stored Schur term of node m: its eliminated block is A_mm - plast (the 3 x 3
    # factorization stores its blocks column-major)
    blk_m = a[size - n :, size - n :] - plast.reshape(n, n)
    dinv_m = jac[0][m].reshape(n, n).T if n == 3 else jac[0][m].reshape(n, n)
    np.testing.assert_allclose(dinv_m @ blk_m, np.eye(n), atol=1e-12)


def _factorization(pb, st, work, length):
    """The IMEX stepper's factorization inputs at ``length`` (its expressions)."""
    prm, dt = pb.parameters, 0.5
    m, dx = st.m, prm.dx
    h = length - m * dx
    model, law = prm.strain_model, prm.compression
    q4, half = 0.25 * dt * dt, 0.5 * dt
    env = environment.at(0.0, prm)
    masses = np.array([tether.node_mass(j, m, h, dx, prm.subsatellite_mass) for j in range(m + 1)])
    tether.elastic_forces(st.pos, m, h, dx, model, law, work.force, work.eps)
    kc = np.zeros((m + 2, NDIM * NDIM))
    lb = np.zeros((m + 2, NDIM * NDIM))
    frame = imex._tangents(
        ZERO, st.pos, st.vel, m, h, dx, work.eps, model, law, masses, env, q4, half, kc, lb
    )
    return frame, masses, kc, lb, q4, h, model, law


def test_refresh_of_last_block_equals_full_factorization():
    """The per-step refresh (node m and the reel-out segment at a new h) gives the block
    inverse that a full factorization at the new h gives."""
    pb = _problem("deploy")
    st = _random_state(np.random.default_rng(5), pb)
    work = Workspace.for_state(st)
    frame, _, kc, lb, q4, _, model, law = _factorization(pb, st, work, st.length)
    m = st.m
    jac = np.zeros((5, m + 2, NDIM * NDIM))
    plast = np.zeros(NDIM * NDIM)
    work2 = np.empty((NDIM, 2 * NDIM))
    imex.block_factorize(m, q4, lb, kc, *jac, plast, ZERO, ZERO_MAT, work2)
    new_length = st.length + 0.3 * pb.parameters.dx
    _, _, kc2, lb2, _, h2, _, _ = _factorization(pb, st, work, new_length)
    imex._refresh_last(
        ZERO,
        st.pos,
        m,
        h2,
        frame,
        work.eps,
        model,
        law,
        tuple(lb2[m]),
        q4,
        kc,
        jac[0],
        plast,
        work2,
    )
    full = np.zeros((5, m + 2, NDIM * NDIM))
    imex.block_factorize(m, q4, lb2, kc2, *full, np.zeros(NDIM * NDIM), ZERO, ZERO_MAT, work2)
    np.testing.assert_allclose(kc[m], kc2[m], rtol=1e-14)
    np.testing.assert_allclose(jac[0][m], full[0][m], rtol=1e-13)


# ---------------------------------------------- fused variants against the references


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("seed", [0, 1])
def test_fused_force_pass_equals_reference(model, law, seed):
    rng = np.random.default_rng(seed)
    pb = _problem("deploy")
    st = _random_state(rng, pb)
    m, dx = st.m, pb.parameters.dx
    h = st.length - m * dx
    n = st.pos.shape[0]
    dr = np.zeros((n, NDIM))
    dr[: m + 1] = rng.normal(size=(m + 1, NDIM)) * 1e-5
    force, eps = np.zeros((n, NDIM)), np.zeros(n)
    tether.elastic_forces(st.pos, m, h, dx, model, law, force, eps)
    masses = np.array(
        [tether.node_mass(j, m, h, dx, pb.parameters.subsatellite_mass) for j in range(n)]
    )
    rhs0 = rng.normal(size=(n, NDIM))
    rhs = np.zeros((n, NDIM))
    sc = np.zeros((3 * NDIM - 1, n + 1))
    env = environment.at(0.0, pb.parameters)
    q4, half = 0.25 * 0.25, 0.25
    # reference forces at the trial state
    trial = st.pos + dr
    f_ref, eps_ref = np.zeros((n, NDIM)), np.zeros(n)
    _, _, _, q_ref = tether.elastic_forces(trial, m, h, dx, model, law, f_ref, eps_ref)
    scale = np.max(np.abs(f_ref[: m + 1]))

    pos, vel, f_t = st.pos.copy(), st.vel.copy(), force.copy()
    q_t = imex._fused_forces(
        ZERO,
        imex.MODE_TRIAL,
        pos,
        vel,
        dr,
        m,
        h,
        dx,
        model,
        law,
        f_t,
        eps.copy(),
        masses,
        rhs0,
        rhs,
        q4,
        env,
        half,
        sc,
    )
    np.testing.assert_array_equal(pos, st.pos)  # the trial leaves the state alone
    np.testing.assert_array_equal(f_t, force)
    assert q_t == pytest.approx(q_ref, rel=1e-12)
    # the corrected right-hand side 2 rhs0 - M_loc dr + q4 (F(pos + dr) - F(pos)), with the
    # local block written out: I - q4 diag(3 Omega^2, 0) - dt/2 * 2 Omega [[0, 1], [-1, 0]]
    om = pb.parameters.omega
    loc = np.array([[1.0 - q4 * 3.0 * om * om, -half * 2.0 * om], [half * 2.0 * om, 1.0]])
    want = 2.0 * rhs0 - masses[:, None] * (dr @ loc.T) + q4 * (f_ref - force)
    np.testing.assert_allclose(
        rhs[: m + 1], want[: m + 1], rtol=0, atol=1e-12 * np.max(np.abs(want[: m + 1]))
    )

    c0 = 2.0 / 0.5
    pos, vel, f_c, eps_c = st.pos.copy(), st.vel.copy(), force.copy(), eps.copy()
    q_c = imex._fused_forces(
        ZERO,
        imex.MODE_COMMIT,
        pos,
        vel,
        dr,
        m,
        h,
        dx,
        model,
        law,
        f_c,
        eps_c,
        masses,
        rhs0,
        rhs,
        c0,
        env,
        half,
        sc,
    )
    np.testing.assert_array_equal(pos[: m + 1], trial[: m + 1])
    np.testing.assert_array_equal(vel[: m + 1], c0 * dr[: m + 1] - st.vel[: m + 1])
    np.testing.assert_allclose(f_c[: m + 1], f_ref[: m + 1], rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(eps_c[: m + 1], eps_ref[: m + 1], rtol=0, atol=1e-15)
    assert q_c == pytest.approx(q_ref, rel=1e-12)


def _tangent_reference(pos, m, h, dx, eps, model, law):
    frame, _ = tether.axis_frame(pos)
    rot = np.array(frame).reshape(NDIM, NDIM).T  # columns: e_x, e_y
    v = np.array([tether.project(pos, j, frame, 1) for j in range(m + 1)] + [0.0])
    out = []
    for j in range(m + 1):
        delta = dx if j < m else h
        t = ((v[j] - v[j + 1]) / delta,)
        k = np.array(strain.segment_tangent(eps[j], t, delta, model, law)).reshape(NDIM, NDIM)
        out.append((rot @ k @ rot.T).ravel())
    return np.array(out)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("law", LAWS)
def test_tangent_pass_equals_reference(model, law):
    pb = _problem("retrieve")
    st = _random_state(np.random.default_rng(3), pb)
    m, dx = st.m, pb.parameters.dx
    h = st.length - m * dx
    eps = np.zeros(st.pos.shape[0])
    tether.elastic_forces(st.pos, m, h, dx, model, law, np.zeros_like(st.pos), eps)
    kc = np.zeros((m + 1, NDIM * NDIM))
    lb = np.zeros((m + 1, NDIM * NDIM))
    masses = np.array(
        [tether.node_mass(j, m, h, dx, pb.parameters.subsatellite_mass) for j in range(m + 1)]
    )
    env = environment.at(0.0, pb.parameters)
    q4, half = 0.25 * 0.25, 0.25
    imex._tangents(ZERO, st.pos, st.vel, m, h, dx, eps, model, law, masses, env, q4, half, kc, lb)
    want = _tangent_reference(st.pos, m, h, dx, eps, model, law)
    np.testing.assert_allclose(kc, want, rtol=0, atol=1e-13 * np.max(np.abs(want)))
    # the local blocks: m_j (I - q4 J_r - dt/2 J_v), J from the environment
    jr, jv = environment.jacobian(env, ZERO, ZERO, 0)
    loc = (
        np.eye(NDIM)
        - q4 * np.array(jr).reshape(NDIM, NDIM)
        - half * np.array(jv).reshape(NDIM, NDIM)
    )
    np.testing.assert_allclose(lb, masses[:, None] * loc.ravel()[None, :], rtol=1e-15)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("law", LAWS)
def test_3d_tangent_pass_equals_reference(model, law):
    """The 3-D tangents (closed form of Q k Q^T) and local blocks against the rotated
    reference tangents of strain.segment_tangent, on a random out-of-plane state."""
    pb = _problem("retrieve", ["initial.out_of_plane_deg=3"])
    st = pb.state.copy()
    assert st.pos.shape[1] == 3
    rng = np.random.default_rng(5)
    m, dx = st.m, pb.parameters.dx
    h = st.length - m * dx
    st.pos[: m + 1] += rng.normal(size=(m + 1, 3)) * np.array([2e-5, 2e-4, 2e-4])
    st.vel[: m + 1] = rng.normal(size=(m + 1, 3)) * 1e-4
    n = st.pos.shape[0]
    eps = np.zeros(n)
    scratch = np.zeros((n + 1, 6))
    tether.elastic_forces_nd(
        ZERO3, st.pos, m, h, dx, model, law, np.zeros_like(st.pos), eps, scratch
    )
    assert eps[: m + 1].min() < 0.0 < eps[: m + 1].max()  # both signs of strain
    masses = np.array(
        [tether.node_mass(j, m, h, dx, pb.parameters.subsatellite_mass) for j in range(m + 1)]
    )
    env = environment.at(0.0, pb.parameters)
    q4, half = 0.25 * 0.25, 0.25
    kc = np.zeros((m + 1, 9))
    lb = np.zeros((m + 1, 9))
    imex._tangents(ZERO3, st.pos, st.vel, m, h, dx, eps, model, law, masses, env, q4, half, kc, lb)
    frame, _ = tether.axis_frame_as(st.pos, ZERO3)
    rot = np.array(frame).reshape(3, 3).T  # columns: e_x, e_y, e_z
    tv = np.array([[tether.project(st.pos, j, frame, k) for k in (1, 2)] for j in range(m + 1)])
    tv = np.vstack([tv, np.zeros(2)])
    want = []
    for j in range(m + 1):
        delta = dx if j < m else h
        t = tuple((tv[j] - tv[j + 1]) / delta)
        k = np.array(strain.segment_tangent(eps[j], t, delta, model, law)).reshape(3, 3)
        want.append((rot @ k @ rot.T).ravel())
    want = np.array(want)
    np.testing.assert_allclose(kc, want, rtol=0, atol=1e-13 * np.max(np.abs(want)))
    jr, jv = environment.jacobian(env, ZERO3, ZERO3, 0)
    loc = np.eye(3) - q4 * np.array(jr).reshape(3, 3) - half * np.array(jv).reshape(3, 3)
    np.testing.assert_allclose(lb, masses[:, None] * loc.ravel()[None, :], rtol=1e-15)


def _pull(a_node, model, law, delta, other=(0.0, 0.0)):
    """The segment's pull (N, N t) on its subsatellite-side node at frame coordinates (q, v)."""
    a = (a_node[0] - other[0]) / delta - 1.0
    t = (a_node[1] - other[1]) / delta
    e = strain.strain(a, strain.half_square_sum((t,)), model)
    n = strain.tension(e, law)
    return np.array([n, n * t])


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("law", LAWS)
def test_segment_tangent_and_reel_gradient_against_differences(model, law):
    rng = np.random.default_rng(11)
    delta = 0.01
    for _ in range(5):
        node = np.array([delta * (1.0 + 0.02 * rng.random()), delta * 0.05 * rng.normal()])
        a = node[0] / delta - 1.0
        t = node[1] / delta
        e = strain.strain(a, strain.half_square_sum((t,)), model)
        k = np.array(strain.segment_tangent(e, (t,), delta, model, law)).reshape(2, 2)
        fd = np.zeros((2, 2))
        step = 1e-7 * delta
        for b in range(2):
            dp = np.zeros(2)
            dp[b] = step
            fd[:, b] = (
                _pull(node + dp, model, law, delta) - _pull(node - dp, model, law, delta)
            ) / (2 * step)
        np.testing.assert_allclose(k, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(k)))
        # reel-out segment: Q = reel_force and F = -(pull) as functions of (q, v, h)
        dq, dq_h, df_h = strain.reel_force_gradient(e, (t,), delta, model, law)

        def q_and_f(q, v, hh):
            aa, tt = q / hh - 1.0, v / hh
            ee = strain.strain(aa, strain.half_square_sum((tt,)), model)
            nn = strain.tension(ee, law)
            return strain.reel_force(ee, strain.half_square_sum((tt,)), model, law), -nn, -nn * tt

        sh = 1e-7 * delta
        d_q = (
            np.array(q_and_f(node[0] + sh, node[1], delta)) - q_and_f(node[0] - sh, node[1], delta)
        ) / (2 * sh)
        d_v = (
            np.array(q_and_f(node[0], node[1] + sh, delta)) - q_and_f(node[0], node[1] - sh, delta)
        ) / (2 * sh)
        d_h = (
            np.array(q_and_f(node[0], node[1], delta + sh)) - q_and_f(node[0], node[1], delta - sh)
        ) / (2 * sh)
        tol = 1e-6 * max(1.0 / delta, abs(dq_h))
        assert dq[0] == pytest.approx(d_q[0], abs=tol)
        if model == strain.LARGE_DEFLECTION:  # the linear strain does not see v
            assert dq[1] == pytest.approx(d_v[0], abs=tol)
        assert dq_h == pytest.approx(d_h[0], abs=tol)
        assert df_h[0] == pytest.approx(d_h[1], abs=tol)  # F = -(N, N t) on node m
        assert df_h[1] == pytest.approx(d_h[2], abs=tol)


def test_equilibrium_reelout_strain_is_the_closed_form_at_o():
    sys = load_scenario("deploy").system.dimensionless()
    for length in (0.05, 0.3, 0.77):
        e = equilibrium_reelout_strain(length, sys.omega, sys.d_cos_alpha, sys.subsatellite_mass)
        assert e == pytest.approx(float(equilibrium_strain(length, 0.0, sys)), rel=1e-13)


# ------------------------------------------------------------------- the environment


def _env_acc(env, r, v):
    a = environment.add_acceleration(env, tuple(r), tuple(v), 0, ZERO)
    return np.array(a) + np.array(environment.coriolis(env, tuple(v)))


def _potential(env, r):
    acc = environment.potential_accumulate(env, tuple(r), 0, 1.0, environment.POTENTIAL_ZERO)
    return environment.potential_energy(env, acc)


def test_environment_acceleration_is_minus_gradient_of_its_potential():
    rng = np.random.default_rng(21)
    prm = _problem().parameters
    env = environment.at(0.0, prm)
    for _ in range(10):
        r = rng.normal(size=NDIM) * 0.3
        step = 1e-6
        grad = np.zeros(NDIM)
        for c in range(NDIM):
            dp = np.zeros(NDIM)
            dp[c] = step
            grad[c] = (_potential(env, r + dp) - _potential(env, r - dp)) / (2 * step)
        a = np.array(environment.add_acceleration(env, tuple(r), ZERO, 0, ZERO))
        np.testing.assert_allclose(a, -grad, rtol=1e-8, atol=1e-10 * np.max(np.abs(grad)))
        f = environment.add_force(env, tuple(r), ZERO, 0, 3.7, ZERO)
        np.testing.assert_allclose(f, 3.7 * a, rtol=1e-15)
    # the material at O: the inflow potential is minus the potential per unit mass there
    at_o = environment.potential_energy(
        env, environment.potential_accumulate(env, ZERO, -1, 1.0, environment.POTENTIAL_ZERO)
    )
    assert environment.inflow_potential(env) == pytest.approx(-at_o, rel=1e-15)
    assert _potential(env, np.zeros(NDIM)) == pytest.approx(at_o, rel=1e-15)


def test_environment_jacobian_against_differences_and_coriolis_solve():
    rng = np.random.default_rng(22)
    env = environment.at(0.0, _problem().parameters)
    for _ in range(10):
        r = rng.normal(size=NDIM) * 0.3
        v = rng.normal(size=NDIM) * 0.1
        jr, jv = environment.jacobian(env, tuple(r), tuple(v), 0)
        jr, jv = np.array(jr).reshape(NDIM, NDIM), np.array(jv).reshape(NDIM, NDIM)
        fd_r, fd_v = np.zeros((NDIM, NDIM)), np.zeros((NDIM, NDIM))
        step = 1e-6
        for c in range(NDIM):
            d = np.zeros(NDIM)
            d[c] = step
            fd_r[:, c] = (_env_acc(env, r + d, v) - _env_acc(env, r - d, v)) / (2 * step)
            fd_v[:, c] = (_env_acc(env, r, v + d) - _env_acc(env, r, v - d)) / (2 * step)
        np.testing.assert_allclose(jr, fd_r, rtol=1e-7, atol=1e-9 * np.max(np.abs(jr)))
        np.testing.assert_allclose(jv, fd_v, rtol=1e-7, atol=1e-9 * np.max(np.abs(jv)))
        # Coriolis does no work; its implicit half kick solves (I - dt/2 J_v) v = b
        assert abs(np.dot(v, environment.coriolis(env, tuple(v)))) < 1e-15 * np.dot(v, v)
        half = 0.4
        b = tuple(rng.normal(size=NDIM))
        sol = np.array(environment.coriolis_solve(env, half, b))
        np.testing.assert_allclose((np.eye(NDIM) - half * jv) @ sol, b, rtol=1e-14, atol=1e-15)


# ------------------------------------------------------------------- node events


def _momentum(pos, vel, m, length, dx, ms, rate):
    """Momentum of the deployed nodes plus the half segment h/2 at O (moving with the reel
    along the segment O -> m), docs/model.md section 4.10."""
    h = length - m * dx
    p = sum(tether.node_mass(j, m, h, dx, ms) * vel[j] for j in range(m + 1))
    return p + 0.5 * h * rate * pos[m] / np.linalg.norm(pos[m])


def test_deploy_event_conserves_momentum_and_strain_energy():
    pb = _problem("deploy")
    st = _random_state(np.random.default_rng(31), pb)
    dx, ms = pb.parameters.dx, pb.parameters.subsatellite_mass
    m = st.m
    h_hi = boundary.activation_thresholds(dx)[1]
    length = m * dx + h_hi * (1 + 1e-6)  # just past the threshold
    rate = 2e-3
    env = environment.at(0.0, pb.parameters)
    pos, vel = st.pos.copy(), st.vel.copy()
    e_before, *_ = tether.elastic_forces(
        pos, m, length - m * dx, dx, 0, 0, np.zeros_like(pos), np.zeros(len(pos))
    )
    p_before = _momentum(pos, vel, m, length, dx, ms, rate)
    acc = np.zeros_like(pos)
    m_new, old = boundary.node_event(1, pos, vel, acc, m, length - m * dx, dx, rate, 0.0, env)
    assert m_new == m + 1
    h = length - m * dx
    np.testing.assert_allclose(pos[m + 1], (h - dx) / h * pos[m], rtol=1e-15)  # on the segment
    np.testing.assert_array_equal(pos[: m + 1], st.pos[: m + 1])
    p_after = _momentum(pos, vel, m_new, length, dx, ms, rate)
    np.testing.assert_allclose(p_after, p_before, rtol=1e-13)
    e_after, *_ = tether.elastic_forces(
        pos, m_new, length - m_new * dx, dx, 0, 0, np.zeros_like(pos), np.zeros(len(pos))
    )
    assert e_after == pytest.approx(e_before, rel=1e-12)
    # an event exactly at its crossing (tau = 0) needs no velocity correction
    before = vel.copy()
    boundary.correct_event(1, 0.0, vel, acc, m_new, env, old)
    np.testing.assert_array_equal(vel, before)


def test_wind_event_hands_mass_and_momentum_share_to_the_next_node():
    pb = _problem("retrieve")
    st = _random_state(np.random.default_rng(32), pb)
    dx, ms = pb.parameters.dx, pb.parameters.subsatellite_mass
    m = st.m
    h = boundary.activation_thresholds(dx)[0] * (1 - 1e-6)  # just past the threshold
    length = m * dx + h
    vel = st.vel.copy()
    env = environment.at(0.0, pb.parameters)
    m_new, _ = boundary.node_event(
        -1, st.pos.copy(), vel, np.zeros_like(vel), m, h, dx, -1e-3, 0.0, env
    )
    assert m_new == m - 1
    # node m-1 becomes the last node, mass (dx + h + dx)/2 = dx + h/2: its own dx and h/2 of node m
    mass_new = tether.node_mass(m_new, m_new, length - m_new * dx, dx, ms)
    assert mass_new == pytest.approx(dx + 0.5 * h, rel=1e-14)
    np.testing.assert_allclose(
        mass_new * vel[m - 1], dx * st.vel[m - 1] + 0.5 * h * st.vel[m], rtol=1e-13
    )
    np.testing.assert_array_equal(vel[: m - 1], st.vel[: m - 1])


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.parametrize("direction", [1, -1])
def test_one_step_across_the_threshold_deploys_or_winds_one_node(scheme, direction):
    """A reel at a prescribed rate, one step from the threshold: one node event, counted."""
    rate_si = 5.0 * direction
    pb = _problem(  # no target length: the reel moves at the rate
        "stationkeep",
        [f'numerics.scheme="{scheme}"', 'control.law="prescribed_rate"', f"control.rate={rate_si}"],
    )
    st = pb.state.copy()
    dx = pb.parameters.dx
    h_lo, h_hi = boundary.activation_thresholds(dx)
    dt = pb.dt
    assert isinstance(pb.law, PrescribedRate)
    step = dt * pb.law.rate  # l' of the prescribed-rate law, dimensionless
    m = st.m
    threshold = h_hi if direction > 0 else h_lo
    st.scalars[SCALARS.length] = (
        m * dx + threshold - 0.5 * step
    )  # crossed half-way through the step
    st.scalars[SCALARS.rate] = pb.law.rate
    work = Workspace.for_state(st)
    assert pb.scheme.advance(st, pb.prm, pb.ctrl, dt, 1, work)
    assert st.m == m + direction
    assert st.integers[INTEGERS.activations] == (1 if direction > 0 else 0)
    assert st.integers[INTEGERS.deactivations] == (1 if direction < 0 else 0)
    h = st.length - st.m * dx
    assert h_lo <= h < h_hi
    assert math.isfinite(st.pos[0, 0])


def test_flat_view_is_the_reshaped_array_sharing_its_memory():
    """``vector.flat`` (the in-line view the IMEX passes use instead of ``reshape(-1)``)
    gives every entry in C order, and writes through it reach the original array."""
    from numba import njit

    from tetherdyn.physics.vector import flat

    @njit
    def scale_flat(a, factor):
        f = flat(a)
        for i in range(f.size):
            f[i] *= factor
        return f

    rng = np.random.default_rng(7)
    for shape in [(5, 2), (7, 3), (1, 9), (4, 3, 2)]:
        a = rng.standard_normal(shape)
        expected = (a * 3.0).reshape(-1)
        f = scale_flat(a, 3.0)
        assert f.shape == (a.size,)
        np.testing.assert_array_equal(f, expected)
        np.testing.assert_array_equal(a.reshape(-1), expected)  # written through
        assert np.shares_memory(f, a)
