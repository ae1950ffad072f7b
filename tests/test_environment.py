"""Orbit and environment models: analytic limits, reference libraries, finite differences."""

from __future__ import annotations

import datetime as dt
import itertools
from dataclasses import replace

import numpy as np
import pytest

from tetherdyn.environment import atmosphere as atm
from tetherdyn.environment import earth
from tetherdyn.environment import magnetic as mag
from tetherdyn.environment import orbit as orb
from tetherdyn.environment.constants import (
    EARTH_MU,
    EARTH_RADIUS,
    EARTH_ROTATION_RATE,
)

DEG = np.pi / 180.0
EPOCH = "2025-06-21T06:30:00"


def elements(a=6620e3, e=0.02, inc=51.6, raan=0.3, argp=1.0, nu=0.5, epoch=EPOCH):
    return orb.OrbitalElements(a, e, inc * DEG, raan, argp, nu, epoch)


# ---------------------------------------------------------------------------------------------
# time and Earth


def test_gmst_at_j2000_and_sidereal_rate():
    # IAU 1982: GMST(J2000.0) = 67310.54841 s = 18h 41m 50.54841s
    assert earth.gmst("2000-01-01T12:00:00")[()] == pytest.approx(
        67310.54841 / 86400 * 2 * np.pi, abs=1e-12
    )
    # one sidereal day (86164.0905 s) later the angle is back (to the formula's 1e-7 rad)
    g0 = earth.gmst(EPOCH)
    g1 = earth.gmst(EPOCH, 86164.0905)
    assert abs(np.angle(np.exp(1j * (g1 - g0)))) < 1e-6
    # its rate: d GMST/dt = (86400 + 8640184.812866 / 36525) / 86400 x 2 pi / 86400 rad/s,
    # 7.2921158553e-5 rad/s, 1.2e-7 above the WGS84 rotation rate (the equinox precesses)
    rate = np.angle(np.exp(1j * (earth.gmst(EPOCH, 1000.0) - g0))) / 1000.0
    assert rate == pytest.approx(7.2921158553e-5, rel=1e-8)
    assert rate / EARTH_ROTATION_RATE - 1.0 == pytest.approx(1.17e-7, abs=0.01e-7)


def test_geodetic_round_trip_and_known_points():
    rng = np.random.default_rng(3)
    lat = rng.uniform(-np.pi / 2, np.pi / 2, 500)
    lon = rng.uniform(-np.pi, np.pi, 500)
    h = rng.uniform(-1e3, 2000e3, 500)
    lat2, lon2, h2 = earth.ecef_to_geodetic(earth.geodetic_to_ecef(lat, lon, h))
    assert np.max(np.abs(lat2 - lat)) < 1e-13
    assert np.max(np.abs(np.angle(np.exp(1j * (lon2 - lon))))) < 1e-13
    assert np.max(np.abs(h2 - h)) < 2e-8
    # equator: height = r - a; pole: height = z - b
    b = EARTH_RADIUS * (1 - 1 / 298.257223563)
    _, _, h_eq = earth.ecef_to_geodetic(np.array([7000e3, 0.0, 0.0]))
    _, _, h_pole = earth.ecef_to_geodetic(np.array([0.0, 0.0, 7000e3]))
    assert h_eq == pytest.approx(7000e3 - EARTH_RADIUS, abs=1e-8)
    assert h_pole == pytest.approx(7000e3 - b, abs=1e-8)


def test_epoch_forms_agree():
    want = np.datetime64("2025-06-21T06:30:00", "ns")
    assert earth.as_epoch(EPOCH) == want
    assert earth.as_epoch(dt.datetime(2025, 6, 21, 6, 30)) == want
    aware = dt.datetime(2025, 6, 21, 8, 30, tzinfo=dt.timezone(dt.timedelta(hours=2)))
    assert earth.as_epoch(aware) == want
    with pytest.raises(ValueError, match="not an ISO 8601"):
        earth.as_epoch("yesterday")


# ---------------------------------------------------------------------------------------------
# orbit: Kepler


def test_kepler_equation_solved_for_high_eccentricity():
    m = np.linspace(-40.0, 40.0, 2001)
    for e in (0.0, 0.3, 0.9, 0.99):
        ecc = orb.solve_kepler(m, e)
        assert np.max(np.abs(ecc - e * np.sin(ecc) - m)) < 1e-12
        assert np.all(np.diff(ecc) > 0)  # continuous, increasing with M


@pytest.mark.parametrize(("a", "e"), [(6620e3, 0.0), (6620e3, 0.02), (9000e3, 0.25)])
def test_kepler_matches_numerical_two_body(a, e):
    el = elements(a=a, e=e)
    t = np.linspace(0.0, 4.0 * el.period, 97)
    kep = orb.kepler_orbit(el, t)
    pos, vel = orb.propagate_state(*orb.elements_to_state(el), t, j2=False, rtol=1e-11)
    assert np.max(np.linalg.norm(pos - kep.position, axis=1) / kep.radius) < 1e-8
    speed = np.linalg.norm(kep.velocity, axis=1)
    assert np.max(np.linalg.norm(vel - kep.velocity, axis=1) / speed) < 1e-8


