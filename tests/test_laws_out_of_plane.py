"""The out-of-plane libration under the reel alone (docs/control.md, "Out of the plane").

The rigid-rod equation phi'' + 2 (l'/l) phi' + 4 Omega^2 phi = 0 gives, for the amplitude
A^2 = phi^2 + phi'^2/omega^2 (omega = 2 Omega), dA^2/dt = -4 l' phi'^2 / (l omega^2); the
tension at the reel carries dT = m l (phi'^2 - omega^2 phi^2), and a reel that pays out as
l' = dT / c (the paper's law is such a boundary dashpot, c = (k/a3) E_T A_T / c_wave)
makes d(1/A^2)/dt = m omega^2 / c: parametric damping with no observation of phi.

Checked on 3-D stationkeeping runs at 10 km from 5 deg out of the plane (dx = 1000 m,
20 h): under the paper's law 1/A^2 grows linearly, below the quasi-static rate and closer
to it the stiffer the boundary; a locked reel leaves the amplitude as it is, and the
boundary damper's held length closes the channel.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate

OMEGA = 0.00118  # rad/s, Table 1
M_S = 500.0  # kg
BASE = [
    "numerics.dx=1000",
    "initial.out_of_plane_deg=5",
    "run.duration=20h",
    "output.interval=20",
]
MISSION = ['control.law="mission_function"', "control.target_length=10km"]


def _inverse_square_rate(extra):
    """Slope of 1/A^2 (1/(rad^2 s)), A the max |phi| over each out-of-plane period."""
    r = simulate(load_scenario("stationkeep", [*BASE, *extra]))
    assert r.status == "completed"
    t, phi = r.time, r.series["libration_out_of_plane"]
    period = 2 * math.pi / (2 * OMEGA)
    n = int(t[-1] // period)
    te = np.array([t[(t >= i * period) & (t < (i + 1) * period)].mean() for i in range(n)])
    amp = np.array(
        [np.abs(phi[(t >= i * period) & (t < (i + 1) * period)]).max() for i in range(n)]
    )
    return float(np.polyfit(te, 1.0 / amp**2, 1)[0]), r


def _quasi_static_rate(a3: float) -> float:
    """m omega^2 / c with the paper's law's boundary dashpot c = (k/a3) E_T A_T / c_wave."""
    sc = load_scenario("stationkeep", [*BASE, *MISSION, f"control.a3={a3}"])
    s = sc.system
    c = sc.control.k / sc.control.a3 * s.axial_stiffness / s.wave_speed  # N s/m
    return M_S * (2 * OMEGA) ** 2 / c


def test_the_tension_feedback_damps_the_out_of_plane_libration():
    """The paper's law (a3 = 10, c = 3.2 N s/m): 1/A^2 grows at 4.16e-4 1/(rad^2 s), 0.48 of
    the quasi-static rate (the subsatellite's inertia along the tether at 4 Omega, 2.4 N s/m,
    is not small against c); a locked reel 8.5e-6, the boundary damper 1.5e-5 (measured)."""
    beta, _ = _inverse_square_rate(MISSION)
    assert 0.3 * _quasi_static_rate(10) < beta < _quasi_static_rate(10)
    locked, _ = _inverse_square_rate(['control.law="locked"'])
    assert abs(locked) < 0.05 * beta
    # the boundary damper holds the length within its band: the channel is (nearly) closed
    held, _ = _inverse_square_rate(['control.law="boundary_damper"', "control.target_length=10km"])
    assert held < 0.1 * beta


@pytest.mark.slow
def test_a_softer_boundary_damps_faster_but_saturates():
    """a3 = 2.5, 10, 40 (c = 12.9, 3.2, 0.80 N s/m): measured 1.58e-4, 4.16e-4, 6.21e-4, i.e.
    0.73, 0.48, 0.18 of the quasi-static m omega^2 / c: the rate approaches it for a stiff
    boundary and saturates (at about m omega^2 / 3.5 N s/m) for a soft one."""
    ratios = []
    betas = []
    for a3 in (2.5, 10.0, 40.0):
        beta, _ = _inverse_square_rate([*MISSION, f"control.a3={a3}"])
        betas.append(beta)
        ratios.append(beta / _quasi_static_rate(a3))
    assert betas[0] < betas[1] < betas[2]
    assert 1.0 > ratios[0] > ratios[1] > ratios[2]
    assert ratios[0] > 0.6
    assert betas[2] < 2.0 * betas[1]  # 16 times softer than a3 = 10 ... not even twice as fast
