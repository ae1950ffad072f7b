"""The boundary-damper law (control/boundary_damper.py, docs/control.md "Boundary damper").

* far from the target the torque is the paper's Eq. (14) to round-off; within the band it adds
  r_D m_r exp(-((l - l_m)/w)^2) (k_b l' + s_b (l - l_m)) / a1, with k_b = a3 c_b c / (E_T A_T)
  and s_b = a3 K_b L / (E_T A_T);
* the law's mission function M_b obeys dM_b/dt = -k_eff(l) l'^2: over a coarse stationkeeping run with a
  transverse vibration, M(0) - M(t) - mission_dissipation(t) (the paper's share k l'^2 is
  what the steppers integrate) equals the time integral of the damper's share
  k_b exp(-((l - l_m)/w)^2) l'^2 of the recorded l, l' to the output sampling accuracy, and
  M + mission_dissipation never increases;
* the paper's retrieval (coarse grid by default, the paper's grid marked slow): the residual
  |v| at 5 km (mean over the last 5 h, the residual of ``tetherdyn compare``) is at most
  half the paper's law's, the retrieval still settles within 9 +/- 1.5 h and the torque
  stays positive.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tetherdyn.config import load_scenario
from tetherdyn.control.boundary_damper import boundary_damper_torque
from tetherdyn.control.laws import build_law
from tetherdyn.control.mission_function import mission_function_torque
from tetherdyn.simulate import simulate

HOUR = 3600.0
DAMPER = ['control.law="boundary_damper"']


def _residual_v(result, window=5 * HOUR):
    """Mean |v| at the probe over the last ``window`` seconds (m), as tetherdyn compare."""
    t, v = result.time, result.series["v_probe"]
    return float(np.mean(np.abs(v[t >= t[-1] - window])))


def test_torque_is_the_papers_far_from_the_target_and_adds_the_damper_within_the_band():
    sc = load_scenario(
        "retrieve", [*DAMPER, "control.boundary_damping=30", "control.boundary_stiffness=2"]
    )
    scaling = sc.system.scaling
    law = build_law(sc.control, scaling)
    c = law.vector()
    c_mf = c.copy()  # the mission-function slots are the mission-function law's
    lm = law.target_length
    band = law.band
    args = (0.01, 0.02, 2.5, 0.03, 1e-4, 1.0, 0.0, 0.0)  # l', q, m_r, g_r, q_e, r_D, t, dt
    far = lm + 30 * band
    assert boundary_damper_torque(c, far, *args) == pytest.approx(
        mission_function_torque(c_mf, far, *args), rel=1e-15
    )
    rate, _, mass, _, _, r_d, _, _ = args
    for offset in (0.0, 0.5 * band, band):
        extra = boundary_damper_torque(c, lm + offset, *args) - mission_function_torque(
            c_mf, lm + offset, *args
        )
        phi = math.exp(-((offset / band) ** 2))
        pull = law.boundary_gain * rate + law.hold_gain * offset
        assert extra == pytest.approx(r_d * mass * phi * pull / law.a1, rel=1e-9)
    # k_b = a3 c_b c / (E_T A_T): the tether-side dashpot c_b = 30 N s/m
    c_b = law.boundary_gain / law.a3 * scaling.unit("force") / scaling.unit("velocity")
    assert c_b == pytest.approx(30.0, rel=1e-12)
    k_s = law.hold_gain / law.a3 * scaling.unit("force") / scaling.unit("length")
    assert k_s == pytest.approx(2.0, rel=1e-12)


def test_mission_function_falls_by_the_dampers_dissipation():
    """dM_b/dt = -k l'^2 - k_b exp(-((l - l_m)/w)^2) l'^2 (docs/control.md; M_b the law's
    mission function, Eq. 10 plus the boundary spring's potential): stationkeeping at
    the target (10 km) with 60 m of the first transverse mode, 1 h on dx = 1000 m, recorded every 0.2 s (the reel
    rate carries the fast reel-tether mode: sampled every 2 s its l'^2 integral is 17 % short)."""
    sc = load_scenario(
        "retrieve",
        [
            *DAMPER,
            "control.boundary_damping=20",
            "control.boundary_stiffness=1",
            "control.damping_band=10",
            "initial.length=10km",
            "initial.libration_deg=0",
            "initial.u_factor=1",
            "initial.v_amplitude=60",
            "numerics.dx=1000",
            "output.interval=0.2",
            "run.duration=1h",
        ],
    )
    r = simulate(sc)
    assert r.status == "completed"
    scaling = sc.system.scaling
    law = build_law(sc.control, scaling)
    m = r.series["mission_function"]
    d = r.series["mission_dissipation"]
    t = scaling.to_dimensionless(r.time, "time")
    length = scaling.to_dimensionless(r.series["length"], "length")
    rate = scaling.to_dimensionless(r.series["length_rate"], "velocity")
    share = law.boundary_gain * np.exp(-(((length - law.target_length) / law.band) ** 2)) * rate**2
    extra = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (share[1:] + share[:-1]))])
    lost = m[0] - m - d  # what the paper's k l'^2 does not account for
    assert extra[-1] > 0.8 * (m[0] - m[-1])  # the damper does most of the work (84 %)
    # the energy balance of the discrete scheme on this coarse, strongly vibrating mesh: with
    # c_b = 0 M(0) - M - D is 1.9 % of M(0) - M; here lost and extra differ by 2.7 % (measured)
    assert lost[-1] == pytest.approx(extra[-1], rel=0.05)
    assert np.max(np.abs(lost - extra)) < 0.05 * extra[-1]
    # M + mission_dissipation does not rise above its running minimum by more than the
    # discrete energy's oscillation (measured: 1.2 % of M(0); 1.9 % with c_b = 0)
    total = m + d
    assert np.max(total - np.minimum.accumulate(total)) < 0.02 * m[0]