def test_circular_orbit_has_the_constant_rate():
    el = orb.circular_orbit(6620e3, 28.5 * DEG)
    kep = orb.kepler_orbit(el, np.linspace(0.0, 20000.0, 201))
    rate = np.sqrt(EARTH_MU / 6620e3**3)
    np.testing.assert_allclose(kep.frame_rate, rate, rtol=2e-16)
    assert np.all(kep.angular_acceleration == 0.0)
    np.testing.assert_allclose(kep.radius, 6620e3, rtol=1e-15)


def test_kepler_energy_and_angular_momentum_constant():
    el = elements(a=8000e3, e=0.15)
    kep = orb.kepler_orbit(el, np.linspace(0.0, 3 * el.period, 301))
    energy = 0.5 * np.sum(kep.velocity**2, axis=1) - EARTH_MU / kep.radius
    h = np.cross(kep.position, kep.velocity)
    assert np.ptp(energy) / abs(energy[0]) < 1e-13
    assert np.max(np.linalg.norm(h - h[0], axis=1)) / np.linalg.norm(h[0]) < 1e-13
    assert energy[0] == pytest.approx(-EARTH_MU / (2 * el.semi_major_axis), rel=1e-14)
    # nu' = h / r^2 and nu'' its derivative
    np.testing.assert_allclose(
        kep.frame_rate, np.linalg.norm(h, axis=1) / kep.radius**2, rtol=1e-12
    )


def test_osculating_elements_round_trip():
    el = elements(a=7100e3, e=0.07, inc=63.4, raan=2.0, argp=-1.2, nu=2.5)
    osc = orb.osculating_elements(*orb.elements_to_state(el))
    assert osc.semi_major_axis[0] == pytest.approx(el.semi_major_axis, rel=1e-13)
    assert osc.eccentricity[0] == pytest.approx(el.eccentricity, rel=1e-11)
    assert osc.inclination[0] == pytest.approx(el.inclination, abs=1e-13)
    assert osc.raan[0] == pytest.approx(el.raan, abs=1e-12)
    assert osc.argument_of_perigee[0] == pytest.approx(el.argument_of_perigee, abs=1e-10)
    assert osc.true_anomaly[0] == pytest.approx(el.true_anomaly, abs=1e-10)


def test_elements_refused_with_a_clear_message():
    with pytest.raises(ValueError, match=r"perigee radius .* below the Earth"):
        orb.OrbitalElements(6620e3, 0.05)
    with pytest.raises(ValueError, match=r"eccentricity 1.2 must be in \[0, 1\)"):
        orb.OrbitalElements(6620e3, 1.2)


# ---------------------------------------------------------------------------------------------
# orbit: J2


def _orbit_means(orbit):
    """Osculating elements averaged over each revolution, node to node."""
    osc = orbit.osculating()
    z = orbit.position[:, 2]
    nodes = np.nonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))[0]
    out = {k: [] for k in ("t", "raan", "argp", "a", "e", "i")}
    for lo, hi in itertools.pairwise(nodes):
        sl = slice(lo + 1, hi + 1)
        out["t"].append(orbit.time[sl].mean())
        out["raan"].append(osc.raan[sl].mean())
        out["argp"].append(osc.argument_of_perigee[sl].mean())
        out["a"].append(osc.semi_major_axis[sl].mean())
        out["e"].append(osc.eccentricity[sl].mean())
        out["i"].append(osc.inclination[sl].mean())
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize(
    ("a", "e", "inc"),
    [(6620e3, 0.01, 28.5), (6620e3, 0.01, 60.0), (6620e3, 0.03, 28.5), (7000e3, 0.05, 60.0)],
)
def test_j2_drift_matches_secular_rates(a, e, inc):
    el = elements(a=a, e=e, inc=inc, raan=0.3, argp=1.0, nu=0.5)
    orbit = orb.j2_orbit(el, 86400.0, 10.0)
    means = _orbit_means(orbit)
    assert means["t"].size >= 13
    mean_el = replace(
        el,
        semi_major_axis=means["a"].mean(),
        eccentricity=means["e"].mean(),
        inclination=means["i"].mean(),
    )
    raan_rate, perigee_rate, _ = orb.j2_secular_rates(mean_el)
    fit_raan = np.polyfit(means["t"], means["raan"], 1)[0]
    fit_perigee = np.polyfit(means["t"], means["argp"], 1)[0]
    assert fit_raan == pytest.approx(raan_rate, rel=0.01)
    assert fit_perigee == pytest.approx(perigee_rate, rel=0.01)
    # the nodal regression is westward for a prograde orbit, the perigee advances below 63.4 deg
    assert raan_rate < 0.0 and perigee_rate > 0.0


