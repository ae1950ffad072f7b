"""Reel control laws and the refusal of bad control input.

* prescribed_torque: the drum torque r_D T_e(l, 0) holds the static equilibrium at 10 km
  (Eqs. 2a, 6-7).  The constant-torque equilibrium is *unstable*: the gravity-gradient pull
  on the deployed mass grows with l (3 Omega^2 (m_S + rho l) per metre) while the drum's
  pull stays fixed.  A rigid two-degree-of-freedom model (reel coordinate l with all the
  inertia m_D/2 + rho L + m_S, libration Theta, the Coriolis coupling 2 Omega S with
  S = m_S l + rho l^2/2 and I = m_S l^2 + rho l^3/3) gives the growth rate s from
  M s^4 + (3 Omega^2 M - K + 4 Omega^2 S^2 / I) s^2 - 3 Omega^2 K = 0, K = 3 Omega^2 (m_S + rho l):
  s = 0.820 Omega = 9.68e-4 1/s at 10 km (without the Coriolis coupling 1.11e-3).
  So "stays near 10 km" is a statement over a finite time: the O(dx^2) mismatch between
  the continuum torque and the discrete equilibrium grows as e^{s t}.
* mission_function on a coarse mesh (dx = 1000 m) still reaches its targets.
* torque_limit saturates the drum torque.
* bad input is refused with ConfigError naming the key, and by the CLI with exit code 2
  and one line on stderr.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tetherdyn
from tetherdyn.analysis import equilibrium_tension_n
from tetherdyn.config import load_scenario
from tetherdyn.simulate import Result, simulate

HOUR = 3600.0
CLI = str(Path(sys.executable).with_name("tetherdyn"))

_CACHE: dict[str, Result] = {}


def _run(source: str, overrides: list[str]) -> Result:
    key = repr((source, overrides))
    if key not in _CACHE:
        _CACHE[key] = simulate(load_scenario(source, overrides))
    return _CACHE[key]


def _holding_torque(length: float = 10e3) -> float:
    """r_D T_e(l, x = 0), N m."""
    p = load_scenario("stationkeep").system
    return p.drum_radius * float(equilibrium_tension_n(p, length, 0.0))


def _torque_run(factor: float, duration: float = 2 * HOUR) -> Result:
    """10 km, discrete equilibrium at rest, constant drum torque factor * r_D T_e(10 km, 0)."""
    r = _run(
        "stationkeep",
        [
            "control.law=prescribed_torque",
            f"control.torque={factor * _holding_torque()!r}",
            "initial.libration_deg=0",
            "initial.v_amplitude=0",
            "initial.u_factor=1",
            f"run.duration={duration}",
            "output.interval=60",
        ],
    )
    assert r.status == "completed", r.message
    return r


# --------------------------------------------------------------------------------------
# prescribed torque
# --------------------------------------------------------------------------------------


def test_holding_torque_value():
    """r_D T_e(10 km, 0) = 21.886 N m (r_D = 1 m); the run's initial torque is that value."""
    assert _holding_torque() == pytest.approx(21.8856, rel=1e-4)
    r = _torque_run(1.0)
    assert r.series["torque"][0] == pytest.approx(_holding_torque(), rel=1e-12)


def test_equilibrium_torque_holds_the_length_for_an_hour():
    """|l - 10 km| <= 20 m (0.2 %) over the first hour (measured 7.6 m, outward)."""
    r = _torque_run(1.0)
    first_hour = r.time <= HOUR
    drift = np.abs(r.series["length"][first_hour] - 10e3).max()
    assert drift <= 20.0, drift


