"""The classic deployment/retrieval laws: analytic checks on coarse grids.

* exponential_rate (Kissel-type): l(t) = l0 exp(+-c Omega t) to round-off (the step is the
  exact solution of l' = +-c Omega l), then held at the target;
* reference_profile: the quintic and cosine profiles start and end at rest at l0, l1; the
  rate loop's tracking error is e0 exp(-k t) (to round-off), so the bound on it after a
  given time falls with the gain k;
* rupp_tension at stationkeeping: the in-plane closed-loop roots identified from a
  small-perturbation run (a linear map fitted to the recorded l, l', Theta, Theta')
  against the roots of the linearized rigid-tether model
  (1 + mu) s^4 + b s^3 + (a + 7 + 3 mu) s^2 + 3 b s + 3 a = 0 (tau = Omega t); and the
  Routh-Hurwitz statement that the model is damped exactly for a > 0, b > 0;
* settings: an unknown key names the law and lists its keys, an out-of-range gain names
  the range, and the CLI refuses both with exit code 2 and one line.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tetherdyn import ConfigError
from tetherdyn.config import load_scenario
from tetherdyn.control.reference_profile import profile
from tetherdyn.simulate import simulate
from tetherdyn.stability import rupp_point_mass_roots

CLI = str(Path(sys.executable).with_name("tetherdyn"))
QUIET = ["initial.libration_deg=0", "initial.v_amplitude=0", "initial.u_factor=1"]
COARSE = ["numerics.dx=1000", "output.interval=10", *QUIET]

# Table 1: subsatellite mass and orbit rate
M_S, OMEGA = 500.0, 0.00118


# --------------------------------------------------------------------------------------
# exponential (Kissel-type) rate law
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(("l0", "target", "sign"), [(10e3, 10.5e3, 1.0), (12e3, 11.4e3, -1.0)])
def test_exponential_law_follows_l0_exp_c_omega_t_then_holds(l0, target, sign):
    """k = c Omega = 2e-4 1/s: 10 km -> 10.5 km in ln(1.05)/k = 244 s (deployment), and
    12 km -> 11.4 km in ln(12/11.4)/k = 256 s (retrieval); held for the rest of 600 s.

    The reel stops at once at the target (from 2.1 m/s): the tension wave that sends lets
    the transverse slopes raise the explicit scheme's effective Courant number above 1 at
    the paper's 0.997 (the run stops as diverged at 318 s), so the run uses Courant 0.8."""
    k = 2e-4
    sc = load_scenario(
        "stationkeep",
        [
            *COARSE,
            'control.law="exponential_rate"',
            f"control.rate_constant={k}",
            f"control.target_length={target}",
            f"initial.length={l0}",
            f"initial.length_rate={sign * k * l0}",
            "numerics.courant=0.8",
            "run.duration=600",
        ],
    )
    r = simulate(sc)
    assert r.status == "completed", r.message
    t, length = r.time, r.series["length"]
    t_stop = np.log(target / l0) / (sign * k)
    before = t < t_stop - 1.0
    expected = l0 * np.exp(sign * k * t[before])
    np.testing.assert_allclose(length[before], expected, rtol=1e-12)
    assert np.all(length[t > t_stop] == target)
    rate = r.series["length_rate"]
    np.testing.assert_allclose(rate[before][1:], sign * k * length[before][1:], rtol=1e-3)
    assert np.all(rate[t > t_stop + 1.0] == 0.0)