def test_j2_propagation_conserves_energy_and_polar_angular_momentum():
    # the J2 field is static and axisymmetric: v^2/2 + U (with U_J2) and h_z are constant
    el = elements(a=6620e3, e=0.02, inc=51.6)
    orbit = orb.j2_orbit(el, 86400.0, 60.0)
    r = orbit.radius
    sin_lat = orbit.position[:, 2] / r
    potential = (
        -EARTH_MU / r * (1.0 - 1.08262668e-3 * (EARTH_RADIUS / r) ** 2 * (1.5 * sin_lat**2 - 0.5))
    )
    energy = 0.5 * np.sum(orbit.velocity**2, axis=1) + potential
    h_z = np.cross(orbit.position, orbit.velocity)[:, 2]
    assert np.ptp(energy) / abs(energy[0]) < 1e-10
    assert np.ptp(h_z) / abs(h_z[0]) < 1e-10
    # while the Kepler energy alone varies by about J2
    kepler_energy = 0.5 * np.sum(orbit.velocity**2, axis=1) - EARTH_MU / r
    assert np.ptp(kepler_energy) / abs(kepler_energy[0]) > 1e-4


def test_j2_mean_anomaly_rate():
    el = elements(a=6900e3, e=0.02, inc=40.0)
    orbit = orb.j2_orbit(el, 86400.0, 10.0)
    # node to node the argument of latitude advances by 2 pi: u' = M' + omega' (mean rates)
    means = _orbit_means(orbit)
    mean_el = replace(el, semi_major_axis=means["a"].mean(), eccentricity=means["e"].mean())
    _, perigee_rate, mean_rate = orb.j2_secular_rates(mean_el)
    z = orbit.position[:, 2]
    nodes = np.nonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))[0]
    # node crossing times by linear interpolation
    t_nodes = orbit.time[nodes] - z[nodes] * 10.0 / (z[nodes + 1] - z[nodes])
    draconitic = np.mean(np.diff(t_nodes))
    assert 2 * np.pi / draconitic == pytest.approx(mean_rate + perigee_rate, rel=2e-4)


def _d4(f, h):
    """Fourth-order central difference at the middle of five samples f[0..4], spacing h."""
    return (f[0] - 8.0 * f[1] + 8.0 * f[3] - f[4]) / (12.0 * h)


def test_frame_rates_match_finite_differences_of_rotation():
    el = elements(a=6620e3, e=0.02, inc=60.0)
    h = 2.0
    t = 1234.0 + h * np.arange(-2, 3)
    pos, vel = orb.propagate_state(
        *orb.elements_to_state(el), np.concatenate([[0.0], t]), rtol=1e-13
    )
    pos, vel = pos[1:], vel[1:]
    acc = orb.gravity_acceleration(pos)
    jerk = np.einsum("nij,nj->ni", orb.gravity_gradient(pos), vel)
    rot, omega, alpha = orb.orbital_frame(pos, vel, acc, jerk)
    # C' = -[omega]x C  (components in the rotating frame)
    skew = -_d4(rot, h) @ rot[2].T
    np.testing.assert_allclose(skew, -skew.T, atol=1e-13)
    fd_omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    assert abs(omega[2, 0]) > 1e-7  # the J2 frame turns about X (the orbit plane precesses)
    np.testing.assert_allclose(omega[2], fd_omega, rtol=0, atol=1e-5 * abs(omega[2, 0]))
    np.testing.assert_allclose(
        alpha[2], _d4(omega, h), rtol=0, atol=1e-6 * np.max(np.abs(alpha[2]))
    )
    # orthonormal, right-handed, axes as specified
    np.testing.assert_allclose(rot[2] @ rot[2].T, np.eye(3), atol=1e-15)
    assert np.linalg.det(rot[2]) == pytest.approx(1.0, abs=1e-15)
    assert rot[2, 0] @ pos[2] == pytest.approx(np.linalg.norm(pos[2]), rel=1e-15)
    assert rot[2, 1] @ vel[2] > 0.0
    assert rot[2, 2] @ np.cross(pos[2], vel[2]) > 0.0


def test_kepler_frame_rates_match_finite_differences():
    el = elements(a=7500e3, e=0.1)
    h = 2.0
    kep = orb.kepler_orbit(el, 900.0 + h * np.arange(-2, 3))
    skew = -_d4(kep.rotation, h) @ kep.rotation[2].T
    assert abs(skew[2, 1]) < 1e-15 and abs(skew[0, 2]) < 1e-15
    assert skew[1, 0] == pytest.approx(kep.angular_velocity[2, 2], rel=1e-10)
    assert _d4(kep.angular_velocity[:, 2], h) == pytest.approx(
        kep.angular_acceleration[2, 2], rel=1e-8
    )