def _retrieval(extra):
    r = simulate(load_scenario("retrieve", extra))
    assert r.status == "completed"
    return r, r.summary()


def test_retrieval_on_a_coarse_grid_leaves_less_vibration():
    """The paper's retrieval on dx = 1000 m (20 h): measured mean |v| over the last 5 h
    39.8 m (paper's law) against 9.5 m (the defaults, c_b = 5 N s/m, K_b = 1 N/m, w = 5 m);
    settled at 8.32 h for both; torque at least 12.3 and 11.3 N m."""
    coarse = ["numerics.dx=1000"]
    paper, _ = _retrieval(coarse)
    damped, s_damped = _retrieval([*coarse, *DAMPER])
    ratio = _residual_v(damped) / _residual_v(paper)
    assert ratio <= 0.5
    assert 7.5 * HOUR <= s_damped["settle_time_0.2pct_s"] <= 10.5 * HOUR
    assert s_damped["torque_min_Nm"] > 0.0
    # far from the target the law is the paper's: the same run up to the band
    far = damped.time < 6 * HOUR
    assert np.array_equal(damped.series["length"][far], paper.series["length"][far])


@pytest.mark.slow
def test_retrieval_on_the_papers_grid_leaves_less_vibration():
    """The paper's grid (dx = 250 m, dt = 0.0365 s, 20 h): 39.5 m against 9.6 m (measured),
    settled at 8.32 and 8.31 h, torque at least 13.0 and 9.3 N m; numbers in docs/control.md."""
    paper, _ = _retrieval([])
    damped, s_damped = _retrieval(DAMPER)
    ratio = _residual_v(damped) / _residual_v(paper)
    assert ratio <= 0.5
    assert 7.5 * HOUR <= s_damped["settle_time_0.2pct_s"] <= 10.5 * HOUR
    assert s_damped["torque_min_Nm"] > 0.0


def test_the_boundary_springs_length_mode_against_the_linearized_roots():
    """tetherdyn stability --law boundary_damper (the discretized elastic model linearized
    with the law in the loop, the default for this law) against a run from 0.2 m above the
    target at rest (10 km, no libration or vibration, dx = 1000 m, 1500 s, l every 1 s; a
    damped sinusoid plus a quadratic trend, the libration's slow share, fitted to l(t)).

    Measured: -0.006364 +- 0.03956i 1/s (from 0.05 m; -0.006375 +- 0.03946i from 1 m)
    against the mesh model's -0.006358 +- 0.03957i: within 0.1 %.  The rigid rod's
    -0.00675 +- 0.0400i is 1.2 % high in frequency and 6 % in decay (damping ratio 0.166
    against 0.159: the tether's axial spring in series with K_b and its moving mass).  A
    second-order recurrence fitted to l(t), as before, gave -0.00915 +- 0.0381i from 1 m: the
    slow libration trend in the signal biased it (the "36 % faster decay")."""
    from scipy.optimize import curve_fit

    from tetherdyn.stability import stability

    sc = load_scenario(
        "stationkeep",
        [
            *DAMPER,
            "control.target_length=10km",
            "initial.length=10000.2",
            "initial.u_factor=1",
            "initial.libration_deg=0",
            "initial.v_amplitude=0",
            "numerics.dx=1000",
            "output.interval=1",
            "run.duration=1500",
        ],
    )
    st = stability(sc)
    assert st.model.startswith("discretized elastic tether")
    model = next(r for r in st.roots if r.mode == "length" and r.s.imag > 0)
    rigid = next(
        r for r in stability(sc, model="rigid").roots if r.mode == "length" and r.s.imag > 0
    )
    r = simulate(sc)
    t, x = r.time, r.series["length"] - 10000.0

    def f(t, a, sigma, w, psi, c0, c1, c2):
        return a * np.exp(sigma * t) * np.cos(w * t + psi) + c0 + c1 * t + c2 * t * t

    p, _ = curve_fit(f, t, x, p0=[0.2, -0.007, 0.04, 0.0, 0.0, 0.0, 0.0], maxfev=20000)
    s = complex(p[1], abs(p[2]))
    assert s.imag == pytest.approx(model.frequency, rel=0.02)
    assert -s.real / abs(s) == pytest.approx(model.damping_ratio, rel=0.02)
    # the rigid rod misses the damping ratio by more than that
    assert abs(rigid.damping_ratio / model.damping_ratio - 1) > 0.03
