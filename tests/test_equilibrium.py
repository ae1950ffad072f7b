"""Static equilibrium, Eqs. (4)-(7): closed form, numerical BVP, discrete equilibrium.

* The closed form (6)-(7) and a numerical solution of the boundary-value problem (4)-(5)
  agree to 1e-6 (relative) at several lengths and positions.  Two numerical solutions
  are used: the package's dimensionless ``static_elongation_bvp`` and one written here
  from the SI statement of the problem (tether element and subsatellite force balance),
  so the check also covers the nondimensionalization.
* The paper's quoted stretches: about 1 m at 10 km and 125 m at 100 km (Sec. II).
* Tensions are positive and larger at the reel-out point than at the subsatellite; the
  subsatellite tension is the gravity-gradient pull on m_S (BC 5b), the reel-out tension
  that plus the pull on the whole deployed tether (force balance).
* The lumped-mass discrete equilibrium converges to the closed form as dx^2.
* A run started from the discrete equilibrium stays there.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_bvp

from conftest import fitted_order
from tetherdyn.analysis import equilibrium_tension_n, static_elongation_m
from tetherdyn.numerics.mesh import last_deployed_node
from tetherdyn.parameters import SystemParameters
from tetherdyn.physics.equilibrium import (
    discrete_equilibrium,
    equilibrium_strain,
    static_elongation,
    static_elongation_bvp,
)

P = SystemParameters()
LENGTHS_KM = [1.0, 10.0, 50.0, 100.0, 129.0]
FRACTIONS = np.array([0.05, 0.25, 0.5, 0.75, 1.0])  # x / l (x = 0 is the fixed end, u = 0)


def _si_bvp(length: float):
    """u_e(x) in m from Eq. (4)-(5) in SI units, solved by scipy on xi = x / l in [0, 1].

    Element:      E A u'' + 3 Omega^2 rho (d cos(alpha) + x + u) = 0
    Reel-out:     u(0) = 0
    Subsatellite: E A u'(l) = 3 Omega^2 m_S (d cos(alpha) + l + u(l))
    """
    ea, rho, ms = P.axial_stiffness, P.linear_density, P.subsatellite_mass
    om2 = P.orbit_rate**2
    dca = P.drum_offset * math.cos(P.drum_angle)

    def rhs(xi, y):  # y = (u, du/dxi)
        return np.vstack([y[1], -3 * om2 * rho * length**2 / ea * (dca + length * xi + y[0])])

    def bc(ya, yb):
        return np.array([ya[0], yb[1] - length * 3 * om2 * ms / ea * (dca + length + yb[0])])

    xi = np.linspace(0.0, 1.0, 101)
    sol = solve_bvp(rhs, bc, xi, np.zeros((2, xi.size)), tol=1e-10, max_nodes=100000)
    assert sol.success, sol.message
    return lambda x: sol.sol(np.asarray(x) / length)[0]


@pytest.mark.parametrize("length_km", LENGTHS_KM)
def test_closed_form_matches_package_bvp(length_km):
    sys = P.dimensionless()
    l = length_km * 1e3 / P.tether_length
    x = FRACTIONS * l
    closed = static_elongation(l, x, sys)
    closed_strain = equilibrium_strain(l, x, sys)
    numeric, numeric_strain = static_elongation_bvp(l, sys)(x)
    np.testing.assert_allclose(numeric, closed, rtol=1e-6, atol=0)
    np.testing.assert_allclose(numeric_strain, closed_strain, rtol=1e-6, atol=0)


@pytest.mark.parametrize("length_km", LENGTHS_KM)
def test_closed_form_si_matches_independent_si_bvp(length_km):
    length = length_km * 1e3
    x = FRACTIONS * length
    closed = static_elongation_m(P, length, x)
    np.testing.assert_allclose(_si_bvp(length)(x), closed, rtol=1e-6, atol=0)
    # the default x is the subsatellite
    assert static_elongation_m(P, length) == pytest.approx(closed[-1], rel=1e-12)


@pytest.mark.parametrize(("length_km", "low", "high"), [(10.0, 0.9, 1.1), (100.0, 122.0, 128.0)])
def test_paper_stretch_at_subsatellite(length_km, low, high):
    """Sec. II: 'approximately 1 m for l = 10 km and 125 m for l = 100 km'."""
    assert low <= static_elongation_m(P, length_km * 1e3) <= high


@pytest.mark.parametrize("length_km", LENGTHS_KM)
def test_tensions_positive_and_force_balance(length_km):
    length = length_km * 1e3
    om2 = P.orbit_rate**2
    dca = P.drum_offset * math.cos(P.drum_angle)
    x = np.linspace(0.0, length, 41)
    tension = equilibrium_tension_n(P, length, x)
    assert np.all(tension > 0)
    # tension falls monotonically from the reel-out point to the subsatellite
    assert np.all(np.diff(tension) < 0)
    t_reel, t_sub = tension[0], tension[-1]
    assert t_reel > t_sub
    u = lambda s: float(static_elongation_m(P, length, s))  # noqa: E731
    # BC (5b): the subsatellite hangs on the tether in the gravity gradient
    pull_sub = 3 * om2 * P.subsatellite_mass * (dca + length + u(length))
    assert t_sub == pytest.approx(pull_sub, rel=1e-9)
    # the whole deployed tether: reel-out tension = subsatellite pull + pull on the tether
    pull_tether, _ = quad(
        lambda s: 3 * om2 * P.linear_density * (dca + s + u(s)), 0.0, length, epsrel=1e-12
    )
    assert t_reel == pytest.approx(pull_sub + pull_tether, rel=1e-9)


def _discrete_error(length_m: float, dx_m: float) -> float:
    """Max over nodes of |u_discrete - u_e(Eq. 6)|, m."""
    sys = P.dimensionless()
    L = P.tether_length
    l, dx = length_m / L, dx_m / L
    m = last_deployed_node(l, dx)
    q = discrete_equilibrium(l, m, dx, sys)
    x = l - dx * np.arange(m + 1)
    return float(np.max(np.abs(q - x - static_elongation(l, x, sys)))) * L


# 10.3 km and 37.7 km are not multiples of dx: the reel-out segment h = l - m dx is longer
# than dx (the non-uniform mesh next to the reel-out point).
@pytest.mark.parametrize("length_m", [10e3, 100e3, 10.3e3, 37.7e3])
def test_discrete_equilibrium_converges_as_dx_squared(length_m):
    dxs = [1000.0, 500.0, 250.0, 125.0]
    errors = [_discrete_error(length_m, dx) for dx in dxs]
    assert fitted_order(dxs, errors) == pytest.approx(2.0, abs=0.1)
    # at the paper's dx the discrete equilibrium is within 0.1 mm (10 km) of Eq. (6)
    assert errors[2] < 1e-4 * max(1.0, length_m / 10e3)


@pytest.mark.parametrize("length", ["10km", "100km"])
def test_discrete_equilibrium_stays_put(run, length):
    """From u = u_e (discrete), v = 0, Theta = 0: one simulated hour without motion."""
    r = run(
        {
            "initial.length": length,
            "initial.u_factor": 1.0,
            "initial.v_amplitude": 0.0,
            "initial.libration_deg": 0.0,
            "run.duration": 3600.0,
        }
    )
    s = r.series
    assert r.time[-1] == pytest.approx(3600.0, abs=0.05)
    drift = np.max(np.abs(s["elastic_u_subsatellite"]))
    assert drift < 1e-3  # m; measured 3.0e-9 m at 10 km (docs/validation_equilibrium_energy.md)
    assert np.max(np.abs(s["libration"])) < 1e-9
    assert np.nanmax(np.abs(r.snapshot_v)) < 1e-6
    # the equilibrium tensions are held, positive, and larger at the reel-out point
    assert np.all(s["tension_subsatellite"] > 0)
    assert np.all(s["tension_reelout"] > s["tension_subsatellite"])
    length_m = float(r.series["length"][0])
    t_reel = float(equilibrium_tension_n(P, length_m, 0.0))
    assert np.all(s["strain_min"] > 0)
    # The recorded reel-out tension is the strain of the first segment, i.e. the tension at
    # h/2 from O; dT/dx = -3 Omega^2 rho (d cos(alpha) + x + u) is tiny there (d cos(alpha)
    # = 6 m), so it matches Eq. (6)-(7) to O(dx^2): measured 7e-7 (10 km), 3e-8 (100 km).
    np.testing.assert_allclose(s["tension_reelout"], t_reel, rtol=1e-5)