def test_orbit_kernel_table_interpolates_the_frame():
    from tetherdyn.environment.tables import lookup_1d

    el = elements(a=6620e3, e=0.02, inc=51.6)
    coarse = orb.kepler_orbit(el, orb.time_grid(3000.0, 10.0))
    t0, step, values = coarse.kernel_table()
    assert (t0, step) == (0.0, 10.0) and values.shape == (301, orb.ORBIT_TABLE_SIZE)
    out = np.empty(orb.ORBIT_TABLE_SIZE)
    # at a node: the stored quantities
    lookup_1d(t0, step, values, 1230.0, out)
    np.testing.assert_array_equal(
        out[orb.ORBIT_OMEGA : orb.ORBIT_OMEGA + 3], coarse.angular_velocity[123]
    )
    assert out[orb.ORBIT_GRADIENT + 1] == coarse.gravity_gradient[123, 1, 1]
    np.testing.assert_allclose(
        out[orb.ORBIT_EARTH_RATE : orb.ORBIT_EARTH_RATE + 3],
        atm.earth_rotation_orbital(coarse.rotation[123]),
        rtol=1e-15,
    )
    # between nodes: the linear-interpolation error bound w (1 - w) dt^2 / 2 max |f''|
    t_mid = 1234.5
    fine = orb.kepler_orbit(el, np.linspace(1230.0, 1240.0, 201))
    exact = orb.kepler_orbit(el, np.array([t_mid]))
    lookup_1d(t0, step, values, t_mid, out)
    w = (t_mid - 1230.0) / step
    for column, series, at_mid in (
        (orb.ORBIT_RADIUS, fine.radius, exact.radius[0]),
        (orb.ORBIT_OMEGA + 2, fine.frame_rate, exact.frame_rate[0]),
        (orb.ORBIT_ALPHA + 2, fine.angular_acceleration[:, 2], exact.angular_acceleration[0, 2]),
    ):
        curvature = np.max(np.abs(np.gradient(np.gradient(series, 0.05), 0.05)[2:-2]))
        bound = w * (1 - w) * step**2 / 2 * curvature
        assert 0.2 * bound < abs(out[column] - at_mid) <= 1.01 * bound
    # in numbers: the frame rate to 3e-7 of itself at a 10 s step (e = 0.02)
    assert out[orb.ORBIT_OMEGA + 2] == pytest.approx(exact.frame_rate[0], rel=5e-7)
    with pytest.raises(ValueError, match="outside the table grid"):
        lookup_1d(t0, step, values, 3000.5, out)


