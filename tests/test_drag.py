"""Atmospheric drag in the simulation (``[orbit]``, ``[environment]``; src/tetherdyn/forces/drag.py).

* energy balance: H(t) - H(0) = force_work (the drag work) at stationkeeping, and
  H_hat(t) - H_hat(0) + reel_work - energy_inflow = force_work while deploying, both
  schemes; the residual falls at least as dt^2 (the order is measured);
* the multirate kick of the non-conservative terms in both schemes: the series converge as
  the square of its interval, the balance closes at every interval; the IMEX probe run
  against the explicit one;
* drag and the Lorentz force together: each term's work recorded apart (``drag_work``,
  ``lorentz_work``, their sum ``force_work``), each the integral of its own power;
* the static libration angle of a stationkept tether in a uniform atmosphere against the
  rigid balance of the gravity-gradient and drag torques (derived below), both deployment
  directions;
* the NRLMSIS density the term reads (its parameter vector, its compiled lookup, at the
  nodes' altitudes) against direct pymsis calls at the nodes' exact geodetic coordinates;
* refusals through the CLI: space weather out of range, an epoch outside NRLMSIS, the
  replaced ``system.orbit_radius``, an orbit above the NRLMSIS range (exit 2, one line).

The IMEX cases compile a kernel variant of their own (about 2 min cold): marked slow.
"""

from __future__ import annotations

import contextlib
import itertools
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from tetherdyn.cli import app
from tetherdyn.config import load_scenario
from tetherdyn.environment.atmosphere import msis_density
from tetherdyn.environment.constants import EARTH_ROTATION_RATE
from tetherdyn.environment.earth import ecef_to_geodetic, eci_to_ecef, gmst
from tetherdyn.environment.orbit import kepler_orbit
from tetherdyn.forces.drag import Drag, drag, drag_state
from tetherdyn.physics.force_terms import F_FORCE, F_JACOBIAN, F_POWER
from tetherdyn.simulate import Problem, simulate

IMEX = pytest.param("imex", marks=pytest.mark.slow)
SCHEMES = ["explicit", IMEX]

#: stationkeeping at 10 km on 10 nodes, 5 deg of libration, a large subsatellite (100 m^2)
#: so that the drag takes about as much energy as the libration holds
STATION = [
    "numerics.dx=1000",
    "run.duration=1200",
    'environment.atmosphere="exponential"',
    "environment.subsatellite_area=100",
]


def _libration_energy(sc) -> float:
    """(3/2) Omega^2 S_2 sin^2 Theta_0 (J): the energy of the initial libration, the
    energy scale of the motion (S_2 = m_S l^2 + rho_T l^3 / 3)."""
    s, ini = sc.system, sc.initial
    l = ini.length
    s2 = s.subsatellite_mass * l**2 + s.linear_density * l**3 / 3.0
    return 1.5 * s.orbit_rate**2 * s2 * math.sin(math.radians(ini.libration_deg)) ** 2


def _station(scheme: str, *over: str):
    return load_scenario("stationkeep", [*STATION, f'numerics.scheme="{scheme}"', *over])


# --------------------------------------------------------------------------------------
# energy balance
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", SCHEMES)
def test_energy_balance_at_stationkeeping(scheme):
    """H(t) - H(0) = force_work (= drag_work) within 1e-5 of the libration energy.

    Measured (1200 s, dx = 1000 m): the drag's work reaches 867 J (E = 818 J); the residual is
    3.8e-4 J explicit (its own energy error: 3.7e-4 J without drag) and 1.6e-3 J IMEX at
    dt = 1 s (k = 5; 1.5e-3 J with the drag implicit at every step, 5.5e-4 J without drag).
    """
    over = ["numerics.dt=1"] if scheme == "imex" else []
    sc = _station(scheme, *over)
    r = simulate(sc)
    assert r.status == "completed"
    energy = _libration_energy(sc)
    h, work = r["hamiltonian"], r["force_work"]
    assert np.array_equal(r["drag_work"], work)  # drag is the only non-conservative term
    # the drag (nearly constant, against the orbital velocity) swings the tether and does
    # work back and forth, as much as the libration holds
    assert np.max(np.abs(work)) > 0.5 * energy
    residual = np.max(np.abs(h - h[0] - work))
    assert residual <= 1e-5 * energy, residual / energy


@pytest.mark.parametrize("scheme", SCHEMES)
def test_energy_balance_while_deploying(scheme):
    """H_hat(t) - H_hat(0) + reel_work - energy_inflow = force_work while the reel pays out
    at 10 m/s, 600 s from 10 km on dx = 250 m.  The energy scale of a deployment is
    |reel_work| (1.35e5 J here): the residual is within 1e-5 of it (the moving boundary's own
    residual, docs/validation_deploy_retrieve.md), and within 1e-6 of it of the residual of
    the same run without drag; the drag's work (1723 J, 1.3e-2 of the scale) is accounted.

    Measured: explicit 0.689 J with drag, 0.693 J without; their difference 0.118, 0.032,
    0.0050 J at dx = 1000, 500, 250 m (the moving boundary's discretization, which the drag
    moves a little by changing the motion).  IMEX at dt = 0.25 s: 0.740 and 0.784 J, the
    difference 0.157, 0.073, 0.044, 0.036 J at dx = 1000 to 125 m (a floor of 2e-5 of the
    drag's work; at dt = 1 s the IMEX's own residual is 6.0 J, 4.4e-5 of the scale)."""
    over = [
        "numerics.dx=250",
        "run.duration=600",
        'control.law="prescribed_rate"',
        "control.rate=10",
        "initial.length_rate=10",
        "initial.libration_deg=5",
        "environment.subsatellite_area=100",
        f'numerics.scheme="{scheme}"',
        *(["numerics.dt=0.25"] if scheme == "imex" else []),
    ]

    def residual(atmosphere: str):
        r = simulate(load_scenario("deploy", [*over, f'environment.atmosphere="{atmosphere}"']))
        assert r.status == "completed"
        s = r.series
        h = s["modified_hamiltonian"]
        return (h - h[0]) + s["reel_work"] - s["energy_inflow"] - s["force_work"], r

    with_drag, r = residual("exponential")
    without, _ = residual("none")
    sc = r.scenario
    travel = 10.0 * (r.time[-1] - r.time[0])
    assert r["length"][-1] == pytest.approx(sc.initial.length + travel, rel=1e-9)
    scale = abs(r["reel_work"][-1])
    assert abs(r["force_work"][-1]) > 1e-3 * scale  # work the balance has to account for
    assert np.max(np.abs(with_drag)) <= 1e-5 * scale
    err = np.max(np.abs(with_drag - without))
    assert err <= 1e-6 * scale, err / scale