# --------------------------------------------------------------------------------------
# smooth reference profile, rate loop
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(("shape", "code"), [("quintic", 0.0), ("cosine", 1.0)])
def test_profiles_start_and_end_at_rest_and_match_their_closed_forms(shape, code):
    l0, l1, t0, T = 10.0, 100.0, 5.0, 50.0
    for t in (0.0, t0):
        assert profile(code, l0, l1, t0, T, t) == (l0, 0.0)
    assert profile(code, l0, l1, t0, T, t0 + T) == (l1, 0.0)
    mid, rate = profile(code, l0, l1, t0, T, t0 + T / 2)
    assert mid == pytest.approx(0.5 * (l0 + l1), rel=1e-14)
    peak = 15 / 8 if shape == "quintic" else np.pi / 2  # peak rate / ((l1 - l0) / T)
    assert rate == pytest.approx(peak * (l1 - l0) / T, rel=1e-14)
    # the rate is the derivative of the profile (central difference)
    h = 1e-4
    for s in (0.1, 0.37, 0.8):
        t = t0 + s * T
        a, _ = profile(code, l0, l1, t0, T, t - h)
        b, _ = profile(code, l0, l1, t0, T, t + h)
        assert profile(code, l0, l1, t0, T, t)[1] == pytest.approx((b - a) / (2 * h), rel=1e-7)