def test_environment_import_does_not_load_the_reference_libraries():
    import subprocess
    import sys

    code = (
        "import sys; import tetherdyn.environment.atmosphere, tetherdyn.environment.magnetic, "
        "tetherdyn.environment.orbit; "
        "print(sorted(m for m in ('pymsis', 'ppigrf', 'pandas', 'xarray', 'matplotlib') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_gravity_gradient_against_finite_differences():
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = rng.normal(size=3)
        x *= rng.uniform(6.6e6, 8e6) / np.linalg.norm(x)
        eps = 1.0
        fd = np.array(
            [
                (
                    orb.j2_acceleration(x + eps * np.eye(3)[j])
                    - orb.j2_acceleration(x - eps * np.eye(3)[j])
                )
                / (2 * eps)
                for j in range(3)
            ]
        ).T
        hess = orb.j2_gravity_gradient(x)
        assert np.max(np.abs(hess - fd)) < 1e-8 * np.max(np.abs(hess))
        np.testing.assert_allclose(hess, hess.T, atol=1e-25)
        # harmonic potential: traceless
        assert abs(np.trace(hess)) < 1e-12 * np.max(np.abs(hess))
    # J2 is about 1e-3 of the central gradient at LEO
    ratio = np.max(np.abs(orb.j2_gravity_gradient(x))) / np.max(
        np.abs(orb.central_gravity_gradient(x))
    )
    assert 1e-4 < ratio < 1e-2


def test_gravity_gradient_in_the_orbital_frame():
    el = elements(a=6620e3, e=0.01, inc=51.6)
    kep = orb.kepler_orbit(el, np.array([0.0, 2000.0]))
    g0 = EARTH_MU / kep.radius**3
    np.testing.assert_allclose(
        kep.gravity_gradient, np.einsum("n,ij->nij", g0, np.diag([2.0, -1.0, -1.0])), rtol=1e-15
    )
    # the J2 orbit's tensor: the central part plus C (d a_J2/dr) C^T
    j2o = orb.j2_orbit(el, 2000.0, 1000.0)
    rotated = orb.tensor_to_orbital(j2o.rotation, orb.gravity_gradient(j2o.position))
    np.testing.assert_allclose(j2o.gravity_gradient, rotated, rtol=1e-14, atol=0)
    g_c = EARTH_MU / j2o.radius[-1] ** 3
    diff = j2o.gravity_gradient[-1] - g_c * np.diag([2.0, -1.0, -1.0])
    assert 1e-4 < np.max(np.abs(diff)) / g_c < 1e-2


# ---------------------------------------------------------------------------------------------
# atmosphere: exponential


def test_exponential_density_is_exact():
    rho0, h0, scale = atm.DEFAULT_BAND
    assert atm.exponential_density(h0)[()] == rho0
    assert atm.exponential_density(h0 + scale)[()] == pytest.approx(rho0 / np.e, rel=1e-15)
    assert atm.exponential_density_at(h0 + 2 * scale, rho0, h0, scale) == pytest.approx(
        rho0 / np.e**2, rel=1e-15
    )
    bands = atm.EXPONENTIAL_BANDS
    np.testing.assert_array_equal(atm.piecewise_exponential_density(bands[:, 0]), bands[:, 1])
    # inside a band: the band's own law
    h = 242e3
    assert atm.piecewise_exponential_density(h)[()] == pytest.approx(
        2.789e-10 * np.exp(-(h - 200e3) / 37105.0), rel=1e-15
    )
    with pytest.raises(ValueError, match="altitude -5 m is outside the exponential table"):
        atm.piecewise_exponential_density(-5.0)


# ---------------------------------------------------------------------------------------------
# atmosphere: NRLMSIS


@pytest.fixture(scope="module")
def kepler_3h():
    el = elements(a=6620e3, e=0.001, inc=51.6, epoch="2024-06-21T00:00:00")
    return el, orb.kepler_orbit(el, orb.time_grid(10800.0, 10.0))


def test_msis_table_matches_direct_pymsis(kepler_3h):
    import pymsis

    el, kep = kepler_3h
    weather = atm.SpaceWeather(f107=180.0, f107a=160.0, ap=12.0)
    table = atm.msis_density_table(kep, weather)
    assert table.altitude[0] == 100e3 and table.altitude[-1] == 400e3
    rng = np.random.default_rng(11)
    n = 1500
    t = rng.uniform(0.0, 10800.0, n)
    h = rng.uniform(100e3, 400e3, n)
    # direct NRLMSIS at the orbit's sub-satellite point at t (evaluated afresh, not the table's)
    ref = orb.kepler_orbit(el, t)
    lat, lon, _ = earth.ecef_to_geodetic(earth.eci_to_ecef(ref.position, earth.gmst(el.epoch, t)))
    direct = pymsis.calculate(
        earth.epoch_times(el.epoch, t),
        np.degrees(lon),
        np.degrees(lat),
        h / 1000.0,
        np.full(n, 180.0),
        np.full(n, 160.0),
        np.full((n, 7), 12.0),
    )[:, 0]
    err = np.abs(table.density(t, h) / direct - 1.0)
    assert np.max(err) < 1e-3
    # the points are between nodes, and the lookup does interpolate (nodes are exact)
    k = rng.integers(0, table.time.size, 50)
    j = rng.integers(0, table.altitude.size, 50)
    np.testing.assert_allclose(
        table.density(table.time[k], table.altitude[j]), np.exp(table.log_density[k, j]), rtol=1e-14
    )
    # the compiled lookup is the same interpolation
    args = table.kernel_args()
    assert atm.table_density(*args, t[0], h[0]) == pytest.approx(
        table.density(t[0], h[0])[()], rel=1e-15
    )


def test_msis_density_wrapper_is_pymsis(kepler_3h):
    import pymsis

    el, _ = kepler_3h
    rho = atm.msis_density(el.epoch, [0.0, 3600.0], [0.3, -0.5], [1.0, -2.0], [250e3, 180e3])
    raw = pymsis.calculate(
        earth.epoch_times(el.epoch, [0.0, 3600.0]),
        np.degrees([1.0, -2.0]),
        np.degrees([0.3, -0.5]),
        [250.0, 180.0],
        [150.0, 150.0],
        [150.0, 150.0],
        np.full((2, 7), 4.0),
    )[:, 0]
    np.testing.assert_array_equal(rho, raw)
    # density falls with altitude; more solar flux, denser thermosphere
    hot = atm.msis_density(el.epoch, 0.0, 0.3, 1.0, 250e3, atm.SpaceWeather(250.0, 250.0))
    assert rho[0] < rho[1] and hot > rho[0]


def test_storm_time_ap_accepted():
    weather = atm.SpaceWeather(ap=(50, 80, 60, 40, 30, 20, 10))
    assert weather.storm_time and weather.ap_array().shape == (7,)
    quiet = atm.msis_density(EPOCH, 0.0, 0.5, 0.2, 300e3)
    storm = atm.msis_density(EPOCH, 0.0, 0.5, 0.2, 300e3, weather)
    assert storm > quiet


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"f107": -10.0}, r"f107 = -10 sfu is outside the accepted range \(0, 500\] sfu"),
        ({"f107a": 900.0}, r"f107a = 900 sfu is outside the accepted range \(0, 500\] sfu"),
        ({"ap": 401.0}, r"ap = 401 is outside the accepted range \[0, 400\]"),
        ({"ap": -1.0}, r"ap = -1 is outside the accepted range \[0, 400\]"),
        ({"ap": (4, 4, 4, 4, 4, 4, 999)}, r"ap = 999 is outside"),
        ({"ap": (4, 4, 4)}, "ap must be one daily value or 7 values, got 3"),
    ],
)
def test_space_weather_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        atm.SpaceWeather(**kwargs)