def test_analytic_holding_torque_matches_the_discrete_equilibrium():
    """The torque with zero drift, interpolated from runs at (1 +- 1e-4) r_D T_e, is r_D T_e
    within 2e-4 (measured 1 + 4.9e-5): the continuum Eq. (6)-(7) tension against the discrete
    model's work-conjugate reel force, an O(dx^2) difference."""
    delta = 1e-4
    i = int(np.searchsorted(_torque_run(1.0).time, HOUR))
    drift0 = _torque_run(1.0).series["length"][i] - 10e3
    response = (
        _torque_run(1 - delta).series["length"][i] - _torque_run(1 + delta).series["length"][i]
    ) / 2
    assert response > 0  # more torque -> shorter tether
    zero_drift = 1.0 + delta * drift0 / response
    assert abs(zero_drift - 1.0) <= 2e-4, zero_drift


def test_constant_torque_equilibrium_is_unstable_at_the_predicted_rate():
    """Antisymmetric response to +-1e-4 torque grows as e^{s t}; fitted over 1.25-2 h:
    s = 9.76e-4 1/s, predicted 9.68e-4 (two-DOF model, module docstring): within 3 %."""
    p = load_scenario("stationkeep").system
    omega, m_s, rho, length = p.orbit_rate, p.subsatellite_mass, p.linear_density, 10e3
    inertia_l = p.drum_mass / 2 + rho * p.tether_length + m_s
    k = 3 * omega**2 * (m_s + rho * length)
    first = m_s * length + rho * length**2 / 2
    second = m_s * length**2 + rho * length**3 / 3
    b = 3 * omega**2 * inertia_l - k + 4 * omega**2 * first**2 / second
    c = -3 * omega**2 * k
    predicted = math.sqrt((-b + math.sqrt(b * b - 4 * inertia_l * c)) / (2 * inertia_l))
    assert predicted == pytest.approx(0.820 * omega, rel=2e-3)
    plus, minus = _torque_run(1 + 1e-4), _torque_run(1 - 1e-4)
    t = plus.time
    a = (minus.series["length"] - plus.series["length"]) / 2
    sel = (t >= 1.25 * HOUR) & (t <= 2 * HOUR)
    assert np.all(a[sel] > 0)
    measured = np.polyfit(t[sel], np.log(a[sel]), 1)[0]
    assert measured == pytest.approx(predicted, rel=0.03), (measured, predicted)


def test_larger_torque_reels_the_tether_in():
    """1.1 r_D T_e: l' < 0 throughout the first 30 min, l down by > 1 km (measured 1.98 km).

    Run for 30 min only: uncontrolled, the fast reel-in pumps the libration (it exceeds
    90 deg at 51 min and the run is stopped as diverged)."""
    r = _torque_run(1.1, duration=0.5 * HOUR)
    first = (r.time > 0) & (r.time <= 0.5 * HOUR)
    assert np.all(r.series["length_rate"][first] < 0)
    assert r.series["length"][-1] < 10e3 - 1e3, r.series["length"][-1]
    assert np.all(np.isclose(r.series["torque"], 1.1 * _holding_torque(), rtol=1e-12))


def test_smaller_torque_reels_the_tether_out():
    """0.9 r_D T_e: l' > 0 throughout the first 30 min, l up by > 1 km (measured 2.03 km)."""
    r = _torque_run(0.9, duration=0.5 * HOUR)
    first = (r.time > 0) & (r.time <= 0.5 * HOUR)
    assert np.all(r.series["length_rate"][first] > 0)
    assert r.series["length"][-1] > 10e3 + 1e3, r.series["length"][-1]


# --------------------------------------------------------------------------------------
# mission function on a coarse mesh, torque limit
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "target"), [("deploy", 100e3), ("retrieve", 10e3)])
def test_mission_function_reaches_target_on_a_1000_m_mesh(name, target):
    """dx = 1000 m (dt 0.146 s): within 0.2 % of the target by 20 h, stays there.

    Measured: deploy 0.2 % at 15.13 h, retrieve 8.32 h; the retrieval does not blow up
    hours after reaching its target (docs/model.md, pitfall P6: the fed-back strain).
    """
    r = _run(name, ["numerics.dx=1000"])
    assert r.status == "completed", r.message
    s = r.summary()
    assert np.isfinite(s["settle_time_0.2pct_s"])
    assert s["settle_time_0.2pct_s"] <= 18 * HOUR
    assert abs(s["final_length_m"] - target) <= 0.002 * target
    m = r.series["mission_function"]
    assert m[-1] < 1e-3 * m[0]


