"""Transverse frequencies at stationkeeping, 10 km (Table 2, Sec. IV; docs/model.md, correction E10).

Every assertion compares against physics derived independently of the code under test:
the fixed-fixed string, the rigid pendulum in the Hill frame, the dispersion of a
lumped-mass string, a shooting solution of the continuum boundary-value problem and
central differences of the elastic forces.  The sparse eigensolver (shift-invert Arnoldi,
linear cost in the node count) is checked against the dense companion-form solve on
small meshes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from tetherdyn import SystemParameters
from tetherdyn.modal import (
    PAPER_TABLE2_ANALYSIS,
    PAPER_TABLE2_NUMERICAL,
    format_table2_markdown,
    probe_nodes,
    transverse_mode_table,
    transverse_spectrum,
)
from tetherdyn.physics.equilibrium import discrete_equilibrium, static_elongation_bvp
from tetherdyn.physics.modes import (
    _sparse_spectrum,
    continuum_modes,
    finite_difference_stiffness,
    linear_model,
    linearized_modes,
    uniform_string_frequencies,
)

LENGTH_M = 10e3
DX_M = 250.0
COUNT = 5


@pytest.fixture(scope="module")
def params() -> SystemParameters:
    return SystemParameters()


@pytest.fixture(scope="module")
def dimensionless(params):
    s = params.scaling
    return params.dimensionless(), LENGTH_M / s.length, DX_M / s.length


@pytest.fixture(scope="module")
def table(params):
    return transverse_mode_table(params, LENGTH_M, COUNT, DX_M)


def _column(table, key: str) -> np.ndarray:
    return np.array([r[key] for r in table.rows])


def test_uniform_string_is_the_papers_analysis(dimensionless):
    sys, l, _ = dimensionless
    f = uniform_string_frequencies(l, COUNT, sys)
    n = np.arange(1, COUNT + 1)
    np.testing.assert_allclose(f, 18.0458 * n, rtol=1e-4)
    np.testing.assert_allclose(f, PAPER_TABLE2_ANALYSIS, rtol=1e-4)
    # independent: the midpoint tension from the numerical BVP solution of Eqs. (4)-(5)
    tension = float(static_elongation_bvp(l, sys)(0.5 * l)[1])
    np.testing.assert_allclose(f, n * math.pi * math.sqrt(tension) / l / sys.omega, rtol=1e-8)


def test_analytic_stiffness_matches_finite_differences(dimensionless):
    sys, l, dx = dimensionless
    model = linear_model(l, dx, sys)
    k = model.stiffness.toarray()
    np.testing.assert_allclose(k, k.T, atol=1e-12 * np.abs(k).max())
    fd = finite_difference_stiffness(l, dx, sys, step=1e-8)
    for block in (np.s_[0::2, 0::2], np.s_[1::2, 1::2]):
        err = np.abs(fd[block] - k[block]).max() / np.abs(k[block]).max()
        assert err < 1e-6
    # the X-Y blocks vanish (K couples them only through higher-order terms)
    assert np.abs(fd[0::2, 1::2]).max() < 1e-6 * np.abs(k[1::2, 1::2]).max()
    # equilibrium: the tensions are the cumulative gravity-gradient load and equal the strain
    q = discrete_equilibrium(l, model.m, dx, sys)
    delta = np.append(np.full(model.m, dx), model.h)
    np.testing.assert_allclose(model.tension, (q - np.append(q[1:], 0.0)) / delta - 1.0, rtol=1e-5)


def test_libration_is_the_hill_pendulum(dimensionless):
    sys, l, dx = dimensionless
    modes = linearized_modes(l, dx, sys, COUNT)
    assert modes.max_growth < 1e-8  # conservative: no growing modes
    assert abs(modes.libration / math.sqrt(3.0) - 1.0) < 0.02
    # rigid pendulum about O in the gravity gradient: w^2 = 3 W^2 sum m (d cos a + Q) Q / sum m Q^2
    model = linear_model(l, dx, sys)
    q, mass = model.q, model.masses
    rigid = math.sqrt(3.0 * np.sum(mass * (sys.d_cos_alpha + q) * q) / np.sum(mass * q * q))
    assert abs(modes.libration / rigid - 1.0) < 2e-4


def test_simulated_frequencies_match_the_eigenvalues(table):
    sim = _column(table, "simulated")
    mesh = _column(table, "eigenvalue_mesh")
    cont = _column(table, "eigenvalue_continuum")
    print("\n" + format_table2_markdown(table))
    np.testing.assert_array_less(np.abs(sim / mesh - 1.0), 0.005)
    np.testing.assert_array_less(np.abs(sim / cont - 1.0), 0.01)
    # every probe alone gives the same frequencies (no probe sits at a node)
    spec = table.spectrum
    np.testing.assert_allclose(
        spec.per_probe, np.broadcast_to(sim, spec.per_probe.shape), rtol=1e-5
    )
    assert spec.bin_width < 0.01 * sim[0]
    assert abs(spec.courant - 0.9974) < 1e-12
    assert abs(spec.dt_s - 0.0365) < 1e-4  # docs/model.md, correction E9


def test_free_end_raises_mode_one(table, dimensionless):
    """Correction E10: the subsatellite end moves; mode 1 sits above the fixed-fixed string."""
    sys, l, _ = dimensionless
    cont = _column(table, "eigenvalue_continuum")
    string = _column(table, "uniform_string")
    rise = cont[0] / string[0] - 1.0
    assert 0.003 < rise < 0.02
    # a heavy free end alone: tan(kl) = 1 / (m_S k) gives kl = pi (1 + mu / pi^2), mu = l / m_S
    mu = l / sys.subsatellite_mass
    assert rise < mu / math.pi**2  # the tension, lower towards the subsatellite, takes some back
    # the free-end effect falls off like 1/n^2
    np.testing.assert_array_less(np.abs(cont[1:] / string[1:] - 1.0), rise)


def test_mesh_dispersion_is_that_of_a_lumped_string(table, dimensionless):
    _, l, dx = dimensionless
    mesh = _column(table, "eigenvalue_mesh")
    cont = _column(table, "eigenvalue_continuum")
    dispersion = mesh / cont - 1.0
    print("\nmesh dispersion (250 m), %:", np.array2string(100 * dispersion, precision=3))
    np.testing.assert_array_less(np.abs(dispersion), 0.01)
    # lumped-mass string: w_h / w = sin(k dx / 2) / (k dx / 2), k = n pi / l
    half = np.arange(1, COUNT + 1) * math.pi * dx / (2.0 * l)
    np.testing.assert_allclose(dispersion, np.sin(half) / half - 1.0, rtol=0.05)


def test_continuum_limit_matches_the_boundary_value_problem(table, dimensionless):
    """Shoot (N_e Y')' + w^2 Y = 0, Y(0) = 0, N_e(l) Y'(l) = w^2 m_S Y(l) (no Coriolis)."""
    sys, l, _ = dimensionless
    om = sys.omega

    grid = np.linspace(0.0, l, 2001)
    eps = static_elongation_bvp(l, sys)(grid)[1]  # N_e = u_e', independent of Eqs. (6)-(7)

    def tension(x):
        return float(np.interp(x, grid, eps))

    def residual(w_over_omega: float) -> float:
        w2 = (w_over_omega * om) ** 2
        sol = solve_ivp(
            lambda x, y: [y[1] / tension(x), -w2 * y[0]],
            (0.0, l),
            [0.0, 1.0],
            rtol=1e-11,
            atol=1e-14,
        )
        y, p = sol.y[:, -1]
        return p - w2 * sys.subsatellite_mass * y

    cont = _column(table, "eigenvalue_continuum")
    error = _column(table, "continuum_error")
    for f, e in zip(cont, error, strict=True):
        root = brentq(residual, f * 0.99, f * 1.01, xtol=1e-10)
        assert abs(f / root - 1.0) < 1e-5
        assert e < 1e-5 * f  # the Richardson error estimate is small, too
    root = brentq(residual, 1.5, 2.0, xtol=1e-10)
    assert abs(table.libration_continuum / root - 1.0) < 1e-3  # Coriolis coupling aside


@pytest.mark.parametrize("length_m", [LENGTH_M, 50e3])
def test_mesh_convergence_is_second_order(params, length_m):
    sys = params.dimensionless()
    s = params.scaling
    cont = continuum_modes(length_m / s.length, sys, COUNT, DX_M / s.length, levels=3)
    np.testing.assert_allclose(cont.observed_order, 2.0, atol=0.05)


@pytest.mark.parametrize(("dx_m", "count"), [(250.0, COUNT), (125.0, 12)])
def test_sparse_solver_matches_the_dense_reference(dimensionless, dx_m, count):
    """Shift-invert Arnoldi against the dense companion-form eigenvalues, to 1e-9.

    With 12 string modes at 10 km the first longitudinal mode (about 175 Omega) falls
    between string modes 9 and 10: the sparse solver must find it and skip it.
    """
    sys, l, _ = dimensionless
    dx = dx_m / (LENGTH_M / l)
    sparse = linearized_modes(l, dx, sys, count)
    dense = linearized_modes(l, dx, sys, count, method="dense")
    assert (sparse.method, dense.method) == ("sparse", "dense")
    np.testing.assert_allclose(sparse.transverse, dense.transverse, rtol=1e-9)
    assert abs(sparse.libration / dense.libration - 1.0) < 1e-9
    # the sparse solver returns the lowest modes, every one of them, longitudinal included
    k = sparse.frequencies.size
    assert count + 1 < k < dense.frequencies.size
    np.testing.assert_allclose(sparse.frequencies, dense.frequencies[:k], rtol=1e-9)
    np.testing.assert_array_equal(
        sparse.transverse_fraction > 0.5, dense.transverse_fraction[:k] > 0.5
    )
    np.testing.assert_allclose(sparse.transverse_fraction, dense.transverse_fraction[:k], atol=1e-9)
    assert sparse.max_growth < 1e-8
    if count > 9:
        longitudinal = sparse.frequencies[sparse.transverse_fraction < 0.5]
        assert longitudinal.size == 1 and 170.0 < longitudinal[0] < 180.0


def test_sparse_solver_enlarges_its_subspace_past_longitudinal_modes(dimensionless):
    """Asked for too few modes, the solver widens the search until enough are transverse."""
    sys, l, _ = dimensionless
    dx = 125.0 / (LENGTH_M / l)
    model = linear_model(l, dx, sys)
    spectrum = _sparse_spectrum(model, 2, 13)
    assert spectrum is not None
    lam, r = spectrum
    dense = linearized_modes(l, dx, sys, 12, method="dense")
    omega = lam.imag / sys.omega
    assert omega.size >= 14  # 13 transverse and the longitudinal one among them
    np.testing.assert_allclose(omega, dense.frequencies[: omega.size], rtol=1e-9)
    assert r.shape == (2 * (model.m + 1), omega.size)


def test_sparse_continuum_matches_the_dense_reference(dimensionless):
    sys, l, _ = dimensionless
    dx0 = 1000.0 / (LENGTH_M / l)  # 10, 20 and 40 nodes: the dense solve is instant
    sparse = continuum_modes(l, sys, COUNT, dx0, levels=3)
    dense = continuum_modes(l, sys, COUNT, dx0, levels=3, method="dense")
    np.testing.assert_allclose(sparse.level_transverse, dense.level_transverse, rtol=1e-9)
    np.testing.assert_allclose(sparse.transverse, dense.transverse, rtol=1e-9)
    assert abs(sparse.libration / dense.libration - 1.0) < 1e-9


def test_linear_model_is_sparse(dimensionless):
    """K, M and G have O(n) nonzeros: band plus the Y0 row and column (the axis angle)."""
    sys, l, dx = dimensionless
    for refine in (1, 2, 4):
        model = linear_model(l, dx / refine, sys)
        n = model.m + 1
        k = model.stiffness
        # X: tridiagonal (3n - 2); Y1..Ym: tridiagonal (3m - 2); Y0 row, column, diagonal
        assert k.nnz == (3 * n - 2) + (3 * model.m - 2) + 2 * model.m + 1
        assert model.mass.nnz == 2 * n and model.gyroscopic.nnz == 2 * n
        y0 = k.toarray()[1, 3::2]
        assert np.all(y0 != 0.0)  # every node feels the subsatellite's Y through Theta
        assert np.all(k.toarray()[1, 2::2] == 0.0)  # but no X (K does not couple X and Y)


def test_small_mesh_falls_back_to_the_dense_solve(dimensionless):
    sys, l, _ = dimensionless
    scale = LENGTH_M / l
    tiny = linearized_modes(l, 5000.0 / scale, sys, 1)  # 2 nodes: too small for ARPACK
    assert tiny.method == "dense"
    # 5 nodes: 5 transverse modes, the libration and 4 string modes
    dx = 2000.0 / scale
    every = linearized_modes(l, dx, sys, 4)
    np.testing.assert_allclose(
        every.transverse, linearized_modes(l, dx, sys, 4, method="dense").transverse, rtol=1e-9
    )
    with pytest.raises(ValueError, match="only 4 string modes, 5 asked"):
        linearized_modes(l, dx, sys, 5)
    with pytest.raises(ValueError, match="method"):
        linearized_modes(l, dx, sys, 2, method="qr")


def test_probes_avoid_modal_nodes(dimensionless):
    _, l, dx = dimensionless
    m = round(l / dx) - 1
    probes = probe_nodes(m, l, dx, COUNT)
    x = l - probes * dx
    assert probes.size >= 2
    assert np.all(np.abs(x / l - 0.5) > 0.05)
    n = np.arange(1, COUNT + 1)[:, None]
    assert np.abs(np.sin(n * math.pi * x / l)).min() > 0.3


def test_midpoint_probe_misses_mode_two(params):
    """The paper's 15 % on mode 2: the midpoint is (nearly) a node of modes 2 and 4."""
    spec = transverse_spectrum(
        params, LENGTH_M, COUNT, DX_M, duration_s=6 * 3600.0, probes_x_m=[5000.0, 1500.0]
    )
    t = spec.times_s
    amplitude = np.zeros((2, COUNT))
    for n, f in enumerate(spec.per_probe[1]):
        w = f * params.orbit_rate
        basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
        for p in range(2):
            c, *_ = np.linalg.lstsq(basis, spec.v_m[:, p], rcond=None)
            amplitude[p, n] = math.hypot(c[0], c[1])
    # off the midpoint every mode shows with a sizeable fraction of its 0.1 m
    assert amplitude[1].min() > 0.02
    # at the midpoint modes 2 and 4 are two orders of magnitude weaker than 1, 3 and 5
    assert amplitude[0, 1] < 0.01 * amplitude[0, [0, 2, 4]].min()
    assert amplitude[0, 3] < 0.1 * amplitude[0, [0, 2, 4]].min()


def test_markdown_table_has_the_papers_columns(table):
    text = format_table2_markdown(table)
    assert len([line for line in text.splitlines() if line.startswith("| ")]) == COUNT + 1
    for value in (*PAPER_TABLE2_NUMERICAL, *PAPER_TABLE2_ANALYSIS):
        assert f"{value:.3f}" in text
    assert "Libration" in text