def test_msis_out_of_range_refused(kepler_3h):
    _, kep = kepler_3h
    with pytest.raises(
        ValueError, match=r"epoch 1950-01-01T00:00:00.* outside the NRLMSIS range 1957-10-01"
    ):
        atm.msis_density("1950-01-01", 0.0, 0.0, 0.0, 200e3)
    with pytest.raises(ValueError, match=r"altitude 1.2e\+06 m is outside the NRLMSIS range"):
        atm.msis_density(EPOCH, 0.0, 0.0, 0.0, 1200e3)
    table = atm.msis_density_table(
        orb.kepler_orbit(kep.elements, orb.time_grid(600.0, 10.0)), altitude_min=200e3,
        altitude_max=300e3, altitude_step=1e3,
    )  # fmt: skip
    with pytest.raises(
        ValueError,
        match=r"altitude 350000 m is outside the density table's altitudes 200000 m to 300000 m",
    ):
        table.density(100.0, 350e3)
    with pytest.raises(ValueError, match=r"time 700 s is outside the density table 0 s to 600 s"):
        table.density(700.0, 250e3)
    with pytest.raises(ValueError, match="outside the table grid"):
        atm.table_density(*table.kernel_args(), 100.0, 150e3)


def test_node_altitude_against_the_geodetic_conversion():
    # reference point at about 45 deg latitude on a 51.6 deg orbit, nodes 100 km away
    el = elements(a=6620e3, e=0.0, inc=51.6, argp=0.0, nu=1.1)
    kep = orb.kepler_orbit(el, np.array([0.0]))
    rot, pos = kep.rotation[0], kep.position[0]
    _, _, h_ref = earth.ecef_to_geodetic(pos)  # ECI = ECEF at GMST 0: heights do not care
    lat_ref, _, _ = earth.ecef_to_geodetic(pos)
    assert 40 * DEG < lat_ref < 50 * DEG
    rng = np.random.default_rng(2)
    errors, naive = [], []
    for offset in rng.uniform(-100e3, 100e3, (40, 3)):
        _, _, h_exact = earth.ecef_to_geodetic(pos + offset @ rot)
        h = atm.node_altitude(h_ref, kep.radius[0], rot[:, 2].copy(), *offset)
        errors.append(h - h_exact)
        naive.append(
            h_ref
            + np.linalg.norm(kep.radius[0] * np.array([1, 0, 0]) + offset)
            - kep.radius[0]
            - h_exact
        )
    assert np.max(np.abs(errors)) < 2.0
    # without the ellipsoid term the error would be hundreds of metres
    assert np.max(np.abs(naive)) > 100.0
    # along the vertical: exactly the radial offset
    assert atm.node_altitude(250e3, 6620e3, rot[:, 2].copy(), 10e3, 0.0, 0.0) == pytest.approx(
        260e3, abs=1e-6
    )


# ---------------------------------------------------------------------------------------------
# atmosphere: co-rotating wind


def test_relative_wind_matches_direct_eci_computation():
    el = elements(a=6620e3, e=0.02, inc=60.0)
    h = 2.0
    t = 500.0 + h * np.arange(-2, 3)
    pos, vel = orb.propagate_state(
        *orb.elements_to_state(el), np.concatenate([[0.0], t]), rtol=1e-13
    )
    pos, vel = pos[1:], vel[1:]
    acc = orb.gravity_acceleration(pos)
    jerk = np.einsum("nij,nj->ni", orb.gravity_gradient(pos), vel)
    rot, omega, _ = orb.orbital_frame(pos, vel, acc, jerk)
    rng = np.random.default_rng(8)
    rho0 = rng.uniform(-50e3, 50e3, (6, 3))
    rho_dot = rng.uniform(-5.0, 5.0, (6, 3))
    # the nodes in ECI, r_ref + C^T rho(t), differentiated in time
    nodes = np.array([pos[k] + (rho0 + rho_dot * (t[k] - t[2])) @ rot[k] for k in range(5)])
    v_eci = _d4(nodes, h)
    r_eci = nodes[2]
    want = orb.to_orbital(rot[2], v_eci - atm.corotation_velocity(r_eci))
    out = np.empty((6, 3))
    atm.relative_velocity(
        atm.earth_rotation_orbital(rot[2]),
        orb.to_orbital(rot[2], pos[2]),
        orb.to_orbital(rot[2], vel[2]),
        omega[2],
        rho0,
        rho_dot,
        out,
    )
    np.testing.assert_allclose(out, want, rtol=0, atol=1e-6)  # of about 7.6 km/s
    # the wind is about 0.5 km/s of the 7.7 km/s at this inclination
    wind = np.linalg.norm(atm.corotation_velocity(pos[2]))
    assert 0.3e3 < wind < 0.5e3


# ---------------------------------------------------------------------------------------------
# drag


def _fd_jacobian(func, v, eps=1e-4):
    cols = []
    for j in range(3):
        dv = np.zeros_like(v)
        dv[..., j] = eps
        cols.append((func(v + dv) - func(v - dv)) / (2 * eps))
    return np.stack(cols, axis=-1)


