"""Symbolic checks of the model derivation in docs/model.md (sympy).

(a) Hill's equations projected on the tether axes give the corrected Eqs. (2c)+(2d), (2e).
(b) The same for the subsatellite: Eq. (3b) and the bracket of Eq. (2b).
(c) The closed form (6)-(7) solves Eq. (4) with the boundary conditions (5a), (5b).
(d) ``elastic_forces`` is minus the gradient of the discrete strain energy (including its
    dependence on Theta through the subsatellite), and ``reel_force`` is ``-dE/dl``.
(e) The reel part of Eq. (8): wound tether as a ring at r_D, and its l-derivative in Eq. (2a).
(f) Hill's Lagrangian from the expansion of gravity and centrifugal potential about R_0.
(g) The reel-out point finite differences, Eqs. (17)-(19).
(h) The numbers quoted in docs/model.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from tetherdyn.parameters import SystemParameters
from tetherdyn.physics import strain as strain_mod
from tetherdyn.physics.equilibrium import (
    equilibrium_hamiltonian_continuous,
    equilibrium_strain,
    static_elongation,
    static_elongation_bvp,
)
from tetherdyn.physics.tether import elastic_forces

t, s = sp.symbols("t s", real=True)
OM, DCA, Y_O = sp.symbols("Omega d_cos_alpha Y_O", real=True)


def _is_zero(expr: sp.Expr) -> bool:
    return sp.simplify(sp.expand(expr)) == 0


def _axes(theta: sp.Expr) -> tuple[sp.Matrix, sp.Matrix]:
    """e_x along the tether axis (libration angle theta), e_y across it."""
    return sp.Matrix([sp.cos(theta), sp.sin(theta)]), sp.Matrix([-sp.sin(theta), sp.cos(theta)])


def _hill_lhs(r: sp.Matrix) -> sp.Matrix:
    """Left-hand side of Hill's equations, (X'' - 2 Om Y' - 3 Om^2 X, Y'' + 2 Om X')."""
    x_, y_ = r
    return sp.Matrix(
        [x_.diff(t, 2) - 2 * OM * y_.diff(t) - 3 * OM**2 * x_, y_.diff(t, 2) + 2 * OM * x_.diff(t)]
    )


def _reel_out_point() -> sp.Matrix:
    """O relative to the centre of mass: (d cos alpha, any constant along-track offset)."""
    return sp.Matrix([DCA, Y_O])


# ---------------------------------------------------------------- (a), (b) projections


def test_tether_point_projection_gives_eqs_2c_2e() -> None:
    l = sp.Function("l")(t)
    th = sp.Function("Theta")(t)
    u = sp.Function("u")(s, t)
    v = sp.Function("v")(s, t)
    x = s - 1 + l
    ex, ey = _axes(th)
    lhs = _hill_lhs(_reel_out_point() + (x + u) * ex + v * ey)

    d1, d2 = (lambda f: f.diff(t)), (lambda f: f.diff(t, 2))
    eq_2c = (
        -v * d2(th)
        + d2(l)
        + d2(u)
        - (x + u) * d1(th) * (d1(th) + 2 * OM)
        - 2 * d1(v) * (d1(th) + OM)
        + 3 * OM**2 * (-DCA + v * sp.sin(th) - (x + u) * sp.cos(th)) * sp.cos(th)
    )
    eq_2e = (
        (x + u) * d2(th)
        + d2(v)
        - v * d1(th) * (d1(th) + 2 * OM)  # correction E1: Theta' (not Theta)
        + 2 * (d1(l) + d1(u)) * (d1(th) + OM)
        + 3 * OM**2 * (DCA - v * sp.sin(th) + (x + u) * sp.cos(th)) * sp.sin(th)
    )
    assert _is_zero(lhs.dot(ex) - eq_2c)
    assert _is_zero(lhs.dot(ey) - eq_2e)


def test_subsatellite_projection_gives_eq_3b_and_2b_bracket() -> None:
    l = sp.Function("l")(t)
    th = sp.Function("Theta")(t)
    u_l = sp.Function("u_L")(t)
    ex, ey = _axes(th)
    rho = l + u_l  # |OS|; v_L = 0 (Eq. 3c)
    lhs = _hill_lhs(_reel_out_point() + rho * ex)

    eq_3b = (
        l.diff(t, 2)
        + u_l.diff(t, 2)
        - rho * th.diff(t) * (th.diff(t) + 2 * OM)
        - 3 * OM**2 * (DCA + rho * sp.cos(th)) * sp.cos(th)
    )  # + eps_L / m_S = 0
    bracket_2b = (
        rho * th.diff(t, 2)
        + 2 * (l.diff(t) + u_l.diff(t)) * (th.diff(t) + OM)
        + 3 * OM**2 * (DCA + rho * sp.cos(th)) * sp.sin(th)
    )
    assert _is_zero(lhs.dot(ex) - eq_3b)
    assert _is_zero(lhs.dot(ey) - bracket_2b)


