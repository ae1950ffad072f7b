"""The eccentric reference orbit (``orbit.eccentricity > 0``): the frame's energy balance, the
rigid-rod limit, the Kepler state, and the circular specialization untouched.

The kernels fly the orbital frame of the system's centre of mass on a Kepler orbit
(docs/model.md, eccentric orbit): frame rate nu', angular acceleration nu'' (the Euler
term), gravity gradient mu/R^3 with mu = Omega^2 a^3 (Omega = ``system.orbit_rate``, the
mean motion).  H_hat is no longer constant; ``frame_work`` integrates its rate dH_hat/dt =
sum m [nu'' (v_X Y - v_Y X_abs) + dV/dt], so H_hat(t) - H_hat(0) = frame_work with the reel
locked.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tetherdyn.config import load_scenario
from tetherdyn.environment.orbit import (
    eccentric_to_true_anomaly,
    solve_kepler,
    true_to_mean_anomaly,
)
from tetherdyn.physics import environment
from tetherdyn.simulate import simulate

E = 0.05
A = 7.0e6  # m; with mu = Omega^2 a^3 only a/R enters the kernels
OMEGA = 1.18e-3  # rad/s, the scenario's orbit_rate (mean motion)


def _stationkeep(scheme: str, dt: float, hours: float = 3.0, extra=()):
    sc = load_scenario(
        "stationkeep",
        [
            "initial.length=10km",
            f"run.duration={hours * 3600.0}",
            "output.interval=60",
            f"orbit.eccentricity={E}",
            f"orbit.semi_major_axis={A}",
            f'numerics.scheme="{scheme}"',
            "numerics.dx=1000",
            f"numerics.dt={dt}",
            "initial.v_amplitude=1.0",
            *extra,
        ],
    )
    result = simulate(sc)
    assert result.status == "completed", result.message
    return result


def _balance(result) -> tuple[float, float]:
    h = result.series["modified_hamiltonian"]
    w = result.series["frame_work"]
    return float(np.max(np.abs(h - h[0] - w))), float(np.ptp(h))


@pytest.mark.parametrize(
    ("scheme", "dts"),
    [
        ("explicit", (0.146, 0.073)),
        pytest.param("imex", (1.0, 0.5), marks=pytest.mark.slow),
    ],
)
def test_frame_work_closes_the_energy_balance_at_second_order(scheme, dts):
    """H_hat - H_hat(0) = frame_work, stationkeeping 3 h at 10 km on e = 0.05, v excited.

    Measured: explicit 1.1e-4, 2.8e-5, 7.0e-6 J for dt = 0.146, 0.073, 0.0365 s (order 2.0)
    of a 36006 J swing of H_hat; imex 4.7e-3, 1.2e-3, 3.1e-4 J for dt = 1, 0.5, 0.25 s.
    """
    errors = []
    for dt in dts:
        err, swing = _balance(_stationkeep(scheme, dt))
        assert swing > 1e4  # the frame does change H_hat: the balance is not trivial
        assert err < 1e-5 * swing, (dt, err, swing)
        errors.append(err)
    order = math.log(errors[0] / errors[1]) / math.log(dts[0] / dts[1])
    assert abs(order - 2.0) < 0.3, (errors, order)


def _kepler(t):
    mu = OMEGA**2 * A**3
    p = A * (1 - E * E)
    h = math.sqrt(mu * p)
    big_e = solve_kepler(OMEGA * np.asarray(t), E)
    nu = eccentric_to_true_anomaly(big_e, E)
    radius = A * (1 - E * np.cos(big_e))
    nu_dot = h / radius**2
    r_dot = mu / h * E * np.sin(nu)
    return radius, nu, nu_dot, -2 * nu_dot * r_dot / radius, mu / radius**3


def test_libration_follows_the_rigid_rod_on_the_eccentric_orbit():
    """A short, stiff tether (10 km, string modes far above the orbit rate) librates as the
    rigid rod theta'' = -nu'' - 3 (mu/R^3) sin(theta) cos(theta), integrated with solve_ivp
    on the Kepler orbit of the standalone orbit module: within 1 % of the amplitude over
    3 h (measured 0.33 %; the circular orbit's pitch would be off by the forcing itself)."""
    result = _stationkeep("explicit", 0.146)
    t = result.time
    theta = result.series["libration"]
    rate = result.series["libration_rate"]

    def rod(time, y):
        _, _, _, nu_ddot, k = _kepler(time)
        return [y[1], -nu_ddot - 3 * k * math.sin(y[0]) * math.cos(y[0])]

    sol = solve_ivp(
        rod, (0.0, t[-1]), [theta[0], rate[0]], t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853"
    )
    amplitude = np.max(np.abs(sol.y[0]))
    assert np.max(np.abs(sol.y[0] - theta)) < 0.01 * amplitude
    # the eccentric forcing matters: the circular rod departs by far more than that
    circ = solve_ivp(
        lambda time, y: [y[1], -3 * OMEGA**2 * math.sin(y[0]) * math.cos(y[0])],
        (0.0, t[-1]),
        [theta[0], rate[0]],
        t_eval=t,
        rtol=1e-11,
        atol=1e-13,
    )
    assert np.max(np.abs(circ.y[0] - theta)) > 0.1 * amplitude


def test_kepler_state_of_the_kernels_matches_the_orbit_module():
    """``environment.kepler_state`` (compiled, dimensionless) against the standalone Kepler
    solution: R, nu, nu', nu'' at sampled times, to 1e-12 relative."""
    # the initial true anomaly 0.7 rad: the standalone solution from its mean anomaly
    orbit = environment.kepler_vector(OMEGA, E, float(true_to_mean_anomaly(0.7, E)), A)
    m0 = orbit[environment.KEPLER_MEAN_ANOMALY]
    for t in np.linspace(0.0, 2 * math.pi / OMEGA, 7):
        radius, nu, nu_dot, nu_ddot, _ = environment.kepler_state(t, orbit)
        big_e = solve_kepler(m0 + OMEGA * t, E)
        ref_nu = float(eccentric_to_true_anomaly(big_e, E))
        ref = _kepler(t + m0 / OMEGA)
        assert radius == pytest.approx(ref[0], rel=1e-12)
        assert math.remainder(nu - ref_nu, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        assert nu_dot == pytest.approx(ref[2], rel=1e-12)
        assert nu_ddot == pytest.approx(ref[3], rel=1e-9, abs=1e-14 * OMEGA**2)
    assert environment.kepler_state(0.0, orbit)[1] == pytest.approx(0.7, abs=1e-13)


def test_small_eccentricity_approaches_the_circular_run():
    """The eccentric kernels at e = 1e-7 give the circular run's libration to O(e)."""
    ecc = load_scenario(
        "stationkeep",
        [
            "initial.length=10km",
            "run.duration=3600",
            "output.interval=60",
            "orbit.eccentricity=1e-7",
            "numerics.dx=1000",
            "numerics.dt=0.146",
        ],
    )
    circ = load_scenario(
        "stationkeep",
        [
            "initial.length=10km",
            "run.duration=3600",
            "output.interval=60",
            "numerics.dx=1000",
            "numerics.dt=0.146",
        ],
    )
    a, b = simulate(ecc), simulate(circ)
    assert np.all(b.series["frame_work"] == 0.0)
    lib_a, lib_b = a.series["libration"], b.series["libration"]
    assert np.max(np.abs(lib_a - lib_b)) < 1e-5 * np.max(np.abs(lib_b))
    assert np.max(np.abs(lib_a - lib_b)) > 0.0  # the eccentric kernels did run


def test_energy_balance_while_deploying_on_the_eccentric_orbit():
    """With the reel moving on e = 0.05: H_hat(t) - H_hat(0) + reel_work - energy_inflow =
    frame_work (the frame's work on the deployed mass and on the material reeled out at O),
    the reel paying out at 10 m/s for 600 s from 10 km on dx = 250 m.  Within 1e-5 of
    |reel_work| (1.4e5 J, the energy scale of a deployment; the frame's work is 18373 J of
    it), and within 1e-6 of it of the residual of the same run on the circular orbit (the
    moving boundary's own residual, docs/validation_deploy_retrieve.md).

    Measured: 0.718 J eccentric, 0.693 J circular (5.1e-6 of the scale); their difference
    0.60, 0.16, 0.025 J at dx = 1000, 500, 250 m."""

    def residual(extra):
        sc = load_scenario(
            "deploy",
            [
                "numerics.dx=250",
                "run.duration=600",
                'control.law="prescribed_rate"',
                "control.rate=10",
                "initial.length_rate=10",
                "initial.libration_deg=5",
                f"orbit.semi_major_axis={A}",
                *extra,
            ],
        )
        r = simulate(sc)
        assert r.status == "completed", r.message
        s = r.series
        h = s["modified_hamiltonian"]
        return (h - h[0]) + s["reel_work"] - s["energy_inflow"] - s["frame_work"], s

    ecc, s = residual([f"orbit.eccentricity={E}", "orbit.true_anomaly_deg=60"])
    circ, _ = residual([])
    scale = abs(s["reel_work"][-1])
    assert abs(s["frame_work"][-1]) > 0.05 * scale  # work the balance has to account for
    assert np.max(np.abs(ecc)) <= 1e-5 * scale, np.max(np.abs(ecc)) / scale
    assert np.max(np.abs(ecc - circ)) <= 1e-6 * scale, np.max(np.abs(ecc - circ)) / scale