def test_cylinder_drag_force_jacobian_and_power():
    rng = np.random.default_rng(4)
    n = 20
    rho = rng.uniform(1e-12, 1e-9, n)
    vel = rng.normal(0.0, 5e3, (n, 3))
    tan = rng.normal(size=(n, 3))
    d = atm.tether_diameter(3.14e-6)
    assert d == pytest.approx(2.0e-3, rel=1e-3)  # the paper's tether: 2 mm

    def force_of(v):
        f = np.empty((n, 3))
        atm.cylinder_drag(rho, 2.2, d, v, tan, f, np.empty((n, 3, 3)))
        return f

    force = np.empty((n, 3))
    jac = np.empty((n, 3, 3))
    atm.cylinder_drag(rho, 2.2, d, vel, tan, force, jac)
    fd = _fd_jacobian(force_of, vel)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-9 * np.max(np.abs(jac)))
    t_hat = tan / np.linalg.norm(tan, axis=1, keepdims=True)
    assert np.max(np.abs(np.sum(force * t_hat, axis=1))) < 1e-12 * np.max(np.abs(force))
    assert np.all(np.sum(force * vel, axis=1) <= 0.0)
    # magnitude: 1/2 rho C_D d |v_perp|^2
    v_perp = vel - np.sum(vel * t_hat, axis=1, keepdims=True) * t_hat
    np.testing.assert_allclose(
        np.linalg.norm(force, axis=1), 0.5 * rho * 2.2 * d * np.sum(v_perp**2, axis=1), rtol=1e-12
    )
    # flow along the tether: no drag, no Jacobian blow-up
    atm.cylinder_drag(rho[:1], 2.2, d, t_hat[:1] * 7e3, t_hat[:1], force[:1], jac[:1])
    assert np.max(np.abs(force[0])) < 1e-12 and np.all(np.isfinite(jac[0]))


def test_body_drag_force_jacobian_and_power():
    rng = np.random.default_rng(6)
    area = np.pi * 0.5**2
    for _ in range(5):
        vel = rng.normal(0.0, 5e3, 3)
        force = np.empty(3)
        jac = np.empty((3, 3))
        atm.body_drag(3e-11, 2.2, area, vel, force, jac)

        def force_of(v):
            f = np.empty(3)
            atm.body_drag(3e-11, 2.2, area, v, f, np.empty((3, 3)))
            return f

        np.testing.assert_allclose(jac, _fd_jacobian(force_of, vel), rtol=1e-6)
        assert force @ vel < 0.0
        np.testing.assert_allclose(force, -0.5 * 3e-11 * 2.2 * area * np.linalg.norm(vel) * vel)


def test_hyperthermal_drag_coefficients():
    # atomic oxygen on a 300 K wall at 7.7 km/s
    s_w = 7.7e3 / np.sqrt(2 * 1.380649e-23 * 300.0 / (16 * 1.66053907e-27))
    assert s_w == pytest.approx(13.8, abs=0.1)
    assert atm.hyperthermal_drag_coefficient("cylinder", s_w) == pytest.approx(2.10, abs=0.005)
    assert atm.hyperthermal_drag_coefficient("sphere", s_w) == pytest.approx(2.09, abs=0.005)
    assert atm.hyperthermal_drag_coefficient("plate", 1e9) == pytest.approx(2.0, abs=1e-8)
    assert atm.DEFAULT_TETHER_DRAG_COEFFICIENT == atm.DEFAULT_BODY_DRAG_COEFFICIENT == 2.2


# ---------------------------------------------------------------------------------------------
# magnetic field


@pytest.mark.parametrize(("inclination", "sign"), [(0.0, 1.0), (np.pi, -1.0)])
def test_aligned_dipole_in_an_equatorial_orbit(inclination, sign):
    el = orb.circular_orbit(6620e3, inclination)
    kep = orb.kepler_orbit(el, np.linspace(0.0, 6000.0, 13))
    b_eci = mag.dipole_field(kep.position, mag.aligned_dipole_moment())
    b_orb = orb.to_orbital(kep.rotation, b_eci)
    want = mag.DIPOLE_B0 * (EARTH_RADIUS / 6620e3) ** 3
    np.testing.assert_allclose(b_orb[:, 2], sign * want, rtol=1e-14)
    np.testing.assert_allclose(b_orb[:, :2], 0.0, atol=1e-12 * want)
    # compiled version agrees
    out = np.empty(3)
    mag.dipole_field_at(kep.position[3], mag.aligned_dipole_moment(), out)
    np.testing.assert_allclose(out, b_eci[3], rtol=1e-14)


def test_igrf_wrapper_against_ppigrf_geodetic():
    import ppigrf

    rng = np.random.default_rng(9)
    lat = rng.uniform(-1.4, 1.4, 30)
    lon = rng.uniform(-np.pi, np.pi, 30)
    h = rng.uniform(150e3, 500e3, 30)
    pos = earth.geodetic_to_ecef(lat, lon, h)
    ours = mag.igrf_field_ecef(EPOCH, pos)
    be, bn, bu = ppigrf.igrf(
        np.degrees(lon), np.degrees(lat), h / 1000.0, dt.datetime(2025, 6, 21, 6, 30)
    )
    be, bn, bu = (np.asarray(b).ravel() * 1e-9 for b in (be, bn, bu))
    east = np.stack([-np.sin(lon), np.cos(lon), 0 * lon], axis=1)
    north = np.stack([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)], axis=1)
    up = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=1)
    want = be[:, None] * east + bn[:, None] * north + bu[:, None] * up
    err = np.linalg.norm(ours - want, axis=1) / np.linalg.norm(want, axis=1)
    assert np.max(err) < 1e-6  # ppigrf's own geodetic conversion is a series to e^8
    assert (
        15e-6 < np.min(np.linalg.norm(ours, axis=1))
        and np.max(np.linalg.norm(ours, axis=1)) < 65e-6
    )


