"""The out-of-plane damper law (control/out_of_plane_damper.py, docs/control.md
"Out-of-plane damper").

* with phi = phi' = 0 its torque is the mission-function law's to the last bit, and otherwise
  it adds the feed-forward -r_D m_r (M_e r' + (k/a1) r) of the rate r = eps l (phi'^2 -
  omega^2 phi^2)/D that it reads from the observation slots the steppers fill;
* its settings are validated (an unknown key names the law and its keys; exit 2 on the CLI);
* 3-D stationkeeping at 10 km from 5 deg out of the plane (dx = 1000 m, 4 h): the amplitude
  decays exponentially at the averaged rate of ``stability.out_of_plane_decay_rate`` (the
  forced response of the rod and mission-function closed loop) within 5 %, while the
  in-plane libration it drives stays a forced response that shrinks with the swing and the
  tether stays taut; the paper's law alone leaves the amplitude nearly as it is;
* the out-of-plane metrics of ``Result.summary()`` (initial, peak and late |phi|) are those of
  the recorded series;
* the paper's retrieval in 3-D from 5 deg (slow): the out-of-plane amplitude at 20 h is a
  fraction of the mission-function law's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tetherdyn.config import load_scenario
from tetherdyn.control import out_of_plane_damper as opd
from tetherdyn.control.laws import build_law
from tetherdyn.control.mission_function import mission_function_torque
from tetherdyn.errors import ConfigError
from tetherdyn.physics import reel
from tetherdyn.simulate import simulate
from tetherdyn.stability import out_of_plane_decay_rate

HOUR = 3600.0
OMEGA = 1.18e-3  # rad/s, Table 1
LAW = ['control.law="out_of_plane_damper"', "control.target_length=10km"]
STATION = [
    "initial.libration_deg=0",
    "initial.u_factor=1",
    "initial.v_amplitude=0",
    "initial.out_of_plane_deg=5",
    "numerics.dx=1000",
    "run.duration=4h",
]


def test_torque_is_the_mission_functions_at_rest_and_adds_the_feed_forward():
    sc = load_scenario("stationkeep", [*LAW, "control.out_of_plane_gain=3e-4"])
    law = build_law(sc.control, sc.system.scaling)
    c = law.vector()
    assert c[reel.CONTROL.observes] == 1.0
    c_mf = c.copy()
    args = (
        0.11,
        2e-5,
        0.011,
        2.5,
        0.03,
        1e-4,
        1.0,
        0.0,
        0.0,
    )  # l, l', q, m_r, g_r, q_e, r_D, t, dt
    assert opd.out_of_plane_damper_torque(c, *args) == mission_function_torque(c_mf, *args)
    phi, phi_r = 0.05, 0.03 * law.frequency
    c[reel.CONTROL.out_of_plane], c[reel.CONTROL.out_of_plane_rate] = phi, phi_r
    length, rate, _, mass, _, _, r_d, _, _ = args
    w2 = law.frequency**2
    den = phi_r**2 + w2 * (phi**2 + law.floor**2)
    r = law.gain * length * (phi_r**2 - w2 * phi**2) / den
    r_dot = law.gain * (rate * (phi_r**2 - w2 * phi**2) - 4 * w2 * length * phi * phi_r) / den
    m_e = 1 + law.a3 / law.a1 * (law.subsatellite_mass + length)
    expected = -r_d * mass * (m_e * r_dot + law.k / law.a1 * r)
    extra = opd.out_of_plane_damper_torque(c, *args) - mission_function_torque(c_mf, *args)
    assert extra == pytest.approx(expected, rel=1e-9)


def test_settings_are_validated():
    with pytest.raises(
        ConfigError, match=r"not a setting of law 'out_of_plane_damper'.*out_of_plane_gain"
    ):
        load_scenario("stationkeep", [*LAW, "control.boundary_damping=1"])
    with pytest.raises(ConfigError, match="out_of_plane_gain"):
        load_scenario("stationkeep", [*LAW, "control.out_of_plane_gain=-1"])


def _peaks(t, phi):
    a = np.abs(phi)
    i = np.nonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:]))[0] + 1
    return t[i], a[i]


def test_stationkeeping_swing_decays_at_the_averaged_rate():
    gain = 3.5e-4
    sc = load_scenario("stationkeep", [*STATION, *LAW, f"control.out_of_plane_gain={gain}"])
    r = simulate(sc)
    assert r.status == "completed"
    t, phi = r.time, r.series["libration_out_of_plane"]
    tp, ap = _peaks(t, phi)
    # after the start (the reel's step to the commanded rate), 4 half-swings at a time
    late = tp > 0.5 * HOUR
    tp, ap = tp[late], ap[late]
    assert tp.size >= 9
    for i in range(0, tp.size - 4, 2):
        measured = math.log(ap[i + 4] / ap[i]) / (tp[i + 4] - tp[i])
        predicted = out_of_plane_decay_rate(sc, 10000.0, math.sqrt(ap[i] * ap[i + 4]))
        assert measured == pytest.approx(predicted, rel=0.05)
    # (the rigid-rod estimate without the in-plane coupling, eps S_1 l / (2 I), is 30 % faster)
    period = math.pi / OMEGA
    theta = np.abs(r.series["libration"])
    first = theta[t < period].max()
    last = theta[t > t[-1] - period].max()
    assert last < 0.5 * first  # the driven in-plane libration shrinks with the swing
    assert math.degrees(theta.max()) < 8.0
    assert min(r.series["tension_reelout"].min(), r.series["tension_subsatellite"].min()) > 5.0
    # the summary's out-of-plane metrics (tetherdyn.metrics.summarize: compare, tune)
    summary = r.summary()
    deg = np.degrees(np.abs(phi))
    assert summary["initial_libration_out_of_plane_deg"] == pytest.approx(5.0)
    assert summary["peak_libration_out_of_plane_deg"] == pytest.approx(deg.max())
    quarter = t >= t[0] + 0.75 * (t[-1] - t[0])
    assert summary["late_libration_out_of_plane_deg"] == pytest.approx(deg[quarter].max())
    assert (
        summary["late_libration_out_of_plane_deg"]
        < 0.5 * summary["peak_libration_out_of_plane_deg"]
    )
    # and the length returns to the target (the swing's modulation has zero mean)
    assert abs(np.mean(r.series["length"][t > t[-1] - period]) - 10000.0) < 400.0
    # the paper's law alone leaves the swing nearly as it is over the same time
    mf = simulate(
        load_scenario(
            "stationkeep",
            [*STATION, 'control.law="mission_function"', "control.target_length=10km"],
        )
    )
    end_mf = np.abs(mf.series["libration_out_of_plane"][mf.time > t[-1] - period]).max()
    end = np.abs(phi[t > t[-1] - period]).max()
    assert end < 0.3 * end_mf


@pytest.mark.slow
def test_paper_retrieval_in_3d_leaves_a_fraction_of_the_mission_functions_swing():
    """The study's 3-D retrieval (dx = 250 m, 500 N m, Courant 0.8): the amplitude over the
    last two out-of-plane periods at 20 h, 13.3-13.9 deg under the paper's law (docs/
    control_study.md), is below 3 deg, with the tether taut (about 40 s)."""
    sc = load_scenario(
        "retrieve",
        [
            "initial.out_of_plane_deg=5",
            "control.torque_limit=500",
            "numerics.courant=0.8",
            "run.duration=20h",
            'control.law="out_of_plane_damper"',
            "control.out_of_plane_gain=1.2e-4",
        ],
    )
    r = simulate(sc)
    assert r.status == "completed"
    t = r.time
    phi = np.degrees(np.abs(r.series["libration_out_of_plane"]))
    end = phi[t >= t[-1] - 2 * math.pi / OMEGA].max()
    assert end < 3.0
    assert phi.max() < 20.0  # the paper's law: 37 deg near 10 km
    assert min(r.series["tension_reelout"].min(), r.series["tension_subsatellite"].min()) > 5.0
    assert abs(np.degrees(r.series["libration"][t > 10 * HOUR]).max()) < 5.0
