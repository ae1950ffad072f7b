"""Drag and the electrodynamic force on an eccentric and on a J2 reference orbit
(src/tetherdyn/forces/drag.py, electrodynamic.py; docs/model.md, sections 4.14-4.17).

* the relative wind and the altitude the drag term reads at a node against an independent
  evaluation (:func:`tetherdyn.environment.atmosphere.relative_velocity` from the Kepler
  solution or the J2 propagation: v_ref + omega x rho + rho' - omega_E x (r_ref + rho));
* the energy balance H(t) - H(0) = drag_work + frame_work (stationkeeping) and
  H_hat(t) - H_hat(0) + reel_work - energy_inflow = drag_work + frame_work (deploying) on
  an e = 0.05 orbit with a 177 km perigee, within 1e-5 of the energy scale, its residual
  falling as dt^2 (the order is measured; explicit, and IMEX among the slow tests); the same
  with the Lorentz force; drag on the J2 orbit;
* analytic limits: the drag on a straight radial tether at perigee against the integral of
  1/2 rho C_D d |v_perp|^2 with the Kepler perigee rate; the total Lorentz force in the
  aligned dipole at perigee and apogee against I B_0 R_E^3 int dr / r^3.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from tetherdyn.config import load_scenario
from tetherdyn.environment.atmosphere import earth_rotation_orbital, relative_velocity
from tetherdyn.environment.constants import EARTH_RADIUS, EARTH_ROTATION_RATE
from tetherdyn.environment.magnetic import DIPOLE_B0
from tetherdyn.environment.orbit import j2_orbit, kepler_orbit
from tetherdyn.forces.drag import drag, drag_state
from tetherdyn.forces.electrodynamic import lorentz_total
from tetherdyn.physics.force_terms import F_FORCE, F_JACOBIAN
from tetherdyn.simulate import Problem, reference_elements, simulate

#: an e = 0.05 orbit of a = 6900 km (perigee 177 km, apogee 867 km altitude) at its Kepler
#: mean motion sqrt(mu / a^3), starting at perigee
ECCENTRIC = [
    "orbit.semi_major_axis=6900000",
    "orbit.eccentricity=0.05",
    "system.orbit_rate=0.0011015",
]
#: stationkeeping at 10 km on 10 nodes from 5 deg, a 100 m^2 subsatellite in the
#: exponential atmosphere (200-250 km band), 600 s around perigee
STATION = [
    *ECCENTRIC,
    "numerics.dx=1000",
    "run.duration=600",
    "initial.libration_deg=5",
    'environment.atmosphere="exponential"',
    "environment.subsatellite_area=100",
]


def _libration_energy(sc) -> float:
    """(3/2) Omega^2 S_2 sin^2 Theta_0 (J), the energy of the initial libration: the energy
    scale of the motion (S_2 = m_S l^2 + rho_T l^3 / 3)."""
    s, ini = sc.system, sc.initial
    l = ini.length
    s2 = s.subsatellite_mass * l**2 + s.linear_density * l**3 / 3.0
    return 1.5 * s.orbit_rate**2 * s2 * math.sin(math.radians(ini.libration_deg)) ** 2


def _residual(r):
    """max |H(t) - H(0) - force_work - frame_work| of a stationkeeping run (J)."""
    h = r["hamiltonian"]
    return float(np.max(np.abs(h - h[0] - r["force_work"] - r["frame_work"])))


# --------------------------------------------------------------------------------------
# what the term reads
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "over",
    [
        ["orbit.inclination_deg=51.6", "orbit.argument_of_perigee_deg=30", "orbit.raan_deg=40"],
        ['system.deployment_direction="down"'],
        ['orbit.gravity="j2"', "orbit.inclination_deg=51.6", "orbit.true_anomaly_deg=20"],
    ],
)
def test_wind_and_altitude_follow_the_reference_orbit(over):
    """v_rel and the geocentric altitude of a moving node, from the term (its orbit-state
    spline), against the Kepler solution or the J2 propagation at the same time, through
    the orbital frame's own state (r_ref, v_ref, omega, C): within 1e-7 of the orbital
    speed and 1 m (between the table's 30 s samples: the spline's error)."""
    sc = load_scenario(
        "stationkeep",
        [*ECCENTRIC, 'environment.atmosphere="exponential"', "run.duration=900", *over],
    )
    pb = Problem.from_scenario(sc)
    p, scaling = pb.drag, sc.system.scaling
    L, V = scaling.length, scaling.unit("velocity")
    ndim = sc.dimensions
    sg = 1.0 if sc.system.deployment_direction == "up" else -1.0
    flip = np.array([sg, sg, 1.0])
    pos = np.zeros((3, ndim))
    vel = np.zeros((3, ndim))
    pos[0] = np.array([8000.0, 600.0, 300.0])[:ndim] / L
    vel[0] = np.array([3.0, -5.0, 2.0])[:ndim] / V
    times = np.array([0.0, 415.3, 873.7]) if sc.orbit.gravity == "central" else np.array([420.0])
    el = reference_elements(sc)
    if sc.orbit.gravity == "j2":
        ref = j2_orbit(el, 900.0, 30.0)
        index = [round(t / 30.0) for t in times]
    else:
        ref = kepler_orbit(el, times)
        index = list(range(times.size))
    s = sc.system
    offset = np.array([s.drum_offset * math.cos(s.drum_angle), s.drum_offset * math.sin(s.drum_angle), 0.0])  # fmt: skip
    out = np.empty(9)
    for t, k in zip(times, index, strict=True):
        drag_state(scaling.to_dimensionless(t, "time"), p, pos, vel, 0, out)
        c = ref.rotation[k]
        r_ref = np.array([ref.radius[k], 0.0, 0.0])
        v_ref = c @ ref.velocity[k]
        rho = flip * (offset + np.pad(pos[0] * L, (0, 3 - ndim)))
        rho_dot = flip * np.pad(vel[0] * V, (0, 3 - ndim))
        expected = np.empty((1, 3))
        relative_velocity(
            earth_rotation_orbital(c), r_ref, v_ref, ref.angular_velocity[k],
            rho[None], rho_dot[None], expected,
        )  # fmt: skip
        speed = float(np.linalg.norm(ref.velocity[k]))
        np.testing.assert_allclose(out[:3] * V, expected[0], rtol=0, atol=1e-7 * speed)
        altitude = float(np.linalg.norm(r_ref + rho)) - EARTH_RADIUS
        assert out[8] * L == pytest.approx(altitude, abs=1.0)
        assert out[3] > 0.0


@pytest.mark.parametrize("over", [[], ['orbit.gravity="j2"', 'system.deployment_direction="down"']])
def test_position_jacobian_of_the_wind_on_the_moving_frame(over):
    """d f_0 / d r_0 of the subsatellite's body drag (the tether's drag made negligible, so
    that the tangents the Jacobian leaves out do not enter) against central differences:
    J_v [omega - omega_E]_x + f (grad ln rho)^T with the frame's omega_X of the J2 orbit
    (51.6 deg, e = 0.05), within 1e-6 of the block."""
    sc = load_scenario(
        "stationkeep",
        [
            *ECCENTRIC,
            "orbit.inclination_deg=51.6",
            'environment.atmosphere="exponential"',
            "environment.subsatellite_area=100",
            "environment.drag_coefficient_tether=1e-9",
            "run.duration=900",
            *over,
        ],
    )
    pb = Problem.from_scenario(sc)
    scaling = sc.system.scaling
    n, m = 6, 3
    pos = np.zeros((n, 3))
    pos[: m + 1] = np.array(
        [[9e3, 700.0, -400.0], [6e3, 400.0, 0.0], [3e3, 200.0, 0.0], [0.0, 0.0, 0.0]]
    )
    pos[m] = [1.0, 0.0, 0.0]
    pos /= scaling.length
    vel = np.zeros((n, 3))
    vel[0] = np.array([4.0, -3.0, 2.0]) / scaling.unit("velocity")
    t = scaling.to_dimensionless(437.0, "time")

    def force(p):
        f = np.zeros((n, 3))
        jr, jv = np.zeros((n, 9)), np.zeros((n, 9))
        drag(t, pb.drag, p, vel, np.ones(n), m, f, jr, jv, F_FORCE | F_JACOBIAN)
        return f, jr

    _, jr = force(pos)
    block = jr[0].reshape(3, 3)
    step = 1e-7 * float(np.max(np.abs(pos[0])))
    for c in range(3):
        pp, pm = pos.copy(), pos.copy()
        pp[0, c] += step
        pm[0, c] -= step
        col = (force(pp)[0][0] - force(pm)[0][0]) / (2.0 * step)
        np.testing.assert_allclose(block[:, c], col, rtol=0, atol=1e-6 * np.max(np.abs(block)))
    assert np.max(np.abs(block[:, 2])) > 0.0


def test_field_table_follows_the_eccentric_and_j2_orbit():
    """The electrodynamic term's field table at the reference point (zero radial offset)
    against the aligned dipole evaluated at the Kepler and J2 orbit's own positions, in that
    time's orbital frame, at the table's samples: to round-off (the table is built along the
    true path, not along the circle)."""
    from tetherdyn.environment.magnetic import aligned_dipole_moment, dipole_field
    from tetherdyn.forces.electrodynamic import field_table

    for gravity in ("central", "j2"):
        sc = load_scenario(
            "stationkeep",
            [
                *ECCENTRIC,
                "orbit.inclination_deg=51.6",
                "orbit.argument_of_perigee_deg=40",
                f'orbit.gravity="{gravity}"',
                'environment.magnetic_field="dipole"',
                "environment.current=1",
                "run.duration=600",
            ],
        )
        (settings,) = sc.environment_terms
        rate = sc.dimensionless_system().omega / sc.system.scaling.unit("time")
        times, offsets, b = field_table(settings, rate)
        el = reference_elements(sc)
        ref = j2_orbit(el, times[-1], 30.0) if gravity == "j2" else kepler_orbit(el, times)
        np.testing.assert_allclose(ref.time, times)
        centre = int(np.argmin(np.abs(offsets)))
        assert offsets[centre] == 0.0
        expected = np.einsum(
            "nij,nj->ni", ref.rotation, dipole_field(ref.position, aligned_dipole_moment())
        )
        np.testing.assert_allclose(
            b[:, centre], expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected))
        )
        # an eccentric orbit: |B| at the reference follows R^-3 along it
        assert np.ptp(np.linalg.norm(b[:, centre], axis=1)) > 0.05 * np.max(np.abs(b))


# --------------------------------------------------------------------------------------
# energy balance
# --------------------------------------------------------------------------------------


def test_drag_energy_balance_on_the_eccentric_orbit_at_order_two():
    """Stationkeeping through perigee (e = 0.05, 177 km) with drag: H - H(0) = drag_work +
    frame_work within 1e-5 of the libration energy, the residual falling as dt^2 (the
    multirate interval fixed at 4 steps).  Measured: drag work 1409 J, frame work 4048 J
    (E = 713 J); residual 5.0e-4 and 1.37e-4 J at dt = 0.146 and 0.073 s (order 1.88;
    6.4e-5 J at 0.0365 s, the rounding floor of H)."""
    runs = [
        simulate(
            load_scenario(
                "stationkeep", [*STATION, f"numerics.dt={dt}", "numerics.slow_force_steps=4"]
            )
        )
        for dt in (0.146, 0.073)
    ]
    energy = _libration_energy(runs[0].scenario)
    for r in runs:
        assert r.status == "completed"
        assert np.array_equal(r["drag_work"], r["force_work"])
        assert abs(r["drag_work"][-1]) > energy  # work the balance has to account for
        assert abs(r["frame_work"][-1]) > energy
    errors = [_residual(r) for r in runs]
    order = math.log2(errors[0] / errors[1])
    assert max(errors) <= 1e-5 * energy, (errors, energy)
    assert order >= 1.8, (errors, order)
    # the density the run flew through: near the perigee altitude the drag is that of the
    # 177 km air, 4 times the 242 km circle's
    alt = runs[1]["altitude_subsatellite"]
    assert alt.min() == pytest.approx(6900e3 * 0.95 - EARTH_RADIUS + 10e3, abs=2e3)


@pytest.mark.slow
def test_drag_energy_balance_on_the_eccentric_orbit_imex():
    """The same balance with the IMEX scheme (its kernel variant compiles for about 2 min
    cold: slow): within 1e-5 of the libration energy at dt = 1 s, the residual falling at
    least as dt^2.  Measured: 0.080, 6.1e-3 and 5.5e-4 J at dt = 2, 1 and 0.5 s (orders
    3.7, 3.5; drag work 1409 J, frame work 4049 J, E = 713 J)."""
    runs = [
        simulate(load_scenario("stationkeep", [*STATION, 'numerics.scheme="imex"', f"numerics.dt={dt}"]))
        for dt in (2.0, 1.0, 0.5)
    ]  # fmt: skip
    energy = _libration_energy(runs[0].scenario)
    errors = [_residual(r) for r in runs]
    assert all(r.status == "completed" for r in runs)
    assert errors[1] <= 1e-5 * energy, (errors, energy)
    orders = [math.log2(a / b) for a, b in itertools.pairwise(errors)]
    assert min(orders) >= 1.8, (errors, orders)


def test_drag_energy_balance_while_deploying_on_the_eccentric_orbit():
    """Paying out at 10 m/s for 600 s from 10 km through perigee with drag, dx = 250 m:
    H_hat - H_hat(0) + reel_work - energy_inflow = drag_work + frame_work within 1e-5 of
    |reel_work| (the energy scale of a deployment), and within 1e-6 of it of the residual of
    the same run without drag (the moving boundary's own residual).  Measured: drag work
    4803 J, frame work 6636 J, reel work 1.32e5 J; residual 0.690 J with drag, 0.703 J
    without."""

    def residual(atmosphere: str):
        sc = load_scenario(
            "deploy",
            [
                *STATION,
                "numerics.dx=250",
                'control.law="prescribed_rate"',
                "control.rate=10",
                "initial.length_rate=10",
                f'environment.atmosphere="{atmosphere}"',
            ],
        )
        r = simulate(sc)
        assert r.status == "completed"
        s = r.series
        h = s["modified_hamiltonian"]
        return (h - h[0]) + s["reel_work"] - s["energy_inflow"] - s["force_work"] - s["frame_work"], s  # fmt: skip

    with_drag, s = residual("exponential")
    without, _ = residual("none")
    scale = abs(s["reel_work"][-1])
    assert abs(s["drag_work"][-1]) > 1e-2 * scale  # work the balance has to account for
    assert abs(s["frame_work"][-1]) > 1e-2 * scale
    assert np.max(np.abs(with_drag)) <= 1e-5 * scale, np.max(np.abs(with_drag)) / scale
    err = np.max(np.abs(with_drag - without))
    assert err <= 1e-6 * scale, err / scale


def test_lorentz_energy_balance_on_the_eccentric_orbit_at_order_two():
    """Stationkeeping through perigee in the aligned dipole with I = 3 A (equatorial): H - H(0) =
    lorentz_work + frame_work within 1e-5 of the libration energy, residual order 2.
    From 15 deg, so that the scheme's own dt^2 error stands above the rounding floor of H
    (about 6e-5 J).  Measured: Lorentz work 772 J, frame work 3715 J (E = 6287 J); residual
    6.7e-4, 1.82e-4 and 4.4e-5 J at dt = 0.146, 0.073 and 0.0365 s (orders 1.89, 2.03)."""
    over = [
        *ECCENTRIC,
        "numerics.dx=1000",
        "run.duration=600",
        "initial.libration_deg=15",
        'environment.magnetic_field="dipole"',
        "environment.current=3",
        "numerics.slow_force_steps=4",
    ]
    runs = [
        simulate(load_scenario("stationkeep", [*over, f"numerics.dt={dt}"]))
        for dt in (0.146, 0.073)
    ]
    energy = _libration_energy(runs[0].scenario)
    for r in runs:
        assert r.status == "completed"
        assert np.array_equal(r["lorentz_work"], r["force_work"])
        assert abs(r["lorentz_work"][-1]) > 0.1 * energy
    errors = [_residual(r) for r in runs]
    order = math.log2(errors[0] / errors[1])
    assert max(errors) <= 1e-5 * energy, (errors, energy)
    assert order >= 1.8, (errors, order)


def test_drag_on_the_j2_orbit_balances_energy():
    """Drag on the J2 frame (51.6 deg, e = 0.05: a 3-D run): H - H(0) = drag_work +
    frame_work within 1e-5 of the libration energy.  Measured (300 s): drag work 841 J,
    frame work 1111 J (E = 713 J), residual 5.3e-4 J."""
    sc = load_scenario(
        "stationkeep",
        [*STATION, 'orbit.gravity="j2"', "orbit.inclination_deg=51.6", "run.duration=300"],
    )
    assert sc.dimensions == 3
    r = simulate(sc)
    assert r.status == "completed"
    energy = _libration_energy(sc)
    assert abs(r["drag_work"][-1]) > 0.1 * energy
    assert _residual(r) <= 1e-5 * energy, _residual(r) / energy


# --------------------------------------------------------------------------------------
# analytic limits
# --------------------------------------------------------------------------------------


def test_drag_at_perigee_is_the_cross_flow_integral():
    """The straight radial tether at rest in the frame at perigee (10 km, 10 nodes, no
    subsatellite area): the sum of the node forces is along -Y and equals
    int 1/2 rho(r) C_D d ((nu'_p - w_E) r)^2 dr over the tether but the half segment at O
    (which acts on the main body), with nu'_p = sqrt(mu a (1 - e^2)) / r_p^2 of Kepler's
    orbit and rho the exponential atmosphere: within 0.5 % (measured 3.4e-4: the half
    segment next to O lumped on node m with node m's density, a one-sided rule on 500 m)."""
    sc = load_scenario(
        "stationkeep",
        [*ECCENTRIC, 'environment.atmosphere="exponential"', "environment.subsatellite_area=0", "numerics.dx=1000", "initial.libration_deg=0", "initial.v_amplitude=0"],
    )  # fmt: skip
    pb = Problem.from_scenario(sc)
    scaling = sc.system.scaling
    L = scaling.length
    m = pb.state.m
    pos, vel = pb.state.pos, np.zeros_like(pb.state.pos)
    assert np.all(pos[: m + 1, 1] == 0.0)
    n = pos.shape[0]
    f = np.zeros((n, 2))
    jac = np.zeros((n, 4))
    drag(0.0, pb.drag, pos, vel, np.ones(n), m, f, jac, jac, F_FORCE)
    total = f.sum(axis=0) * scaling.unit("force")
    s, env = sc.system, sc.environment
    a, e = sc.orbit.semi_major_axis, sc.orbit.eccentricity
    mu = s.orbit_rate**2 * a**3
    r_p = a * (1.0 - e)
    k = math.sqrt(mu * a * (1.0 - e * e)) / r_p**2 - EARTH_ROTATION_RATE
    d = math.sqrt(4.0 * s.cross_section / math.pi)
    x_o = r_p + s.drum_offset * math.cos(s.drum_angle)
    half = 0.5 * float(pos[m, 0]) * L  # half the segment from node m to O

    def line(r):
        rho = env.reference_density * math.exp(-(r - EARTH_RADIUS - env.reference_altitude) / env.scale_height)  # fmt: skip
        return 0.5 * rho * env.drag_coefficient_tether * d * (k * r) ** 2

    exact, _ = quad(line, x_o + half, x_o + float(pos[0, 0]) * L)
    assert abs(total[0]) < 1e-9 * abs(total[1])
    assert -total[1] == pytest.approx(exact, rel=5e-3)


def test_lorentz_force_at_perigee_and_apogee_is_i_integral_b():
    """The straight radial tether in the aligned dipole of an equatorial e = 0.05 orbit:
    the recorded total Lorentz force at perigee (t = 0) and apogee (t = T/2) against
    I B_0 R_E^3 int dr / r^3 along the tether at the Kepler radii a (1 -+ e): within 0.5 %
    (measured 5.8e-7 at perigee, 5.1e-6 at apogee), and their ratio follows r^-3
    (apogee / perigee = ((1 - e)/(1 + e))^3, measured within 2.2e-4: the tether's extent)."""
    sc = load_scenario(
        "stationkeep",
        [*ECCENTRIC, 'environment.magnetic_field="dipole"', "environment.current=3", "numerics.dx=1000", "run.duration=3000", "initial.libration_deg=0", "initial.v_amplitude=0"],
    )  # fmt: skip
    pb = Problem.from_scenario(sc)
    scaling = sc.system.scaling
    L = scaling.length
    m, pos = pb.state.m, pb.state.pos
    s = sc.system
    a, e = sc.orbit.semi_major_axis, sc.orbit.eccentricity
    half_period = math.pi / s.orbit_rate
    out = np.zeros(3)
    seen = []
    for t, radius in ((0.0, a * (1.0 - e)), (half_period, a * (1.0 + e))):
        lorentz_total(scaling.to_dimensionless(t, "time"), pb.lorentz, pos, m, out)
        force = math.hypot(*out) * scaling.unit("force")
        x0 = radius + s.drum_offset * math.cos(s.drum_angle)
        x1 = x0 + float(pos[0, 0]) * L
        exact = 3.0 * DIPOLE_B0 * EARTH_RADIUS**3 * 0.5 * (1.0 / x0**2 - 1.0 / x1**2)
        assert force == pytest.approx(exact, rel=5e-3), (t, force, exact)
        seen.append(force)
    assert seen[1] / seen[0] == pytest.approx(((1.0 - e) / (1.0 + e)) ** 3, rel=5e-3)


def test_eccentric_and_j2_orbits_with_drag_and_lorentz_are_accepted():
    """The refusals are gone: drag and the electrodynamic force on an eccentric or J2 orbit
    make scenarios (the J2 one a 3-D run); a downward tether that would reach the ground at
    perigee stays refused (one ConfigError)."""
    from tetherdyn.errors import ConfigError

    with pytest.raises(ConfigError, match=r"reach the ground from .* perigee altitude"):
        load_scenario("probe", ["orbit.semi_major_axis=6900000", "orbit.eccentricity=0.065"])
    load_scenario("probe", ["orbit.semi_major_axis=6900000", "orbit.eccentricity=0.06"])
    for extra in (
        ['environment.atmosphere="nrlmsis"'],
        ['environment.magnetic_field="igrf"', "environment.current=1"],
    ):
        for orbit in ([*ECCENTRIC], [*ECCENTRIC, 'orbit.gravity="j2"']):
            sc = load_scenario("stationkeep", [*orbit, *extra])
            assert sc.environment_terms
            if "j2" in orbit[-1]:
                assert sc.dimensions == 3