def _tracking(gain: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start 200 m short of the reference (initial 10 km, l0 = 10.2 km), profile to 11 km
    over 1200 s; returns (t, l, l_ref) in SI."""
    l0, l1, T = 10.2e3, 11e3, 1200.0
    sc = load_scenario(
        "stationkeep",
        [
            *COARSE,
            'control.law="reference_profile"',
            f"control.start_length={l0}",
            f"control.target_length={l1}",
            f"control.duration={T}",
            f"control.gain={gain}",
            "initial.length=10km",
            f"initial.length_rate={gain * 200.0}",
            "run.duration=1500",
        ],
    )
    r = simulate(sc)
    assert r.status == "completed", r.message
    ref = np.array([profile(0.0, l0, l1, 0.0, T, t)[0] for t in r.time])
    return r.time, r.series["length"], ref


def test_reference_profile_error_decays_as_e0_exp_minus_k_t_and_falls_with_the_gain():
    """The rate loop l'_cmd = l_ref' - k (l - l_ref): e(t) = e0 exp(-k t), e0 = -200 m, to
    round-off (measured 1e-10 m); the largest error after 300 s is 200 exp(-300 k) m."""
    worst = []
    for k in (0.005, 0.01, 0.02):
        t, length, ref = _tracking(k)
        err = length - ref
        np.testing.assert_allclose(err, -200.0 * np.exp(-k * t), rtol=0, atol=1e-6)
        late = t >= 300.0
        worst.append(np.max(np.abs(err[late])))
        assert worst[-1] <= 200.0 * np.exp(-k * 300.0) * (1 + 1e-6)
        assert ref[-1] == 11e3  # the profile has ended: the loop holds the target
    assert worst[0] > worst[1] > worst[2]


# --------------------------------------------------------------------------------------
# Rupp's tension law at stationkeeping
# --------------------------------------------------------------------------------------


# the linearized point-mass model's roots (units of Omega) live in tetherdyn.stability
rupp_linear_roots = rupp_point_mass_roots


def test_rupp_linear_model_is_damped_exactly_for_positive_gains():
    """Routh-Hurwitz: a > 0 and b > 0 <=> every root in the left half plane."""
    for a in (-0.5, 0.0, 0.2, 1.0, 5.0):
        for b in (-0.5, 0.0, 0.3, 2.0, 8.0):
            for mu in (0.0, 0.1):
                stable = bool(np.all(rupp_linear_roots(a, b, mu).real < -1e-9))
                assert stable is (a > 0 and b > 0), (a, b, mu)


def _identified_roots(t, x) -> np.ndarray:
    """Continuous-time eigenvalues (units of Omega) of the linear map x[n+1] = A x[n]."""
    A = x[:, 1:] @ np.linalg.pinv(x[:, :-1])
    dtau = float(np.median(np.diff(t))) * OMEGA
    return np.log(np.linalg.eigvals(A).astype(complex)) / dtau


def test_rupp_stationkeeping_roots_match_the_linearized_rigid_model():
    """10 km, a = 1, b = 2 (k1 = a m_S Omega^2, k2 = b m_S Omega), m_v = 50 kg (mu = 0.1),
    libration 1 deg at the start, a tether of 1/10 of Table 1's density (so that the rigid
    point-mass model applies; 4.7 kg of tether).  Linear model: s = -0.398 +- 0.524 i and
    -0.511 +- 2.457 i.  Measured from the run: -0.398 +- 0.525 i and -0.498 +- 2.459 i
    (frequencies within 0.2 %, damping within 0.2 % and 2.5 %); from 3 deg the damping
    of the fast mode differs by 6 % (the difference grows with the amplitude: nonlinear).
    With a tether 10x stiffer the identified roots change by < 0.1 %: the elasticity
    adds the fast longitudinal (reel-spring-subsatellite) modes but does not move these."""
    a, b, mv = 1.0, 2.0, 50.0
    sc = load_scenario(
        "stationkeep",
        [
            *COARSE,
            'control.law="rupp_tension"',
            "control.target_length=10km",
            f"control.stiffness={a * M_S * OMEGA**2}",
            f"control.damping={b * M_S * OMEGA}",
            f"control.virtual_mass={mv}",
            "initial.libration_deg=1",
            "system.linear_density=0.000471",
            "numerics.courant=0.9",
            "output.interval=20",
            "run.duration=20000",
        ],
    )
    r = simulate(sc)
    assert r.status == "completed", r.message
    t, lc = r.time, 10e3
    keep = t > 500.0
    x = np.vstack(
        [
            r.series["length"] / lc - 1,
            r.series["length_rate"] / (OMEGA * lc),
            r.series["libration"],
            r.series["libration_rate"] / OMEGA,
        ]
    )[:, keep]
    fit = sorted((s for s in _identified_roots(t[keep], x) if s.imag > 0), key=lambda s: s.imag)
    lin = sorted((s for s in rupp_linear_roots(a, b, mv / M_S) if s.imag > 0), key=lambda s: s.imag)
    assert len(fit) == 2
    for f, s in zip(fit, lin, strict=True):
        assert f.imag == pytest.approx(s.imag, rel=0.01), (fit, lin)
        assert f.real == pytest.approx(s.real, rel=0.05), (fit, lin)
    assert abs(np.degrees(r.series["libration"][-1])) < 0.01  # damped


def test_rupp_tracks_the_reference_profile_within_a_bound_that_falls_with_the_gain():
    """The tension loop along a quintic 10 km -> 12 km over 3000 s, critically damped
    (k2 = 2 sqrt(k1 m_S)): the largest |l - l_ref| falls with k1, within 5 times the
    quasi-static error (m_S + m_v) max|l_ref''| / k1 (max|l_ref''| = 5.77 (l1 - l0) / T^2
    = 1.28e-3 m/s^2): measured 375, 141, 39 m for k1 = 0.005, 0.02, 0.08 N/m against
    quasi-static 141, 35, 8.8 m (the loop's lag and the Coriolis coupling to the 6 deg of
    libration the profile excites add to it)."""
    l0, l1, T, mv = 10e3, 12e3, 3000.0, 50.0
    accel = 10 * np.sqrt(3) / 3 * (l1 - l0) / T**2
    worst = []
    for k1 in (0.005, 0.02, 0.08):
        sc = load_scenario(
            "stationkeep",
            [
                *COARSE,
                'control.law="rupp_tension"',
                f"control.start_length={l0}",
                f"control.target_length={l1}",
                f"control.duration={T}",
                f"control.stiffness={k1}",
                f"control.damping={2 * np.sqrt(k1 * M_S)}",
                f"control.virtual_mass={mv}",
                "run.duration=4000",
            ],
        )
        r = simulate(sc)
        assert r.status == "completed", r.message
        ref = np.array([profile(0.0, l0, l1, 0.0, T, t)[0] for t in r.time])
        err = np.abs(r.series["length"] - ref)
        worst.append(float(np.max(err)))
        assert worst[-1] <= 5 * (M_S + mv) * accel / k1, (k1, worst[-1])
    assert worst[0] > 2 * worst[1] > 4 * worst[2]


def test_rupp_holds_the_discrete_equilibrium_at_rest():
    """Started at rest in equilibrium at l_c, the commanded tension is the equilibrium
    reel force q_e, so the reel stays where it is: within 0.05 m over 1000 s (measured
    0.019 m, a residual force of 5e-6 N on the 50-kg virtual drum against the 21 N
    tension; without the equilibrium term the drum would leave at 0.4 m/s^2)."""
    sc = load_scenario(
        "stationkeep",
        [*COARSE, 'control.law="rupp_tension"', "control.target_length=10km", "run.duration=1000"],
    )
    r = simulate(sc)
    assert r.status == "completed", r.message
    assert np.max(np.abs(r.series["length"] - 10e3)) < 0.05


# --------------------------------------------------------------------------------------
# settings
# --------------------------------------------------------------------------------------


def test_unknown_key_names_the_law_and_lists_its_keys():
    with pytest.raises(ConfigError) as info:
        load_scenario(
            "stationkeep",
            ['control.law="rupp_tension"', "control.target_length=10km", "control.k=1"],
        )
    assert info.value.key == "control.k"
    reason = info.value.reason
    assert reason.startswith("not a setting of law 'rupp_tension' (its settings: ")
    for key in ("stiffness", "damping", "virtual_mass", "start_length", "duration"):
        assert key in reason
    with pytest.raises(ConfigError) as info:
        load_scenario(
            "stationkeep",
            ['control.law="exponential_rate"', "control.target_length=20km", "control.rate=1"],
        )
    assert info.value.reason == (
        "not a setting of law 'exponential_rate' "
        "(its settings: motor_efficiency, power_limit, rate_constant, rate_limit, rate_loop_gain, regenerative_efficiency, target_length, torque_limit)"
    )


@pytest.mark.parametrize(
    ("overrides", "key", "reason"),
    [
        (
            [
                'control.law="exponential_rate"',
                "control.target_length=20km",
                "control.rate_constant=0.5",
            ],
            "control.rate_constant",
            "0.5 is outside the allowed range (0, 0.01] 1/s",
        ),
        (
            ['control.law="rupp_tension"', "control.target_length=20km", "control.stiffness=-1"],
            "control.stiffness",
            "-1 is outside the allowed range [0, 1] N/m",
        ),
        (
            ['control.law="rupp_tension"', "control.target_length=20km", "control.damping=2000"],
            "control.damping",
            "2000 is outside the allowed range [0, 1000] N s/m",
        ),
        (
            [
                'control.law="reference_profile"',
                "control.start_length=10km",
                "control.target_length=20km",
                "control.duration=1h",
                "control.gain=3",
            ],
            "control.gain",
            "3 is outside the allowed range [0, 1] 1/s",
        ),
    ],
)
def test_out_of_range_gain_names_the_range(overrides, key, reason):
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", overrides)
    assert (info.value.key, info.value.reason) == (key, reason)


def test_profile_needs_start_and_duration_and_hold_gains_need_a_profile():
    base = ['control.law="rupp_tension"', "control.target_length=20km"]
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", [*base, "control.start_length=10km"])
    assert info.value.key == "control.duration"
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", [*base, "control.hold_damping=1"])
    assert info.value.key == "control.hold_damping"
    with pytest.raises(ConfigError) as info:
        load_scenario(
            "stationkeep", ['control.law="reference_profile"', "control.target_length=20km"]
        )
    assert info.value.reason.startswith("required by law 'reference_profile'")


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["control.k=1"], "not a setting of law 'rupp_tension'"),
        (["control.damping=-3"], "outside the allowed range [0, 1000] N s/m"),
    ],
)
def test_cli_refuses_bad_law_settings_with_exit_2_and_one_line(extra, needle):
    sets = ['control.law="rupp_tension"', "control.target_length=10km", *extra]
    args = [CLI, "run", "stationkeep"] + [a for s in sets for a in ("--set", s)]
    p = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
