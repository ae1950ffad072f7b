"""The motor's limits and energy use, common to every law (control/base.py, physics/reel.py).

* ``control.power_limit``: |Tr l' / r_D| <= P_max at every output of a coarse retrieval in which
  the paper's law would exceed it (the limit is active: steps saturated);
* ``control.rate_limit``: |l'| <= v_max at every output, for a torque law (the retrieval; the
  torque holds the rate at the limit) and for a kinematic law (its step is cut);
* ``motor_energy`` against the time integral of the recorded ``motor_power`` (P/eta driving,
  P eta_regen braking) to the output sampling accuracy;
* limits set far beyond what the run reaches change nothing, bit for bit (the paper's runs
  stay bit-identical: benchmarks/compare_results.py against the reference files).
"""

from __future__ import annotations

import numpy as np
import pytest

from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate

COARSE_RETRIEVAL = ["numerics.dx=1000", "run.duration=3h", "output.interval=5"]


def _run(extra):
    r = simulate(load_scenario("retrieve", [*COARSE_RETRIEVAL, *extra]))
    assert r.status == "completed"
    return r


def _saturated(r) -> int:
    return int(r.attrs["torque_saturated_steps"])


def test_power_limit_is_respected_at_every_output():
    """The paper's retrieval (dx = 1000 m) reaches 4.4 kW in its first hour; at 3 kW the limit
    holds the power.  (At 2 kW the reel comes in, turns and pays out ever faster: a power
    limit caps the braking torque too, and without a rate limit that runs away; the run
    stops as diverged at 2512 s, measured; docs/control.md.)"""
    free = _run([])
    assert np.max(np.abs(free.series["motor_power"])) > 4000.0
    limited = _run(["control.power_limit=3000"])
    assert _saturated(limited) > 0
    power = np.abs(limited.series["torque"] * limited.series["length_rate"])  # r_D = 1 m
    assert np.max(power) <= 3000.0 * (1 + 1e-9)
    assert np.max(power) > 2990.0  # active
    recorded = np.abs(limited.series["motor_power"])
    assert np.max(np.abs(recorded - power)) < 1e-9 * 3000.0


def test_rate_limit_of_a_torque_law_is_respected_at_every_output():
    free = _run([])
    assert np.max(np.abs(free.series["length_rate"])) > 6.0
    limited = _run(["control.rate_limit=4"])
    assert _saturated(limited) > 0
    rate = np.abs(limited.series["length_rate"])
    assert np.max(rate) <= 4.0 * (1 + 1e-3)
    assert np.max(rate) > 3.99


def test_rate_limit_of_a_kinematic_law_cuts_its_step():
    r = simulate(
        load_scenario(
            "stationkeep",
            [
                "numerics.dx=1000",
                'control.law="prescribed_rate"',
                "control.rate=10",
                "control.rate_limit=4",
                "initial.length_rate=4",
                "run.duration=600",
            ],
        )
    )
    assert r.status == "completed"
    rate = r.series["length_rate"]
    assert np.max(np.abs(rate)) <= 4.0 * (1 + 1e-12)
    assert r.series["length"][-1] - r.series["length"][0] == pytest.approx(
        4.0 * r.time[-1], rel=1e-9
    )


@pytest.mark.parametrize(("eta", "regen"), [(1.0, 1.0), (0.8, 0.0), (0.9, 0.5)])
def test_motor_energy_is_the_integral_of_the_electrical_power(eta, regen):
    """E = int (P / eta if P > 0 else eta_regen P) dt, P = -Tr l'/r_D, against the trapezoid of
    the recorded power every 1 s (the retrieval's first hour, dx = 1000 m)."""
    r = simulate(
        load_scenario(
            "retrieve",
            [
                "numerics.dx=1000",
                "run.duration=1h",
                "output.interval=1",
                f"control.motor_efficiency={eta}",
                f"control.regenerative_efficiency={regen}",
            ],
        )
    )
    p = r.series["motor_power"]
    assert np.max(p) > 1000.0  # the motor works hard reeling in
    electrical = np.where(p > 0, p / eta, regen * p)
    integral = np.concatenate(
        [[0.0], np.cumsum(0.5 * np.diff(r.time) * (electrical[1:] + electrical[:-1]))]
    )
    energy = r.series["motor_energy"]
    assert energy[0] == 0.0
    assert energy[-1] == pytest.approx(integral[-1], rel=2e-3)
    assert np.max(np.abs(energy - integral)) < 2e-3 * np.max(np.abs(energy))


