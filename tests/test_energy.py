"""Conservation of the modified Hamiltonian H_hat, Eq. (9), in stationkeeping (reel locked).

With the reel locked the deployed tether and subsatellite form a conservative system in
the orbital frame, so H_hat is a constant of the motion (the paper's "Hamiltonian check",
Sec. IV).  The explicit central-difference scheme is symplectic-like: its H_hat error is
bounded, oscillates, shrinks as dt^2 and does not drift.

Perturbed start as in the paper's checks (the ``stationkeep`` scenario): libration 5 deg,
v = 10 m sin(pi x / l), u = 1.05 u_e, at rest.  The perturbation energy is
E = H_hat(0) - H_hat_e(l) (> 0: the equilibrium is the minimum of H_hat at fixed l).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import exact_timing, fitted_order
from tetherdyn.config import PAPER_DT

LENGTHS = ["10km", "100km"]
SIX_HOURS = 21600.0
TOLERANCE = 1e-5  # max |H_hat(t) - H_hat(0)| / E, the project's bound


def _energy_run(run, length):
    r = run({"initial.length": length, "run.duration": SIX_HOURS})
    assert r.time[-1] == pytest.approx(SIX_HOURS, abs=PAPER_DT)
    h = r.series["modified_hamiltonian"]
    h_e = r.series["equilibrium_hamiltonian"]
    return r.time, h, h_e


@pytest.mark.parametrize("length", LENGTHS)
def test_hamiltonian_conserved_over_six_hours(run, length):
    _, h, h_e = _energy_run(run, length)
    # locked reel: l and hence H_hat_e(l) are constant
    assert np.ptp(h_e) == 0.0
    energy = h[0] - h_e[0]
    assert energy > 0
    deviation = np.max(np.abs(h - h[0]))
    # measured 2.96e-8 E (10 km) and 3.67e-9 E (100 km); docs/validation_equilibrium_energy.md
    assert deviation <= TOLERANCE * energy
    # the run really is perturbed: the libration swings through +-5 deg
    assert deviation > 0


@pytest.mark.parametrize("length", LENGTHS)
def test_hamiltonian_has_no_secular_drift(run, length):
    """A line fitted to H_hat(t) must not rise or fall over the run.

    Criterion.  A secular drift rate b changes H_hat by b T over the run T.  For a scheme
    whose energy error is bounded (oscillating), the fitted b T comes only from the
    oscillations not averaging out exactly: for an oscillation of amplitude A completing k
    cycles in T it is at most about 1.9 A / k, i.e. 0.95 / k of the fluctuation band 2A.
    The slowest component here has the libration period (~3070 s, k ~ 7 in 6 h), so a
    bounded error gives |b T| < 0.14 band; we require |b T| < 0.25 band.  A drifting
    scheme (energy creeping one way) has |b T| ~ band and fails.  We also require the
    drift to be small on the scale of the bound: |b T| < 0.1 x 1e-5 x E.  And the band
    must not grow: the spread of H_hat in the last hour is at most twice that in the first.
    """
    t, h, h_e = _energy_run(run, length)
    energy = h[0] - h_e[0]
    dh = h - h[0]
    slope = np.polyfit(t - t[0], dh, 1)[0]
    secular = abs(slope) * (t[-1] - t[0])
    band = np.ptp(dh)
    # measured |b T| / band = 0.006 (10 km), 0.020 (100 km)
    assert secular < 0.25 * band
    assert secular < 0.1 * TOLERANCE * energy
    first = t <= t[0] + 3600.0
    last = t >= t[-1] - 3600.0
    assert np.ptp(dh[last]) <= 2.0 * np.ptp(dh[first])


@pytest.mark.parametrize("length", LENGTHS)
def test_hamiltonian_error_shrinks_as_dt_squared(run, length):
    """max |Delta H_hat| over ~1.1 h at dt = 0.0365 s, /2, /4 (Courant 0.9974, 0.4987, 0.2493)."""
    dts = [PAPER_DT, PAPER_DT / 2, PAPER_DT / 4]
    deviations = []
    for k, dt in enumerate(dts):
        # the same output times in every run: output every 300 paper steps, 360 outputs
        r = run({"initial.length": length, **exact_timing(dt, 300 * 2**k, 360)})
        h = r.series["modified_hamiltonian"]
        deviations.append(np.max(np.abs(h - h[0])))
    order = fitted_order(dts, deviations)
    # measured 1.96 (10 km) and 2.01 (100 km)
    assert 1.7 <= order <= 2.3, (order, deviations)


def test_energy_balance_error_reports_the_step_error_and_a_missing_work():
    """The summary's ``energy_balance_error`` (max |residual| / energy of the motion of the
    balance H_hat(t) - H_hat(0) + reel_work - inflow = force_work + frame_work) is the time
    integration's energy error: IMEX stationkeeping at 10 km closes to ~1e-4 at 3.3 s and
    grows ~dt^3 (5e-4 at 5 s, 6e-3 at 10 s, measured), far below the warning threshold at
    its default step; a work of 1 % of the motion's energy left out of the balance shows
    as an error of 1e-2."""
    from tetherdyn.config import load_scenario
    from tetherdyn.metrics import BALANCE_WARNING, energy_balance, energy_balance_error
    from tetherdyn.simulate import simulate

    def error(dt):
        sc = load_scenario(
            "stationkeep", ['numerics.scheme="imex"', f"numerics.dt={dt}", "run.duration=3000"]
        )
        r = simulate(sc)
        return r, r.summary()["energy_balance_error"]

    r, small = error(2.5)
    _, large = error(10.0)
    assert small < BALANCE_WARNING / 10 < BALANCE_WARNING < large
    assert large / small > 2.0**2 * 2.0  # faster than dt^2 with the lagged Jacobian
    residual, scale = energy_balance(r.series)
    assert np.max(np.abs(residual)) / scale == small
    # a 1 %-of-scale work term missing from the balance (a ramp in force_work)
    series = dict(r.series)
    series["force_work"] = series["force_work"] + 0.01 * scale * r.time / r.time[-1]
    assert energy_balance_error(series) == pytest.approx(0.01, rel=small / 0.01 + 1e-9)


def test_cli_warns_when_the_energy_balance_does_not_close(tmp_path):
    """A step far too long for the motion (IMEX at 10 s on a 10 km tether) is reported on
    stderr as a one-line warning with the error; the default step is not."""
    import contextlib

    from typer.testing import CliRunner

    from tetherdyn.cli import app

    def run(*extra):
        args = ["run", "stationkeep", "-q", "--out", str(tmp_path / "r.nc")]
        for item in ['numerics.scheme="imex"', "run.duration=3000", *extra]:
            args += ["--set", item]
        with contextlib.chdir(tmp_path):
            return CliRunner().invoke(app, args)

    bad = run("numerics.dt=10")
    assert bad.exit_code == 0, bad.output
    warned = [line for line in bad.stderr.splitlines() if "energy balance" in line]
    assert len(warned) == 1 and warned[0].startswith("warning: "), bad.stderr
    assert "energy balance               closes to" in bad.stdout
    good = run()
    assert good.exit_code == 0, good.output
    assert "energy balance" not in good.stderr