def test_igrf_table_matches_direct_calls(kepler_3h):
    el, kep = kepler_3h
    table = mag.igrf_field_table(kep)
    rng = np.random.default_rng(12)
    n = 400
    t = rng.uniform(0.0, 10800.0, n)
    x = rng.uniform(-120e3, 120e3, n)
    ref = orb.kepler_orbit(el, t)
    points = ref.position + x[:, None] * ref.rotation[:, 0, :]
    direct = orb.to_orbital(ref.rotation, mag.igrf_field(el.epoch, t, points))
    got = table.field_at(t, x)
    err = np.linalg.norm(got - direct, axis=1) / np.linalg.norm(direct, axis=1)
    assert np.max(err) < 1e-3
    out = np.empty(3)
    mag.table_field(*table.kernel_args(), t[0], x[0], out)
    np.testing.assert_allclose(out, got[0], rtol=1e-14)
    with pytest.raises(
        ValueError, match=r"radial offset 200000 m is outside the field table -120000 m to 120000 m"
    ):
        table.field_at(100.0, 200e3)


def test_igrf_dipole_part_is_the_dipole_model():
    k = mag.igrf_dipole_moment(EPOCH)
    # IGRF-2025: a^3 |g1| / R_E^3 about 2.96e-5 T, pointing to the south
    assert np.linalg.norm(k) / EARTH_RADIUS**3 == pytest.approx(2.96e-5, rel=5e-3)
    assert k[2] < 0.0
    rng = np.random.default_rng(10)
    direction = rng.normal(size=(5, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    deviation = []
    for scale in (1.05, 10.0, 100.0):
        p = direction * scale * EARTH_RADIUS
        dip = mag.dipole_field(p, k)
        n1 = mag.igrf_field_ecef(EPOCH, p, max_degree=1)
        np.testing.assert_allclose(n1, dip, rtol=1e-12, atol=1e-15 * np.max(np.abs(dip)))
        full = mag.igrf_field_ecef(EPOCH, p)
        deviation.append(np.max(np.linalg.norm(full - dip, axis=1) / np.linalg.norm(dip, axis=1)))
    # the non-dipole terms fall off at least one power of r faster
    assert deviation[1] < 0.05 and deviation[2] < 0.005
    assert deviation[1] / deviation[2] == pytest.approx(10.0, rel=0.2)
    assert deviation[0] > 0.05


def test_igrf_epoch_refused():
    with pytest.raises(
        ValueError,
        match=r"epoch 2031-01-01T00:00:00.* outside the IGRF-14 range 1900-01-01 to 2030-01-01",
    ):
        mag.igrf_field_ecef("2031-01-01", np.array([7e6, 0.0, 0.0]))


# ---------------------------------------------------------------------------------------------
# Lorentz force


def test_lorentz_force_sign_and_work_rate():
    # vertical tether (main body below, subsatellite above) in a prograde equatorial orbit:
    # v along +Y (east), B along +Z (north); the motional EMF (v x B) . dl > 0 drives the
    # current up (I > 0, main body -> subsatellite), and the force is a drag along -Y
    n, length, b, v = 4, 20e3, 2.5e-5, 7.5e3
    seg = np.tile([length / n, 0.0, 0.0], (n, 1))
    field = np.tile([0.0, 0.0, b], (n, 1))
    vel = np.tile([0.0, v, 0.0], (n, 1))
    emf = mag.motional_emf(seg, vel, field)
    assert emf == pytest.approx(v * b * length, rel=1e-14)
    current = 2.0
    force = np.empty((n, 3))
    mag.lorentz_force(current, seg, field, force)
    np.testing.assert_allclose(force.sum(axis=0), [0.0, -current * length * b, 0.0], atol=1e-12)
    power = mag.lorentz_power(force, vel)
    assert power == pytest.approx(-current * emf, rel=1e-14) and power < 0.0
    # generally: F perpendicular to dl and B, and F . v = -I (v x B) . dl
    rng = np.random.default_rng(1)
    seg, field, vel = rng.normal(size=(3, 7, 3))
    mag.lorentz_force(-1.5, seg, field, force := np.empty((7, 3)))
    assert np.max(np.abs(np.sum(force * seg, axis=1))) < 1e-12
    assert np.max(np.abs(np.sum(force * field, axis=1))) < 1e-12
    assert mag.lorentz_power(force, vel) == pytest.approx(
        1.5 * mag.motional_emf(seg, vel, field), rel=1e-12
    )