@pytest.mark.slow
def test_energy_residual_falls_at_least_as_dt_squared():
    """The IMEX residual of the balance against the step: measured 0.22, 0.019, 1.6e-3 J at
    dt = 4, 2, 1 s (the multirate kick's default k = 1, 2, 5; orders 3.5 and 3.6; with the
    drag implicit at every step 0.22, 0.019, 1.5e-3 J; the rounding floor of H is about
    6e-5 J); the
    explicit residual 3.8e-4 and 1.1e-4 J at dt = 0.146, 0.073 s (order 1.7: its own
    energy error, near the floor)."""
    errors = []
    for dt in (4.0, 2.0, 1.0):
        r = simulate(_station("imex", f"numerics.dt={dt}"))
        h, work = r["hamiltonian"], r["force_work"]
        errors.append(np.max(np.abs(h - h[0] - work)))
    orders = [math.log2(a / b) for a, b in itertools.pairwise(errors)]
    assert min(orders) >= 1.8, (errors, orders)


def test_multirate_kick_converges_as_its_interval_squared():
    """The explicit scheme's multirate kick (the drag evaluated every k-th step, applied
    as an impulse of k dt split over the two adjacent half kicks): a symmetric
    composition, so the series differ from the every-step run (k = 1) by O((k dt)^2), and
    the energy balance closes at every k.  Measured (1200 s, dx = 1000 m, dt = 0.146 s):
    max |v_probe(k) - v_probe(1)| = 1.15e-4, 4.64e-4, 1.86e-3 m at k = 4, 8, 16 (orders
    2.02, 2.00), libration 2.0e-9, 1.2e-8, 5.6e-8 rad, force_work 4.8e-5, 3.5e-4,
    1.7e-3 J (2.9, 2.3); the balance's residual 4.0e-4 J at k = 1, 4.9e-4 J at 16."""
    runs = {
        k: simulate(_station("explicit", f"numerics.slow_force_steps={k}")) for k in (1, 4, 8, 16)
    }
    energy = _libration_energy(runs[1].scenario)
    for r in runs.values():
        assert r.status == "completed"
        h, work = r["hamiltonian"], r["force_work"]
        assert np.max(np.abs(h - h[0] - work)) <= 1e-5 * energy
    for name in ("v_probe", "libration", "force_work"):
        errors = [np.max(np.abs(runs[k][name] - runs[1][name])) for k in (4, 8, 16)]
        orders = [math.log2(a / b) for a, b in itertools.pairwise(errors[::-1])]
        assert min(orders) >= 1.8, (name, errors, orders)
    # the default k at the paper's step: 20 (20 acoustic crossings of a segment, 0.73 s)
    assert load_scenario("probe").slow_force_steps == 20
    # IMEX: k dt <= 0.02 of the fundamental transverse period of the 10-km tether (293.4 s),
    # the 21 steps of an output interval cut into equal windows: 11 (5.2 s)
    imex = load_scenario("probe", ['numerics.scheme="imex"'])
    assert imex.fundamental_period == pytest.approx(293.4, abs=0.1)
    assert imex.slow_force_steps == 11
    assert (
        load_scenario(
            "probe", ['numerics.scheme="imex"', "numerics.implicit_forces=true"]
        ).slow_force_steps
        == 0
    )


def _late_roughness(r, name: str, span: float = 36000.0) -> float:
    """rms of the second difference of the 10-s samples of series ``name`` over the last
    ``span`` s: the elastic oscillations the outputs alias (the libration and the length
    drift hardly change over 10 s)."""
    late = r.time >= r.time[-1] - span
    return float(np.sqrt(np.mean(np.diff(r[name][late], 2) ** 2)))


@pytest.mark.slow
def test_default_kick_interval_excites_no_elastic_modes():
    """The explicit kick at its default interval (20 steps, 0.73 s) against the drag at
    every step over the 20-h probe run (dx = 250 m): the impulses excite none of the
    tether's elastic modes and move the drag's results by far less than the grid does.
    Measured: the roughness of the tension at the subsatellite over the last 10 h 0.18293
    against 0.18210 N (+0.5 %), drag work 19927.216 against 19927.133 J (4.2e-6; dx = 125 m
    against 250 m: 5.0e-5), peak torque 309.062 against 308.965 N m, mean v at the probe
    over the last 5 h 75.9794 against 75.9816 m.  A kick every 142 steps (5.2 s, the IMEX
    scheme's interval) fails every one: roughness 3.10 N (17 x, growing along the run),
    drag work +2.1 %, peak torque 471.6 N m; 60 steps (2.2 s): +6 %, 5.2e-5, 309.95 N m."""
    default = load_scenario("probe")
    assert default.slow_force_steps == 20
    runs = {
        "default": simulate(default),
        "every": simulate(load_scenario("probe", ["numerics.slow_force_steps=1"])),
    }
    for r in runs.values():
        assert r.status == "completed"
    kick, every = runs["default"], runs["every"]
    rough = _late_roughness(kick, "tension_subsatellite")
    assert rough <= 1.02 * _late_roughness(every, "tension_subsatellite")
    work = kick["drag_work"][-1]
    assert abs(work - every["drag_work"][-1]) <= 1e-5 * abs(every["drag_work"][-1])
    assert abs(np.max(kick["torque"]) - np.max(every["torque"])) <= 0.2
    late = kick.time >= kick.time[-1] - 5 * 3600.0
    bow = np.mean(kick["v_probe"][late]) - np.mean(every["v_probe"][late])
    assert abs(bow) <= 5e-3