def test_torque_limit_saturates_and_retrieval_still_completes():
    """Retrieval with |Tr| <= 300 N m (unlimited peak 405 N m): saturated steps > 0,
    |Tr| <= 300 N m, still within 0.2 % of 10 km at 20 h (measured 15170 saturated steps,
    0.2 % at 8.61 h)."""
    limit = 300.0
    r = _run("retrieve", [f"control.torque_limit={limit}"])
    assert r.status == "completed", r.message
    assert r.attrs["torque_saturated_steps"] > 0
    torque = r.series["torque"]
    assert np.max(np.abs(torque)) <= limit * (1 + 1e-12)
    assert np.isclose(torque, limit, rtol=1e-12).any()  # it sat on the limit
    s = r.summary()
    assert abs(s["final_length_m"] - 10e3) <= 0.002 * 10e3


def test_torque_limit_below_the_holding_torque_cannot_hold_the_target():
    """Deployment with |Tr| <= 250 N m < r_D T_e(100 km, 0) = 307.6 N m: the drum cannot hold
    100 km, the tether runs out (stopped, 'reeled fully out'; measured at 5.5 h)."""
    assert _holding_torque(100e3) > 250.0
    r = _run("deploy", ["control.torque_limit=250"])
    assert r.status == "stopped", (r.status, r.message)
    assert "reeled fully out" in r.message
    assert r.attrs["torque_saturated_steps"] > 0
    assert np.max(np.abs(r.series["torque"])) <= 250.0 * (1 + 1e-12)


# --------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------

BAD_INPUT = [
    ("deploy", "control.target_length=0", "control.target_length"),
    ("deploy", "control.target_length=-5000", "control.target_length"),
    ("deploy", "control.target_length=130000", "control.target_length"),  # = tether length
    ("deploy", "control.target_length=200000", "control.target_length"),
    ("retrieve", "control.target_length=0", "control.target_length"),
    ("deploy", "control.law=reel_harder", "control.law"),
    ("deploy", "control.k=-1", "control.k"),
    ("deploy", "control.k=0", "control.k"),
    ("deploy", "control.a1=-1", "control.a1"),
    ("deploy", "control.a2=-0.002", "control.a2"),
    ("deploy", "control.a3=-10", "control.a3"),
    ("deploy", "control.torque_limit=-3", "control.torque_limit"),
    ("deploy", "output.probe_distance=20000", "output.probe_distance"),  # deployed: 10 km
    ("deploy", "output.probe_distance=10000", "output.probe_distance"),
]


@pytest.mark.parametrize(("source", "override", "key"), BAD_INPUT)
def test_bad_control_input_raises_config_error_with_the_key(source, override, key):
    with pytest.raises(tetherdyn.ConfigError) as info:
        load_scenario(source, [override])
    assert info.value.key == key, (info.value.key, info.value.reason)
    assert info.value.reason  # says why


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("control.target_length=0", "control.target_length"),
        ("control.law=reel_harder", "control.law"),
        ("control.k=-1", "control.k"),
        ("output.probe_distance=20000", "output.probe_distance"),
    ],
)
def test_cli_refuses_bad_input_with_exit_code_2_and_one_line(override, key, tmp_path):
    proc = subprocess.run(
        [CLI, "run", "deploy", "--quiet", "--set", override, "--out", str(tmp_path / "x.nc")],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert key in lines[0]
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "x.nc").exists()


def test_probe_beyond_the_retrieval_target_is_refused():
    with pytest.raises(tetherdyn.ConfigError) as info:
        load_scenario("retrieve", ["output.probe_distance=50000"])
    assert info.value.key == "output.probe_distance"