# ---------------------------------------------------------------- (c) static elongation


def _u_e_closed_form(om, dca, ms, length, x):
    """Eqs. (6)-(7) with sympy or plain floats (``math``-compatible arguments)."""
    mod = sp if isinstance(om, sp.Basic) else math
    k = mod.sqrt(3) * om
    kl = k * length
    f = (-k * dca * (k * ms * mod.cos(kl) + mod.sin(kl)) - 1) / (
        k * (k * ms * mod.sin(kl) - mod.cos(kl))
    )
    return f * mod.sin(k * x) + dca * mod.cos(k * x) - x - dca


def test_static_elongation_solves_eqs_4_5() -> None:
    om, ms, length, x = sp.symbols("Omega m_S l x", positive=True)
    u_e = _u_e_closed_form(om, DCA, ms, length, x)
    eq4 = DCA + x + u_e + u_e.diff(x, 2) / (3 * om**2)
    eq5a = u_e.subs(x, 0)
    eq5b = (DCA + length + u_e - u_e.diff(x) / (3 * om**2 * ms)).subs(x, length)
    assert _is_zero(eq4)
    assert _is_zero(eq5a)
    assert sp.simplify(sp.together(sp.expand_trig(eq5b))) == 0


@pytest.mark.parametrize("length_m", [10e3, 100e3])
def test_static_elongation_matches_code(length_m: float) -> None:
    sys = SystemParameters().dimensionless()
    length = length_m / SystemParameters().tether_length
    xs = np.linspace(0.0, length, 7)
    ref = [
        _u_e_closed_form(sys.omega, sys.d_cos_alpha, sys.subsatellite_mass, length, xi) for xi in xs
    ]
    np.testing.assert_allclose(static_elongation(length, xs, sys), ref, rtol=1e-12, atol=1e-15)
    u_bvp, du_bvp = static_elongation_bvp(length, sys)(xs)
    scale = float(np.max(np.abs(ref)))
    np.testing.assert_allclose(u_bvp, ref, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(du_bvp, equilibrium_strain(length, xs, sys), rtol=1e-6)


# ---------------------------------------------------------------- (d) discrete strain energy


def _discrete_energy(n_nodes: int, dx: float):
    """Symbolic E = sum_j W(eps_j) Delta_j of ``elastic_forces`` (large deflection, N = eps).

    Returns (E, node position symbols [(X_j, Y_j)], symbol l). Node 0 is the subsatellite,
    Theta = atan2(Y_0, X_0), the last segment joins node m = n_nodes - 1 to O (length h).
    """
    pos = [sp.symbols(f"X{j} Y{j}", real=True) for j in range(n_nodes)]
    length = sp.Symbol("l", positive=True)
    m = n_nodes - 1
    h = length - m * dx
    ex, ey = _axes(sp.atan2(pos[0][1], pos[0][0]))
    q = [ex[0] * xj + ex[1] * yj for xj, yj in pos] + [sp.Integer(0)]
    v = [ey[0] * xj + ey[1] * yj for xj, yj in pos] + [sp.Integer(0)]
    energy = sp.Integer(0)
    for j in range(m + 1):
        delta = h if j == m else dx
        eps = (q[j] - q[j + 1]) / delta - 1 + ((v[j] - v[j + 1]) / delta) ** 2 / 2
        energy += eps**2 / 2 * delta
    return energy, pos, length


def _random_configuration(rng, n_nodes: int, dx: float, h: float, theta: float):
    length = (n_nodes - 1) * dx + h
    x = length - dx * np.arange(n_nodes)
    q = x * (1.0 + 0.02) + 1e-3 * rng.standard_normal(n_nodes)
    v = 0.03 * rng.standard_normal(n_nodes)
    v[0] = 0.0
    pos = np.column_stack(
        [q * math.cos(theta) - v * math.sin(theta), q * math.sin(theta) + v * math.cos(theta)]
    )
    return pos, length


@pytest.mark.parametrize(("h_over_dx", "theta", "seed"), [(1.0, 0.0, 1), (1.37, -0.4, 2)])
def test_elastic_forces_are_minus_gradient_of_discrete_energy(
    h_over_dx: float, theta: float, seed: int
) -> None:
    n_nodes, dx = 3, 0.1
    h = h_over_dx * dx
    energy, syms, l_sym = _discrete_energy(n_nodes, dx)
    flat = [c for xy in syms for c in xy]
    grad = sp.lambdify(
        [*flat, l_sym], [sp.diff(energy, c) for c in flat] + [sp.diff(energy, l_sym)]
    )
    e_num = sp.lambdify([*flat, l_sym], energy)

    pos, length = _random_configuration(np.random.default_rng(seed), n_nodes, dx, h, theta)
    m = n_nodes - 1
    force = np.zeros((n_nodes, 2))
    eps = np.zeros(n_nodes)
    e_code, eps_o, slope_o, q_l = elastic_forces(
        pos, m, h, dx, strain_mod.LARGE_DEFLECTION, strain_mod.COMPRESSION_ALLOWED, force, eps
    )
    g = np.array(grad(*pos.ravel(), length), dtype=float)
    scale = float(np.max(np.abs(force)))
    np.testing.assert_allclose(force.ravel(), -g[:-1], rtol=0, atol=1e-10 * scale)
    assert e_code == pytest.approx(float(e_num(*pos.ravel(), length)), rel=1e-10)
    # Reel force: -dE/dl at fixed node positions, from the segment at the reel-out point.
    reel = strain_mod.reel_force(
        eps_o,
        strain_mod.half_square_sum(slope_o),
        strain_mod.LARGE_DEFLECTION,
        strain_mod.COMPRESSION_ALLOWED,
    )
    assert q_l == pytest.approx(-g[-1], rel=1e-10)
    assert reel == pytest.approx(-g[-1], rel=1e-10)
    assert eps_o == eps[m]
    # E is invariant under rotations about O: no net elastic moment (discrete Eq. 2b).
    moment = np.sum(pos[:, 0] * force[:, 1] - pos[:, 1] * force[:, 0])
    assert abs(moment) < 1e-10 * scale * length


# ---------------------------------------------------------------- (e) reel part of Eq. (8)


def _wound_integral(integrand, rd, length):
    """Integral over the wound tether, s in [0, 1 - l], of integrand(angle (l + s)/r_D).

    1/r_D = 2 n pi (the paper's assumption L = 2 n pi r_D), so the fastened end is at
    angle 1/r_D = 0 (mod 2 pi) from PO.
    """
    n = sp.Symbol("n", integer=True, positive=True)
    phi = sp.Symbol("phi", real=True)
    result = rd * sp.integrate(integrand(phi), (phi, length / rd, 2 * sp.pi * n))
    return sp.simplify(result.subs(n, 1 / (2 * sp.pi * rd)))


def test_reel_terms_of_eq_8_and_eq_2a() -> None:
    om, rd, length = sp.symbols("Omega r_D l", positive=True)

    def gravity(phi):  # -(3/2) Omega^2 X^2 with X = d cos(alpha) + r_D sin(phi)
        return -sp.Rational(3, 2) * om**2 * (DCA + rd * sp.sin(phi)) ** 2

    eq8 = (
        -sp.Rational(3, 2) * (1 - length) * DCA**2 * om**2
        - sp.Rational(3, 4) * (1 - length) * rd**2 * om**2
        + 3 * rd**2 * om**2 * DCA * (1 - sp.cos(length / rd))
        - sp.Rational(3, 8) * rd**3 * om**2 * sp.sin(2 * length / rd)
    )
    # Potential part of Eq. (8) for the wound tether (thin ring at r_D, correction E13); the
    # kinetic part is (1/2)(1 - l) l'^2 since every wound point moves at l'.
    assert _is_zero(sp.expand_trig(_wound_integral(gravity, rd, length) - eq8))
    # Eq. (2a): the l-derivative of the r_D terms of Eq. (8) ...
    r_terms = eq8 + sp.Rational(3, 2) * (1 - length) * DCA**2 * om**2
    eq2a = 3 * rd * om**2 * sp.sin(length / rd) * (DCA + rd * sp.sin(length / rd) / 2)
    assert _is_zero(sp.expand_trig(sp.diff(r_terms, length) - eq2a))
    # ... is minus the gravity force on the wound material (fixed material set: d/dl of the
    # integrand at fixed s is (1/r_D) d/dphi), while d/dl of the whole (1 - l) term,
    # (3/2) Omega^2 (d cos alpha)^2, is cancelled by the deployed tether's boundary term.
    material = _wound_integral(lambda phi: sp.diff(gravity(phi), phi) / rd, rd, length)
    assert _is_zero(sp.expand_trig(material - eq2a))


# ---------------------------------------------------------------- (f) Hill's Lagrangian


def test_hill_lagrangian_from_expansion() -> None:
    om, r0, small = sp.symbols("Omega R_0 epsilon", positive=True)
    x_, y_ = sp.Function("X")(t), sp.Function("Y")(t)
    xs, ys = small * x_, small * y_
    mu = om**2 * r0**3
    vel_in = sp.Matrix([xs.diff(t) - om * ys, ys.diff(t) + om * (r0 + xs)])
    lag = vel_in.dot(vel_in) / 2 + mu / sp.sqrt((r0 + xs) ** 2 + ys**2)
    series = sp.series(lag, small, 0, 3).removeO()
    assert _is_zero(series.coeff(small, 1) - om * r0 * y_.diff(t))  # total derivative only
    hill = (x_.diff(t) ** 2 + y_.diff(t) ** 2) / 2 + om * (x_ * y_.diff(t) - y_ * x_.diff(t))
    hill += sp.Rational(3, 2) * om**2 * x_**2
    assert _is_zero(series.coeff(small, 2) - hill)
    assert _is_zero(series.coeff(small, 0) - sp.Rational(3, 2) * om**2 * r0**2)


# ---------------------------------------------------------------- (g) Eqs. (17)-(19)


def test_reel_out_point_differences() -> None:
    z, h, dx = sp.symbols("z h delta_x", positive=True)
    u2, u3 = sp.symbols("u2:4")

    def eq17(a1, a2):
        return (dx - h) / (h * dx) * a1 + h / (dx * (dx + h)) * a2

    def eq18(a2, a3):
        return 2 * h / (h + dx) * a2 - h / (h + 2 * dx) * a3

    def eq19(a2, a3):
        return (2 * dx - h) / (dx * (dx + h)) * a2 - (dx - h) / (dx * (2 * dx + h)) * a3

    assert _is_zero(eq19(u2, u3) - eq17(eq18(u2, u3), u2))
    # Exact for quadratics vanishing at O (z = 0, Eq. 3a); node 1 at z = h, 2 and 3 beyond.
    c0, c1 = sp.symbols("c0 c1")
    poly = z * (c0 + c1 * z)
    at = [poly.subs(z, h + k * dx) for k in range(3)]
    exact = poly.diff(z).subs(z, h)
    assert _is_zero(eq17(at[0], at[1]) - exact)
    assert _is_zero(eq18(at[1], at[2]) - at[0])
    assert _is_zero(eq19(at[1], at[2]) - exact)


# ---------------------------------------------------------------- (h) numbers of the doc


def test_numbers_quoted_in_model_doc() -> None:
    p = SystemParameters()
    sc, sys = p.scaling, p.dimensionless()
    assert sys.omega == pytest.approx(0.022455, abs=5e-7)
    assert sys.subsatellite_mass == pytest.approx(0.81659, abs=5e-6)
    assert sys.drum_mass == pytest.approx(2.4498, abs=5e-5)
    assert 250.0 / sc.length == pytest.approx(1 / 520, rel=1e-12)
    assert 0.0365 / sc.time == pytest.approx(0.0019180, abs=5e-8)
    assert 0.0365 / sc.time * 520 == pytest.approx(0.99737, abs=5e-6)
    for length_m, u_l in [(10e3, 0.9808), (100e3, 125.03)]:
        length = length_m / sc.length
        assert static_elongation(length, length, sys) * sc.length == pytest.approx(u_l, rel=1e-4)
    length = 10e3 / sc.length
    ea = p.axial_stiffness
    eps_mid = float(equilibrium_strain(length, length / 2, sys))
    assert eps_mid * ea == pytest.approx(21.639, abs=5e-4)
    assert float(equilibrium_strain(length, 0.0, sys)) * ea == pytest.approx(21.886, abs=5e-4)
    assert float(equilibrium_strain(length, length, sys)) * ea == pytest.approx(20.901, abs=5e-4)
    base = math.pi * math.sqrt(eps_mid) / (length * sys.omega)  # uniform string, fixed ends
    assert base == pytest.approx(18.0458, abs=5e-5)
    assert [round(n * base, 3) for n in range(2, 6)] == [36.092, 54.137, 72.183, 90.229]
    # dH_e/dl = -eps_e(O) - eps_e(O)^2/2 - (3/2) Omega^2 (d cos alpha)^2 (Eq. 13 discussion)
    d_l = 1e-6
    dhe = (
        equilibrium_hamiltonian_continuous(length + d_l, sys)
        - equilibrium_hamiltonian_continuous(length - d_l, sys)
    ) / (2 * d_l)
    e0 = float(equilibrium_strain(length, 0.0, sys))
    expected = -e0 - e0**2 / 2 - 1.5 * sys.omega**2 * sys.d_cos_alpha**2
    assert dhe == pytest.approx(expected, rel=1e-7)