@pytest.mark.slow
def test_imex_multirate_kick_converges_as_its_interval_squared():
    """The IMEX scheme's multirate kick: the drag evaluated at every k-th step's end and
    applied there as an impulse, half of each adjacent window (no Jacobian, the step
    itself the unperturbed trapezoidal one): the series differ from k = 1 by
    O((k dt)^2), from the implicit every-step path by the schemes' own O(dt^2), and the
    energy balance closes at every k.  Measured (1200 s, dx = 1000 m, dt = 1 s, windows
    that divide the 10-s output interval): max |v_probe(k) - v_probe(1)| = 1.08e-3,
    8.67e-3, 3.59e-2 m at k = 2, 5, 10 (orders 2.27, 2.05), force_work 1.16e-3, 9.10e-3,
    4.03e-2 J, libration 3.4e-8, 2.9e-7, 1.2e-6 rad; k = 1 against the implicit path
    1.2e-4 m, 1.6e-4 J, 1.7e-8 rad; the balance's residual 1.63e-3 to
    1.67e-3 J (1.48e-3 J implicit; the scheme's own, E = 818 J)."""
    runs = {
        k: simulate(_station("imex", "numerics.dt=1", f"numerics.slow_force_steps={k}"))
        for k in (1, 2, 5, 10)
    }
    implicit = simulate(_station("imex", "numerics.dt=1", "numerics.implicit_forces=true"))
    energy = _libration_energy(implicit.scenario)
    for r in (*runs.values(), implicit):
        assert r.status == "completed"
        h, work = r["hamiltonian"], r["force_work"]
        assert np.array_equal(r["drag_work"], work)
        assert np.max(np.abs(h - h[0] - work)) <= 3e-6 * energy
    for name in ("v_probe", "libration", "force_work"):
        errors = [np.max(np.abs(runs[k][name] - runs[1][name])) for k in (2, 5, 10)]
        orders = [
            math.log(b / a) / math.log(kb / ka)
            for (a, ka), (b, kb) in itertools.pairwise(zip(errors, (2, 5, 10), strict=True))
        ]
        assert min(orders) >= 1.8, (name, errors, orders)
        # the kick every step and the implicit path, both second order in dt, differ by
        # less than the kick at k = 2 from k = 1
        assert np.max(np.abs(runs[1][name] - implicit[name])) <= errors[0], name


@pytest.mark.slow
def test_imex_probe_matches_explicit_on_a_coarse_grid():
    """The probe scenario (the deployment downward through NRLMSIS, 20 h) on dx = 1000 m:
    IMEX at its default step (1.67 s) and multirate interval (k = 3, 5 s) against explicit
    (0.146 s, k = 10): the headline numbers within the project's bands (2 %, or 0.2 deg,
    0.05 m, 0.5 N m), the drag's work and the lowest altitude within 0.1 %.  Measured:
    relative differences below 3e-3 (u late 2.4e-3, the 60-s mean torque minimum 0.24 N m),
    the drag's work 19922.6 J against 19924.1 J (7e-5), the same as with the drag taken
    implicitly at every step."""
    bands = [
        ("settle_time_0.5pct_s", "rel", 0.02),
        ("peak_libration_deg", "abs", 0.2),
        ("peak_abs_u_subsatellite_m", "abs", 0.05),
        ("late_abs_u_subsatellite_m", "abs", 0.05),
        ("peak_abs_v_probe_m", "rel", 0.02),
        ("late_abs_v_probe_m", "rel", 0.02),
        ("torque_steady_Nm", "abs", 0.5),
        ("torque_min_60s_mean_Nm", "abs", 0.5),
    ]
    runs = {}
    for scheme in ("explicit", "imex"):
        r = simulate(load_scenario("probe", ["numerics.dx=1000", f'numerics.scheme="{scheme}"']))
        assert r.status == "completed", r.message
        runs[scheme] = r
    assert runs["imex"].scenario.slow_force_steps == 3
    ref, imx = runs["explicit"].summary(), runs["imex"].summary()
    for metric, kind, tol in bands:
        a, b = imx[metric], ref[metric]
        bound = max(tol if kind == "abs" else 0.0, 0.02 * abs(b))
        assert abs(a - b) <= bound, f"{metric}: imex {a:.6g} vs explicit {b:.6g}"
    for name, reduce in (("drag_work", lambda x: x[-1]), ("altitude_subsatellite", np.min)):
        a, b = reduce(runs["imex"][name]), reduce(runs["explicit"][name])
        assert a == pytest.approx(b, rel=1e-3), name


# --------------------------------------------------------------------------------------
# the compiled term: force paths, Jacobians, power
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("ndim", "over"),
    [
        (2, ['system.deployment_direction="down"']),
        (2, ['environment.atmosphere="nrlmsis"']),
        (3, ["orbit.inclination_deg=51.6", 'environment.atmosphere="nrlmsis"']),
        (2, ["orbit.semi_major_axis=6900000", "orbit.eccentricity=0.05"]),
        (3, ["orbit.semi_major_axis=6900000", 'orbit.gravity="j2"', "orbit.inclination_deg=51.6"]),
    ],
)
def test_term_force_jacobian_and_power_agree(ndim, over):
    """On a bent, moving 12-node tether (on the circle, the eccentric and the J2 orbit): the
    force-only pass (the planar one vectorizable) equals the force of the Jacobian pass; the velocity Jacobian blocks equal central
    differences of the node's force in its own velocity (the force on node j depends on
    v_j only); the power is sum f_j . v_j."""
    sc = load_scenario("stationkeep", ['environment.atmosphere="exponential"', *over])
    (settings,) = sc.environment_terms
    scaling = sc.system.scaling
    p = Drag.parameters(settings, scaling, sc.dimensionless_system())
    rng = np.random.default_rng(3)
    n, m = 14, 11
    x = np.linspace(10e3, 0.0, m + 2)[: m + 1] + rng.normal(0, 20, m + 1)
    pos = np.zeros((n, ndim))
    pos[: m + 1, 0] = x
    pos[: m + 1, 1] = 800.0 * np.sin(np.pi * x / 10e3) + rng.normal(0, 20, m + 1)
    vel = np.zeros((n, ndim))
    vel[: m + 1] = rng.normal(0, 30.0, (m + 1, ndim))
    if ndim == 3:
        pos[: m + 1, 2] = rng.normal(0, 300, m + 1)
    pos /= scaling.length
    vel /= scaling.unit("velocity")
    t = scaling.to_dimensionless(1234.0, "time")
    mass = np.ones(n)
    nn = ndim * ndim

    def run(flags, v=vel):
        f, jr, jv = np.zeros((n, ndim)), np.zeros((n, nn)), np.zeros((n, nn))
        w = drag(t, p, pos, v, mass, m, f, jr, jv, flags)
        return f, jr, jv, w

    f1, _, _, _ = run(F_FORCE)
    f2, _, jv, _ = run(F_FORCE | F_JACOBIAN)
    assert np.max(np.abs(f1)) > 0
    np.testing.assert_allclose(f1, f2, rtol=1e-12, atol=1e-14 * np.max(np.abs(f1)))
    assert np.all(f1[m + 1 :] == 0.0)
    _, _, _, power = run(F_POWER)
    assert power == pytest.approx(float(np.sum(f1 * vel)), rel=1e-12)
    for j in (0, 4, m):
        for c in range(ndim):
            step = 1e-6 * np.max(np.abs(vel))
            vp, vm = vel.copy(), vel.copy()
            vp[j, c] += step
            vm[j, c] -= step
            col = (run(F_FORCE, vp)[0][j] - run(F_FORCE, vm)[0][j]) / (2 * step)
            block = jv[j].reshape(ndim, ndim)
            np.testing.assert_allclose(
                block[:, c], col, rtol=1e-5, atol=1e-6 * np.max(np.abs(block))
            )