def test_limits_beyond_reach_change_nothing():
    free = _run([])
    far = _run(["control.power_limit=1e9", "control.rate_limit=1e6", "control.torque_limit=1e9"])
    assert _saturated(far) == 0
    for name in ("length", "length_rate", "torque", "v_probe", "motor_energy"):
        assert np.array_equal(free.series[name], far.series[name]), name


# ----------------------------------------------------------------------------- rate loop

UNIFORM = [
    'control.law="prescribed_rate"',
    "control.rate=10",
    "control.target_length=100km",
    "numerics.dx=1000",
    "numerics.courant=0.8",
    "output.interval=5",
]


def test_rate_loop_follows_the_commanded_rate_with_its_first_order_lag():
    """control.rate_loop_gain g: a kinematic law's rate through the reel, l'' = g (l'_cmd - l'),
    Eq. (2a) integrated; from rest at 10 km under l'_cmd = 10 m/s the rate is 10 (1 - e^{-g t})
    m/s (docs/control.md, "A torque limit for a kinematic law")."""
    g = 0.05
    r = simulate(
        load_scenario(
            "deploy",
            [*UNIFORM, "initial.length_rate=0", f"control.rate_loop_gain={g}", "run.duration=120"],
        )
    )
    assert r.status == "completed"
    t, rate = r.time, r.series["length_rate"]
    np.testing.assert_allclose(rate, 10.0 * (1.0 - np.exp(-g * t)), atol=2e-3)
    # ideal (no loop): the reel is at 10 m/s from the first step
    ideal = simulate(
        load_scenario("deploy", [*UNIFORM, "initial.length_rate=0", "run.duration=120"])
    )
    assert ideal.series["length_rate"][1:] == pytest.approx(10.0)


def test_rate_loop_is_cut_by_the_torque_limit():
    """The uniform deployment at 10 m/s stops at 100 km: held exactly, the stop takes 751 N m
    (and slackens the tether); through a rate loop (g = 0.1 1/s) under a 500 N m limit the
    torque stays within the limit, the reel overshoots the stop (it brakes at most at the
    limit) and the tether stays taut (4 h, dx = 1000 m)."""
    ideal = simulate(
        load_scenario("deploy", [*UNIFORM, "initial.length_rate=10", "run.duration=4h"])
    )
    assert np.max(np.abs(ideal.series["torque"])) > 700.0
    limited = simulate(
        load_scenario(
            "deploy",
            [
                *UNIFORM,
                "initial.length_rate=10",
                "run.duration=4h",
                "control.rate_loop_gain=0.1",
                "control.torque_limit=500",
            ],
        )
    )
    assert limited.status == "completed"
    assert np.max(np.abs(limited.series["torque"])) <= 500.0 + 1e-9
    assert _saturated(limited) > 0
    assert limited.series["length"][-1] > 100100.0  # overshoot: braking is limited
    assert np.min(limited.series["tension_reelout"]) > 0.0 > np.min(ideal.series["tension_reelout"])


def test_rate_loop_is_a_kinematic_laws_key_only():
    from tetherdyn.errors import ConfigError

    with pytest.raises(ConfigError, match="not a setting of law 'mission_function'"):
        load_scenario("deploy", ["control.rate_loop_gain=0.1"])
