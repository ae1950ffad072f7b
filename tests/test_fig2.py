"""Fig. 2: u at the subsatellite in stationkeeping at 10 km for three time steps.

The paper (Sec. IV, "Mathematical Discretization") runs dx = 250 m with dt = 0.0365,
0.01825 and 0.00730 s (dt/dx = 0.998, 0.499, 0.200; exactly 0.9974, 0.4987, 0.1995 with
Table 1) and finds that the longitudinal elastic displacement u at the subsatellite
"differ[s] from each other by, at most, 0.02 %".  We use exactly those time steps, so the
runs share their output times (every 0.365 s = 10, 20 and 50 steps: dense enough to catch
the peaks of the ~30-s longitudinal oscillation), over 3679.2 s (about one hour).  The
difference is taken relative to max |u|.

The paper does not state the initial condition of Fig. 2.  Our choice (primary case): the
``stationkeep`` scenario's perturbed start (libration 5 deg, v = 10 m sin(pi x / l),
u = 1.05 u_e), the initial condition of the paper's other stationkeeping checks.  We also
run the purely longitudinal start u = 1.05 u_e (Theta = v = 0).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

PAPER_DTS = [0.0365, 0.01825, 0.0073]  # s
INTERVAL = 0.365  # s, a multiple of every dt above
DURATION = 10080 * INTERVAL  # 3679.2 s

CASES = {
    "perturbed": {},  # the stationkeep scenario as shipped
    "longitudinal": {"initial.libration_deg": 0.0, "initial.v_amplitude": 0.0},
}


def _u_subsatellite(run, case: str, dt: float):
    r = run(
        {
            "initial.length": "10km",
            "numerics.dx": 250.0,
            "numerics.dt": dt,
            "run.duration": DURATION,
            "output.interval": INTERVAL,
            "output.snapshot_interval": DURATION,
            **CASES[case],
        }
    )
    assert r.time[-1] == pytest.approx(DURATION, abs=1e-6)
    return r.time, r.series["u_subsatellite"], r.scenario.courant


@pytest.mark.parametrize(
    "case",
    [
        pytest.param(
            "perturbed",
            marks=pytest.mark.xfail(
                strict=True,
                reason=(
                    "perturbed start (libration 5 deg, v = 10 m, u = 1.05 u_e): the three steps "
                    "differ by 0.0208 % of max |u| over 1 h with 0.365-s sampling (0.0194 % when "
                    "sampled every 10 s), above the paper's 0.02 %; the difference is the phase "
                    "error of the ~30-s longitudinal mode and grows linearly with time, and the "
                    "paper states neither Fig. 2's initial condition nor its span"
                ),
            ),
        ),
        "longitudinal",
    ],
)
def test_fig2_three_time_steps_agree_to_0p02_percent(run, case):
    runs = [_u_subsatellite(run, case, dt) for dt in PAPER_DTS]
    courants = [c for _, _, c in runs]
    np.testing.assert_allclose(courants, [0.998, 0.499, 0.200], atol=0.0015)
    t0, u0, _ = runs[0]
    for t, _, _ in runs[1:]:
        np.testing.assert_allclose(t, t0, rtol=0, atol=1e-6)
    scale = max(np.max(np.abs(u)) for _, u, _ in runs)
    # the curve is u_e ~ 0.98 m plus an oscillation of several cm: a real signal to compare
    assert 0.9 < u0[0] < 1.1
    assert np.ptp(u0) > 0.05
    worst = max(np.max(np.abs(a[1] - b[1])) for a, b in itertools.combinations(runs, 2))
    # measured 0.0208 % (perturbed) and 0.0082 % (longitudinal); docs/validation_equilibrium_energy.md
    assert worst / scale <= 2e-4