# --------------------------------------------------------------------------------------
# static angle
# --------------------------------------------------------------------------------------


def _static_angle(sc) -> float:
    """The libration angle (rad, kernel frame) at which a rigid straight tether at rest
    balances the gravity-gradient and drag torques about O in a uniform atmosphere (an
    equatorial orbit, so the wind is in the plane).

    A point at distance s from O along e_x = (cos T, sin T) is at R = g (d_c + s cos T,
    d_s + s sin T) from the centre of mass in physical components (g = +1 up, -1 down;
    d_c, d_s = d cos(alpha), d sin(alpha)) and meets the wind v = k (-R_Y, a + R_X),
    k = Omega - omega_E.  Moments about O (positive along Z):

    * gravity gradient: -3 Omega^2 sin T (d_c S_1 + cos T S_2), S_1 = sum m_j s_j,
      S_2 = sum m_j s_j^2 over the lumped node masses;
    * body drag F = -1/2 rho C_S A |v| v at s = l: r x F;
    * tether cross flow: the normal wind v . n = k (A_0 + s), A_0 = g a cos T + d_c cos T
      + d_s sin T, gives -1/2 rho C_T d_T |v.n| (v.n) per unit length at arm s, so
      -1/2 rho C_T d_T k^2 sgn(A_0) (A_0^2 l^2/2 + 2 A_0 l^3/3 + l^4/4).

    The angle is the root of their sum (tan T ~ -drag torque / (3 Omega^2 S_2) to leading
    order).
    """
    from scipy.optimize import brentq

    s, env, ini = sc.system, sc.environment, sc.initial
    g = 1.0 if s.deployment_direction == "up" else -1.0
    a = sc.orbit.semi_major_axis
    om = s.orbit_rate
    k = om - EARTH_ROTATION_RATE
    rho = env.reference_density
    dc = s.drum_offset * math.cos(s.drum_angle)
    ds = s.drum_offset * math.sin(s.drum_angle)
    l, dx = ini.length, sc.numerics.dx
    n = int(l // dx)
    m = n - 1 if l - (n - 1) * dx >= dx else n  # the last deployed node: h in [dx, 2 dx)
    while l - m * dx < dx:
        m -= 1
    h = l - m * dx
    sj = l - dx * np.arange(m + 1)
    mj = np.full(m + 1, dx * s.linear_density)
    mj[0] = s.subsatellite_mass + 0.5 * dx * s.linear_density
    mj[m] = 0.5 * (dx + h) * s.linear_density
    s1, s2 = float(np.sum(mj * sj)), float(np.sum(mj * sj**2))
    cb = 0.5 * env.drag_coefficient_subsatellite * env.subsatellite_area
    ct = 0.5 * env.drag_coefficient_tether * math.sqrt(4.0 * s.cross_section / math.pi)

    def torque(t: float) -> float:
        c, sn = math.cos(t), math.sin(t)
        gg = -3.0 * om**2 * sn * (dc * s1 + c * s2)
        rx, ry = g * (dc + l * c), g * (ds + l * sn)
        vx, vy = -k * ry, k * (a + rx)
        speed = math.hypot(vx, vy)
        fx, fy = -cb * rho * speed * vx, -cb * rho * speed * vy
        arm_x, arm_y = g * l * c, g * l * sn
        body = arm_x * fy - arm_y * fx
        a0 = g * a * c + dc * c + ds * sn
        tether = -ct * rho * k**2 * math.copysign(1.0, a0)
        tether *= a0**2 * l**2 / 2 + 2 * a0 * l**3 / 3 + l**4 / 4
        return gg + body + tether

    return brentq(torque, -0.5, 0.5, xtol=1e-14)


@pytest.mark.parametrize("direction", ["up", "down"])
def test_static_libration_angle_in_a_uniform_atmosphere(direction):
    """Started at the rigid static angle at rest, the stationkept tether stays within 0.5 %
    of it over a libration period (2 pi / (sqrt 3 Omega) = 3074 s).  Uniform density:
    scale height 10^9 m (the density changes by 1e-5 over the tether).  The wind blows
    against the orbital velocity, so the tether trails: Theta < 0 up (Y along the velocity),
    > 0 down (the kernel's Y points against it).  Measured: -3.466 deg up, +3.446 deg down
    (the drum offset and the wind's growth with the radius differ between the sides); the
    runs stay within 0.12 % of them (elasticity and the sag under the distributed load), and
    started on the vertical they swing to 2.00 times the angle."""
    base = [
        "numerics.dx=1000",
        'environment.atmosphere="exponential"',
        "environment.subsatellite_area=100",
        "environment.reference_density=2e-10",
        "environment.scale_height=1e9",
        "environment.reference_altitude=241863",
        "initial.v_amplitude=0",
        "initial.u_factor=1",
        f'system.deployment_direction="{direction}"',
        "run.duration=3100",
        "output.interval=5",
    ]
    sc = load_scenario("stationkeep", [*base, "initial.libration_deg=0"])
    theta = _static_angle(sc)
    assert (theta < 0) == (direction == "up")
    assert 1.5 < abs(math.degrees(theta)) < 4.0  # the drag tilts the tether visibly
    r = simulate(
        load_scenario("stationkeep", [*base, f"initial.libration_deg={math.degrees(theta)}"])
    )
    assert r.status == "completed"
    dev = np.max(np.abs(r["libration"] - theta)) / abs(theta)
    assert dev <= 5e-3, dev
    # started on the vertical instead, it swings by about twice the static angle
    r0 = simulate(sc)
    assert np.max(np.abs(r0["libration"])) > 1.5 * abs(theta)


# --------------------------------------------------------------------------------------
# NRLMSIS as the term sees it
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("direction", ["up", "down"])
def test_nrlmsis_table_as_the_term_reads_it_matches_pymsis(direction):
    """The density the compiled term reads (its parameter vector: the table along a 51.6 deg
    orbit over 3 h, the node's geodetic altitude from its position) against direct pymsis
    calls at the node's exact geodetic coordinates, 300 random (time, node) points with
    radial offsets 0..100 km on the deployment's side and up to 8 km into the table's margin
    on the other (the table covers the deployment's side only): within 0.1 % (measured
    3e-4)."""
    sign = 1.0 if direction == "up" else -1.0
    sc = load_scenario(
        "deploy",
        [
            f'system.deployment_direction="{direction}"',
            'environment.atmosphere="nrlmsis"',
            "orbit.inclination_deg=51.6",
            "orbit.raan_deg=40",
            "orbit.true_anomaly_deg=30",
            'orbit.epoch="2024-06-01T03:00:00"',
            "environment.f107=180",
            "environment.f107a=160",
            "environment.ap=12",
            "run.duration=3h",
        ],
    )
    (settings,) = sc.environment_terms
    scaling, system = sc.system.scaling, sc.dimensionless_system()
    p = Drag.parameters(settings, scaling, system)
    rng = np.random.default_rng(7)
    times = rng.uniform(0.0, sc.run.duration, 300)
    offsets = rng.uniform(-8e3, 100e3, 300)  # along X, the deployment's direction
    L = scaling.length
    seen = np.empty(300)
    out = np.empty(9)
    dc = sc.system.drum_offset * math.cos(sc.system.drum_angle)
    ds = sc.system.drum_offset * math.sin(sc.system.drum_angle)
    for i, (t, x) in enumerate(zip(times, offsets, strict=True)):
        pos = np.array([[x / L, 0.0, 0.0]])
        drag_state(scaling.to_dimensionless(t, "time"), p, pos, np.zeros((1, 3)), 0, out)
        seen[i] = scaling.to_si(out[3], "density")
    # the exact node: the reference orbit (the kernels' circle) plus the offset from O
    rate = sc.system.orbit_rate
    orbit = kepler_orbit(settings.elements(rate), times)
    # (X, Y of the deployment's frame: turned by pi about Z from the orbital frame when down)
    rel = np.stack(
        [sign * (dc + offsets), np.full_like(offsets, sign * ds), np.zeros_like(offsets)], axis=-1
    )
    node = orbit.position + np.einsum("nji,nj->ni", orbit.rotation, rel)
    lat, lon, alt = ecef_to_geodetic(eci_to_ecef(node, gmst(orbit.epoch, times)))
    direct = msis_density(orbit.epoch, times, lat, lon, alt, _weather(settings))
    err = np.max(np.abs(seen / direct - 1.0))
    assert err <= 1e-3, err


def _weather(settings):
    from tetherdyn.environment.atmosphere import SpaceWeather

    return SpaceWeather(settings.f107, settings.f107a, settings.ap)


def test_probe_scenario_flies_downward_through_nrlmsis():
    """The built-in probe scenario: downward, NRLMSIS drag; a short coarse run records the
    drag series in SI (the subsatellite 10 km below the 241.9 km orbit at t = 0)."""
    sc = load_scenario("probe", ["numerics.dx=1000", "run.duration=300"])
    assert sc.system.deployment_direction == "down"
    assert sc.environment.atmosphere == "nrlmsis"
    assert sc.dimensions == 2  # equatorial: the wind is in the orbit plane
    r = simulate(sc)
    assert r.status == "completed"
    alt = r["altitude_subsatellite"]
    assert alt[0] == pytest.approx(sc.orbit.semi_major_axis - 6378137.0 - sc.initial.length, abs=50)
    assert np.all(alt[1:] < alt[0])  # it goes down
    assert np.all(r["drag_force_subsatellite"] > 0)
    assert r["drag_work"][-1] != 0.0


def test_downward_without_drag_is_the_upward_run():
    """Without drag the deployment side is a frame rotation by pi about Z that the kernels
    do not see: the probe scenario without its atmosphere gives deploy's series exactly."""
    short = ["numerics.dx=1000", "run.duration=600"]
    down = simulate(load_scenario("probe", [*short, 'environment.atmosphere="none"']))
    up = simulate(load_scenario("deploy", short))
    assert down.series.keys() == up.series.keys()
    for name, values in up.series.items():
        assert np.array_equal(down.series[name], values, equal_nan=True), name


@pytest.mark.parametrize("scheme", SCHEMES)
def test_checkpoint_resume_reproduces_the_drag_series(tmp_path, scheme):
    """A run with drag checkpointed halfway and resumed gives the uninterrupted run's
    series, the drag series included, float for float (both schemes: the multirate kick's
    windows close at every output time, so the state holds all of it)."""
    from tetherdyn.simulate import Run, resume

    sc = load_scenario(
        "probe", ["numerics.dx=1000", "run.duration=200", f'numerics.scheme="{scheme}"']
    )
    whole = simulate(sc)
    run = Run(sc)
    for _ in range(run.pb.n_outputs // 2):
        run.advance_output()
    path = run.save_checkpoint(tmp_path / "half.ckpt.npz")
    again = resume(path)
    for name in ("drag_work", "altitude_subsatellite", "drag_force_subsatellite", "libration"):
        assert np.array_equal(again.series[name], whole.series[name]), name


def test_inclined_orbit_with_drag_is_three_dimensional():
    """The co-rotating wind crosses the plane of an inclined orbit: auto runs 3-D, and a
    forced planar run is refused naming the inclination."""
    from tetherdyn.errors import ConfigError

    over = ['environment.atmosphere="exponential"', "orbit.inclination_deg=28.5"]
    assert load_scenario("stationkeep", over).dimensions == 3
    assert load_scenario("stationkeep", over[:1]).dimensions == 2
    with pytest.raises(ConfigError, match=r"orbit\.inclination_deg"):
        load_scenario("stationkeep", [*over, 'numerics.dimensions="2"'])


def test_drag_problem_holds_the_parameters_once():
    """The recorder reads the drag term's parameters from the force set (no second table)."""
    pb = Problem.from_scenario(load_scenario("stationkeep", STATION))
    assert pb.drag is not None and pb.drag_slot == 0
    assert np.shares_memory(pb.drag, pb.forces.data)


# --------------------------------------------------------------------------------------
# refusals through the CLI
# --------------------------------------------------------------------------------------

RUNNER = CliRunner()


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("environment.f107=600", "environment.f107"),
        ("environment.f107a=0", "environment.f107a"),
        ("environment.ap=401", "environment.ap"),
        ('orbit.epoch="1950-01-01T00:00:00"', "orbit.epoch"),
        ('orbit.epoch="2099-12-31T23:00:00"', "orbit.epoch"),
        ('orbit.epoch="not a date"', "orbit.epoch"),
        ("system.orbit_radius=7000000", "orbit.semi_major_axis"),
        ("orbit.semi_major_axis=7500000", "orbit.semi_major_axis"),
        ('environment.atmosphere="jacchia"', "environment.atmosphere"),
    ],
)
def test_refusals_are_one_line_with_exit_2(tmp_path, override, named):
    args = ["run", "stationkeep", "--set", 'environment.atmosphere="nrlmsis"', "--set", override]
    args += ["--out", str(tmp_path / "x.nc")]
    with contextlib.chdir(tmp_path):
        result = RUNNER.invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("tetherdyn: error: ") and named in lines[0], lines[0]
    assert not (tmp_path / "x.nc").exists()


def test_orbit_radius_in_a_scenario_file_is_refused_naming_its_replacement(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text("[system]\norbit_radius = 6620000.0\n")
    with contextlib.chdir(tmp_path):
        result = RUNNER.invoke(app, ["run", str(path), "--out", str(tmp_path / "x.nc")])
    assert result.exit_code == 2
    assert "system.orbit_radius" in result.stderr and "orbit.semi_major_axis" in result.stderr


def test_drag_is_not_a_forces_table():
    from tetherdyn.config import build_scenario
    from tetherdyn.errors import ConfigError

    with pytest.raises(ConfigError, match=r"environment\.atmosphere"):
        build_scenario({"forces": [{"kind": "drag"}]})


# --------------------------------------------------------------------------------------
# the electrodynamic force (environment.magnetic_field, current)
# --------------------------------------------------------------------------------------


def _electrodynamic_angle(sc) -> float:
    """The libration angle (rad, kernel frame) at which a rigid straight tether at rest in
    an equatorial orbit balances the gravity-gradient moment about O and the Lorentz force's.

    The aligned dipole gives B = B_0 (R_E / r)^3 e_Z in the orbit plane (prograde orbit).
    With the current I from O to the subsatellite along e_x (kernel frame, either side: the
    frame turn by pi flips dl and the force's components together), I e_x x B has the moment
    density -I s B_Z(r(s)) about O, r(s) = |g (d_c + s cos T, d_s + s sin T) + a e_X|; with
    Q(s) = r(s)^2 = s^2 + 2 beta s + gamma,

        int_0^l s Q^(-3/2) ds = [-(beta s + gamma) / (D sqrt(Q))]_0^l,  D = gamma - beta^2,

    so the moment is -I B_0 R_E^3 times that (for a uniform B it does not depend on the
    tether's shape: -I B |r_0|^2 / 2).  It balances -3 Omega^2 sin T (d_c S_1 + cos T S_2)
    (S_1, S_2 over the lumped masses, as for the drag) plus the moment of the bow: the
    distributed load bends the tether by v ~ (tan T / 4) l off the chord, which moves its
    mass and changes the gravity-gradient moment by -3 Omega^2 rho_T int v (d_c cos T +
    x cos 2T) dx (0.74 % of the angle here), v from the string equation
    (T v')' = I B with T(x) = 3 Omega^2 cos^2 T (m_S l + rho_T (l^2 - x^2) / 2), in closed
    form up to the quadrature."""
    from scipy.optimize import brentq

    from tetherdyn.environment.magnetic import DIPOLE_B0

    s, env, ini = sc.system, sc.environment, sc.initial
    g = 1.0 if s.deployment_direction == "up" else -1.0
    a = sc.orbit.semi_major_axis
    om = s.orbit_rate
    dc = s.drum_offset * math.cos(s.drum_angle)
    ds = s.drum_offset * math.sin(s.drum_angle)
    l, dx = ini.length, sc.numerics.dx
    m = round(l / dx) - 1
    h = l - m * dx
    sj = l - dx * np.arange(m + 1)
    mj = np.full(m + 1, dx * s.linear_density)
    mj[0] = s.subsatellite_mass + 0.5 * dx * s.linear_density
    mj[m] = 0.5 * (dx + h) * s.linear_density
    s1, s2 = float(np.sum(mj * sj)), float(np.sum(mj * sj**2))
    k = env.current * DIPOLE_B0 * 6378137.0**3

    def torque(t: float) -> float:
        c, sn = math.cos(t), math.sin(t)
        x0, y0 = a + g * dc, g * ds
        beta = g * (x0 * c + y0 * sn)
        gamma = x0 * x0 + y0 * y0
        d = gamma - beta * beta

        def prim(x: float) -> float:
            return -(beta * x + gamma) / (d * math.sqrt(x * x + 2 * beta * x + gamma))

        lorentz = -k * (prim(l) - prim(0.0))
        return -3.0 * om**2 * sn * (dc * s1 + c * s2) + lorentz + bow(t)

    def bow(t: float) -> float:
        # the tether bows under the distributed load q0 = -I B (along e_y), held by the
        # tension T(x) = A - B2 x^2 = 3 Omega^2 cos^2 T (m_S l + rho_T (l^2 - x^2) / 2)
        # (x from O): (T v')' = -q0, v(0) = v(l) = 0, so T v' = C - q0 x; the bow moves the
        # tether's mass off the chord, -3 Omega^2 rho_T int v (d_c cos T + x' cos 2T) dx
        # (x along the chord from O; to first order in v)
        c = math.cos(t)
        q0 = -env.current * DIPOLE_B0 * (6378137.0 / a) ** 3
        aa = 3.0 * om**2 * c * c * (s.subsatellite_mass * l + 0.5 * s.linear_density * l * l)
        bb = 1.5 * om**2 * c * c * s.linear_density
        x = np.linspace(0.0, l, 4001)
        f1 = 1.0 / (aa - bb * x * x)
        f2 = x * f1
        i1 = np.concatenate([[0.0], np.cumsum(0.5 * (f1[1:] + f1[:-1]) * np.diff(x))])
        i2 = np.concatenate([[0.0], np.cumsum(0.5 * (f2[1:] + f2[:-1]) * np.diff(x))])
        cc = q0 * i2[-1] / i1[-1]
        v = cc * i1 - q0 * i2
        arm = dc * c + x * math.cos(2.0 * t)
        return -3.0 * om**2 * s.linear_density * float(np.trapezoid(v * arm, x))

    return brentq(torque, -0.5, 0.5, xtol=1e-14)


def _bow_modes(sc, theta: float) -> list[float]:
    """The sine amplitudes (m) of the static bow v = q0 x (l - x) / (2 T0) under the uniform
    load q0 = -I B (constant tension T0, its value a quarter of the way from the
    subsatellite: the start of the run on the bowed shape)."""
    from tetherdyn.environment.magnetic import DIPOLE_B0

    s, l = sc.system, sc.initial.length
    c = math.cos(theta)
    t0 = 3 * s.orbit_rate**2 * c * c * (s.subsatellite_mass * l + 0.375 * s.linear_density * l * l)
    q0 = -sc.environment.current * DIPOLE_B0 * (6378137.0 / sc.orbit.semi_major_axis) ** 3
    return [q0 / (2 * t0) * 8 * l * l / (math.pi**3 * n**3) if n % 2 else 0.0 for n in range(1, 6)]


@pytest.mark.parametrize("direction", ["up", "down"])
def test_electrodynamic_static_angle_in_an_aligned_dipole(direction):
    """Equatorial orbit, aligned dipole, I = 3 A: started at the static angle (and on the
    static bow) at rest, the stationkept tether stays within 0.5 % of the angle over a
    libration period; from the vertical, H(t) - H(0) = force_work (the Lorentz force's work).
    A positive current pushes along -e_y in the kernel frame on both sides (up: against the
    orbital velocity, a drag; down: along it).  Measured: -1.1008 deg (up), -1.1075 deg
    (down), the runs within 0.43 % (the mean over the period within 0.03 %); the rigid
    balance without the bow is 0.74 % off, and started straight the tether's transverse
    oscillation swings the angle by 1.7 %."""
    base = [
        "numerics.dx=1000",
        'environment.magnetic_field="dipole"',
        "environment.current=3",
        "initial.u_factor=1",
        f'system.deployment_direction="{direction}"',
        "run.duration=3100",
        "output.interval=5",
    ]
    sc = load_scenario("stationkeep", [*base, "initial.libration_deg=0", "initial.v_amplitude=0"])
    assert sc.dimensions == 2
    theta = _electrodynamic_angle(sc)
    assert -1.5 < math.degrees(theta) < -0.8
    modes = ", ".join(repr(a) for a in _bow_modes(sc, theta))
    start = [f"initial.libration_deg={math.degrees(theta)}", f"initial.v_modes=[{modes}]"]
    r = simulate(load_scenario("stationkeep", [*base, *start]))
    assert r.status == "completed"
    dev = np.max(np.abs(r["libration"] - theta)) / abs(theta)
    assert dev <= 5e-3, dev
    r0 = simulate(sc)  # from the vertical it swings to about twice the angle, doing work
    assert np.max(np.abs(r0["libration"])) > 1.5 * abs(theta)
    h, work = r0["hamiltonian"], r0["force_work"]
    assert np.max(np.abs(work)) > 10.0
    assert np.max(np.abs(h - h[0] - work)) <= 1e-5 * np.max(np.abs(work))


def test_electrodynamic_force_out_of_the_plane_is_three_dimensional():
    """IGRF (or an inclined orbit) gives B components in the orbit plane: I dl x B leaves it."""
    from tetherdyn.errors import ConfigError

    igrf = ['environment.magnetic_field="igrf"', "environment.current=1"]
    assert load_scenario("stationkeep", igrf).dimensions == 3
    tilted = [
        'environment.magnetic_field="dipole"',
        "environment.current=1",
        "orbit.inclination_deg=30",
    ]
    assert load_scenario("stationkeep", tilted).dimensions == 3
    with pytest.raises(ConfigError, match="electrodynamic"):
        load_scenario("stationkeep", [*tilted, 'numerics.dimensions="2"'])
    with pytest.raises(ConfigError, match="IGRF"):
        load_scenario("stationkeep", [*igrf, 'orbit.epoch="2031-01-01T00:00:00"'])


@pytest.mark.slow
def test_electrodynamic_force_in_igrf_is_3d_and_balances_energy():
    """IGRF-14 along a 28.5 deg orbit, I = 3 A, 20 min stationkeeping in 3-D: the field's
    in-plane components push the tether out of the plane, and H(t) - H(0) = force_work.
    Measured: 836 J of work, residual 3.8e-4 J, out-of-plane angle 0.75 deg."""
    sc = load_scenario(
        "stationkeep",
        [
            "numerics.dx=1000",
            "run.duration=1200",
            'environment.magnetic_field="igrf"',
            "environment.current=3",
            "orbit.inclination_deg=28.5",
        ],
    )
    r = simulate(sc)
    assert r.status == "completed" and sc.dimensions == 3
    h, work = r["hamiltonian"], r["force_work"]
    assert np.max(np.abs(work)) > 100.0
    assert np.max(np.abs(h - h[0] - work)) <= 1e-5 * np.max(np.abs(work))
    assert np.max(np.abs(r["libration_out_of_plane"])) > math.radians(0.1)


def _dipole_station(*over: str):
    return load_scenario(
        "stationkeep",
        [
            "numerics.dx=1000",
            'environment.magnetic_field="dipole"',
            "environment.current=3",
            "run.duration=1200",
            "initial.libration_deg=5",
            *over,
        ],
    )


def test_lorentz_work_closes_the_energy_balance_at_order_two():
    """Stationkeeping from 5 deg in the aligned dipole (equatorial, I = 3 A): the recorded
    ``lorentz_work`` is the kernels' ``force_work`` (the only non-conservative term) and
    H(t) - H(0) = lorentz_work with a residual that falls as dt^2 (the multirate interval
    fixed at k = 4 steps).  Measured: 803 J of work; residual 5.5e-4, 1.5e-4 J at dt =
    0.146, 0.073 s (order 1.83; without the current the scheme's own 3.7e-4, 9.2e-5 J)."""
    residuals = []
    for dt in (0.146, 0.073):
        r = simulate(_dipole_station(f"numerics.dt={dt}", "numerics.slow_force_steps=4"))
        assert r.status == "completed"
        h, work = r["hamiltonian"], r["lorentz_work"]
        assert np.array_equal(work, r["force_work"])
        assert abs(work[-1]) > 500.0  # the work the balance has to account for
        residuals.append(np.max(np.abs(h - h[0] - work)))
    order = math.log2(residuals[0] / residuals[1])
    assert order >= 1.75, (residuals, order)
    assert residuals[1] <= 1e-6 * abs(work[-1])
    # with drag too, each work has a series of its own (test below)
    both = simulate(_dipole_station("run.duration=60", 'environment.atmosphere="exponential"'))
    assert {"lorentz_work", "drag_work", "lorentz_force", "force_work"} <= both.series.keys()


def test_lorentz_force_of_a_straight_tether_is_i_l_b():
    """The total Lorentz force on the tether (``lorentz_force``): for a straight tether
    perpendicular to a uniform field (the term's field table set to a constant B along the
    orbit normal), |sum I dl x B| = I L B to round-off, whatever the node spacing, in 2-D
    and 3-D; in the aligned dipole of an equatorial orbit, the recorded value at t = 0
    (the straight radial tether of the initial state) equals the analytic
    I B_0 R_E^3 int dr / r^3 along it (within 2e-6: the field table's linear
    interpolation in r^-3 on 5 km, the trapezoidal lumping on 1 km)."""
    from tetherdyn.environment.magnetic import DIPOLE_B0
    from tetherdyn.forces.electrodynamic import Q_HEADER, Q_NT, Q_NX, lorentz_total

    sc = _dipole_station("initial.libration_deg=0", "initial.v_amplitude=0")
    pb = Problem.from_scenario(sc)
    scaling = sc.system.scaling
    p = pb.lorentz.copy()
    nt, nx = int(p[Q_NT]), int(p[Q_NX])
    q = 3.0 * 2.5e-5 * scaling.length / scaling.unit("force")  # I B L / F_unit, B = 25 uT
    table = np.zeros((nt, nx, 3))
    table[..., 2] = q
    p[Q_HEADER:] = table.reshape(-1)
    rng = np.random.default_rng(5)
    out = np.zeros(3)
    for ndim in (2, 3):
        m = 9
        s = np.sort(rng.uniform(0.05, 1.0, m + 1))[::-1]  # uneven spacing, node 0 farthest
        direction = np.array([0.8, 0.6, 0.0])[:ndim]
        pos = np.zeros((m + 3, ndim))
        pos[: m + 1] = 0.1 * s[:, None] * direction  # from O along the direction
        lorentz_total(0.3, p, pos, m, out)
        chord = float(np.linalg.norm(pos[0]))
        assert math.hypot(*out) == pytest.approx(q * chord, rel=1e-14)
        assert out[2] == 0.0
    # the aligned dipole, as recorded
    r = simulate(
        _dipole_station("initial.libration_deg=0", "initial.v_amplitude=0", "run.duration=20")
    )
    pos = pb.state.pos
    m = pb.state.m
    L = scaling.length
    x0 = sc.orbit.semi_major_axis + sc.system.drum_offset * math.cos(sc.system.drum_angle)
    x1 = x0 + float(pos[0, 0]) * L
    exact = 3.0 * DIPOLE_B0 * 6378137.0**3 * 0.5 * (1.0 / x0**2 - 1.0 / x1**2)
    lorentz_total(0.0, pb.lorentz, pos, m, out)
    seen = math.hypot(*out) * scaling.unit("force")
    assert seen == pytest.approx(exact, rel=2e-6)
    assert r["lorentz_force"][0] == pytest.approx(seen, rel=1e-15)


def _term_powers(run) -> tuple[float, float]:
    """The drag's and the Lorentz force's power sum_j f_j . v_j (W) at the run's state,
    each from its own compiled term (the kernels' work accounting left aside)."""
    from tetherdyn.forces.electrodynamic import Electrodynamic
    from tetherdyn.physics.tether import node_masses

    pb, st = run.pb, run.state
    n, ndim = st.pos.shape
    mass = np.zeros(n)
    node_masses(st.m, st.length - st.m * pb.dx, pb.dx, pb.system.subsatellite_mass, mass)
    out, jac = np.zeros((n, ndim)), np.zeros((n, ndim * ndim))
    unit = pb.scaling.unit("energy") / pb.scaling.unit("time")
    args = (st.pos, st.vel, mass, st.m, out, jac, jac, F_POWER)
    p_drag = Drag.function(st.time, pb.drag, *args)
    p_lorentz = Electrodynamic.function(st.time, pb.lorentz, *args)
    return p_drag * unit, p_lorentz * unit


@pytest.mark.parametrize("scheme", SCHEMES)
def test_drag_and_lorentz_works_are_recorded_apart(scheme):
    """Drag and the Lorentz force together (stationkeeping from 5 deg, aligned dipole,
    I = 3 A, the exponential atmosphere on a 100 m^2 subsatellite): the kernels integrate
    each term's work in its own slot, ``drag_work`` + ``lorentz_work`` = ``force_work``,
    H(t) - H(0) = force_work closes as with one term, and each work equals the time
    integral of that term's own power sum_j f_j . v_j, evaluated in the test from the
    state at every output (1 s apart, trapezoidal) with the term's compiled function.
    Measured (600 s): the works 382 J (drag) and 358 J (Lorentz); the integrals of the
    powers agree within 3.5e-7 and 1.7e-6 of the larger work (explicit, k = 10), 1.7e-7 and
    4e-9 (IMEX at dt = 0.5 s, k = 2: the windows end at the 1-s outputs)."""
    from tetherdyn.simulate import Run

    over = [
        'environment.atmosphere="exponential"',
        "environment.subsatellite_area=100",
        "output.interval=1",
        "run.duration=600",
        f'numerics.scheme="{scheme}"',
        *(["numerics.dt=0.5"] if scheme == "imex" else []),
    ]
    run = Run(_dipole_station(*over))
    assert {run.pb.drag_slot, run.pb.lorentz_slot} == {0, 1}
    times, powers = [run.state.time], [_term_powers(run)]
    while not run.finished:
        run.advance_output()
        times.append(run.state.time)
        powers.append(_term_powers(run))
    r = run.result()
    assert r.status == "completed"
    drag_w, lorentz_w, total = r["drag_work"], r["lorentz_work"], r["force_work"]
    scale = max(np.max(np.abs(drag_w)), np.max(np.abs(lorentz_w)))
    assert np.max(np.abs(drag_w + lorentz_w - total)) <= 1e-12 * scale
    h = r["hamiltonian"]
    assert np.max(np.abs(h - h[0] - total)) <= 1e-5 * scale
    t = np.asarray(times) * run.pb.scaling.unit("time")
    p = np.asarray(powers)
    integral = np.concatenate(
        [[[0.0, 0.0]], np.cumsum(0.5 * np.diff(t)[:, None] * (p[1:] + p[:-1]), axis=0)]
    )
    for k, work in enumerate((drag_w, lorentz_w)):
        assert np.max(np.abs(work)) > 10.0  # each does work the test can see
        err = np.max(np.abs(work - integral[:, k]))
        assert err <= 1e-5 * scale, (k, err / scale)
