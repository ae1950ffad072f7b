"""Strain models and the tension law in the paper's retrieval (Sec. V, last subsection).

The paper: with the large-deflection strain eps = du/ds + (1/2)(dv/ds)^2 the ratio
(1/2)(dv/ds)^2 / eps exceeds 1 at 5 km (Fig. 5g), i.e. du/ds < 0 while eps > 0; "if eps is
assumed to be equal to du/ds, results of Figs. 5 can not be obtained because the tether
will be incorrectly assumed to be slack".  Read as a prediction, that is "the linear
retrieval shows slack, the large-deflection one does not" (docs/model.md, pitfall P8).

Measured (dx = 250 m, the built-in ``retrieve`` scenario, 20 h; u and v from snapshots
every 60 s, strains of the interior segments reconstructed exactly as the kernel forms them,
eps_j = (u_j - u_{j+1})/dx + (1/2)((v_j - v_{j+1})/dx)^2):

* large deflection: du/ds < 0 somewhere on the tether in 713 of 1201 snapshots (first at
  5.5 h, min -2.2e-3), at the 5 km probe in 4.6 % of them (min -1.3e-4, ratio up to 1.79),
  while eps stays >= 9.2e-5 everywhere: du/ds applied to *this* solution would read as
  slack, which is what the paper's sentence says.
* linear strain, a simulation of its own: never slack.  Its smallest strain over the run,
  9.30e-5, is the static strain at the subsatellite at 10 km (9.51e-5) to 2 %; du/ds > 0
  everywhere at all snapshots.  The tension follows du/ds, so the tether stretches until
  du/ds carries the load; nothing drives it slack.  The prediction is not met
  (``test_linear_strain_retrieval_stays_taut``).  The linear run differs otherwise: peak |v| at 5 km 278 m (209 m),
  peak |u - u_e| 18.2 m (24.7 m), and because its transverse force d/ds(N dv/ds) with
  N = EA du/ds is not the gradient of an energy (physics.strain), M rises at times by up
  to 98 % of M: Eq. (16) needs the energy-consistent model.
* compression = "none" never engages in the retrieval (results equal to "allowed" to 1e-9);
  under a sudden 1 m/s pay-out from rest, slack segments carry no force at all.

Series ``tension_reelout`` / ``tension_subsatellite`` / ``strain_ratio_probe`` are not
used: in runs where l changes between outputs they are computed from the strains of the
discrete *equilibrium* at l, not of the state (``simulate._Recorder.record`` calls
``self.equilibrium()``, whose ``T.diagnostics`` call overwrites ``self.work.eps`` before
``eps = self.work.eps`` is read); fixed, see the last test.
"""

from __future__ import annotations

import numpy as np
import pytest

from tetherdyn.analysis import equilibrium_tension_n
from tetherdyn.config import load_scenario
from tetherdyn.numerics.schemes import Workspace
from tetherdyn.physics import tether
from tetherdyn.physics.strain import COMPRESSION_LAWS, STRAIN_MODELS, tension
from tetherdyn.simulate import Problem, Result, simulate

HOUR = 3600.0
PROBE = 5000.0  # m from the subsatellite (the scenario's probe)

_CACHE: dict[str, Result] = {}


def _retrieve(strain: str = "large_deflection", compression: str = "allowed") -> Result:
    key = f"{strain}/{compression}"
    if key not in _CACHE:
        r = simulate(
            load_scenario(
                "retrieve",
                [
                    f"numerics.strain={strain}",
                    f"numerics.compression={compression}",
                    "output.snapshot_interval=60",
                ],
            )
        )
        assert r.status == "completed", r.message
        _CACHE[key] = r
    return _CACHE[key]


@pytest.fixture(scope="module")
def large() -> Result:
    return _retrieve("large_deflection")


@pytest.fixture(scope="module")
def linear() -> Result:
    return _retrieve("linear")


def _slopes(r: Result) -> tuple[np.ndarray, np.ndarray]:
    """(du/ds, dv/ds) of the interior segments j -> j+1 at every snapshot (NaN if undeployed)."""
    dx = r.scenario.numerics.dx
    u, v = r.snapshot_u, r.snapshot_v
    return (u[:, :-1] - u[:, 1:]) / dx, (v[:, :-1] - v[:, 1:]) / dx


def _probe_segment(r: Result) -> int:
    return round(PROBE / r.scenario.numerics.dx)


def _static_strain_at_subsatellite(r: Result, length: float = 10e3) -> float:
    p = r.scenario.system
    return float(equilibrium_tension_n(p, length, length)) / p.axial_stiffness


# --------------------------------------------------------------------------------------
# large deflection: du/ds < 0 while the tether is taut
# --------------------------------------------------------------------------------------


def test_snapshot_strains_are_the_model_strains(large):
    """The reconstruction is the kernel's: min over the snapshots of eps_LD agrees with the
    recorded ``strain_min`` at the snapshot times (to 1e-12; the reel-out segment aside)."""
    dus, dvs = _slopes(large)
    eps = dus + 0.5 * dvs**2
    idx = np.searchsorted(large.time, large.snapshot_time)
    recorded = large.series["strain_min"][idx]
    interior_min = np.nanmin(eps, axis=1)
    assert np.all(interior_min >= recorded - 1e-12)
    assert np.median(np.abs(interior_min - recorded)) <= 1e-12


def test_large_deflection_du_ds_negative_while_taut(large):
    """Fig. 5g: (1/2)(dv/ds)^2 / eps > 1 at 5 km at some time, i.e. du/ds < 0 there, with
    eps > 0 everywhere at all times (measured ratio max 1.79 at 6.2 h, du/ds min -1.3e-4 at
    the probe, -2.2e-3 on the tether; eps min 9.2e-5; no output flagged slack)."""
    dus, dvs = _slopes(large)
    j = _probe_segment(large)
    eps_probe = dus[:, j] + 0.5 * dvs[:, j] ** 2
    ratio = 0.5 * dvs[:, j] ** 2 / eps_probe
    assert np.nanmax(ratio) > 1.0, np.nanmax(ratio)
    assert np.nanmin(dus[:, j]) < 0.0
    assert np.all(eps_probe[np.isfinite(eps_probe)] > 0)
    assert np.nanmin(dus) < 0.0
    assert np.all(large.series["strain_min"] > 0)
    assert not large.series["slack"].any()
    assert "first_slack_time_s" not in large.attrs


def test_du_ds_negative_for_a_large_part_of_the_retrieval(large):
    """du/ds < 0 somewhere on the tether in > 30 % of the snapshots (measured 59 %, from 5.5 h)."""
    dus, _ = _slopes(large)
    frac = float(np.mean(np.nanmin(dus, axis=1) < 0))
    assert frac > 0.3, frac


# --------------------------------------------------------------------------------------
# linear strain: what a self-consistent eps = du/ds simulation does
# --------------------------------------------------------------------------------------


def test_linear_strain_retrieval_stays_taut(linear):
    """eps = du/ds > 0 everywhere at all outputs: min strain_min 9.30e-5, >= 0.9x the static
    strain at the subsatellite at 10 km (9.51e-5); du/ds > 0 at every snapshot."""
    strain_min = linear.series["strain_min"]
    assert np.all(strain_min > 0)
    assert strain_min.min() >= 0.9 * _static_strain_at_subsatellite(linear)
    dus, _ = _slopes(linear)
    assert np.nanmin(dus) > 0
    assert not linear.series["slack"].any()
    assert "first_slack_time_s" not in linear.attrs


def test_large_deflection_retrieval_never_closer_to_slack_than_the_final_equilibrium(large):
    """Both models: the smallest strain of the run is the final state's (measured 0.965 and
    0.978 of the static strain at the subsatellite at 10 km)."""
    assert large.series["strain_min"].min() >= 0.9 * _static_strain_at_subsatellite(large)


def test_linear_strain_retrieval_still_reaches_the_target(linear):
    """The linear model also retrieves to 10 km: 0.2 % at 8.25 h (large deflection 8.31 h)."""
    s = linear.summary()
    assert 7.5 * HOUR <= s["settle_time_0.2pct_s"] <= 10.5 * HOUR
    assert abs(s["final_length_m"] - 10e3) <= 0.002 * 10e3


def test_mission_function_decreases_only_with_the_energy_consistent_strain(large, linear):
    """Large deflection: M never above its running minimum (at 250 m).  Linear: rises of up
    to 98 % of M (measured): its transverse force is not an energy gradient, so the
    dM/dt = -k l'^2 of Eq. (16) is no longer guaranteed."""

    def rise(r: Result) -> float:
        m = r.series["mission_function"]
        return float(np.max(m / np.minimum.accumulate(m) - 1.0))

    assert rise(large) <= 1e-3
    assert rise(linear) > 0.1


# --------------------------------------------------------------------------------------
# compression = "none"
# --------------------------------------------------------------------------------------


def test_no_compression_law_never_engages_in_the_retrieval(large):
    """The retrieval is never slack, so compression='none' gives the same run (to 1e-6 rel; measured 1e-8)."""
    none = _retrieve("large_deflection", "none")
    for key in ("length", "libration", "elastic_u_subsatellite", "v_probe"):
        scale = np.max(np.abs(large.series[key]))
        assert np.max(np.abs(none.series[key] - large.series[key])) <= 1e-6 * scale, key


def _payout_state(compression: str, seconds: float):
    """Reel paying out at 1 m/s from rest at 10 km (kinematic), after ``seconds``.

    The step from l' = 0 to 1 m/s sends a strain drop of 1/c = 1.5e-4 along the tether,
    more than the static strain (~1e-4): the tether goes slack from the reel-out point.
    """
    sc = load_scenario(
        "stationkeep",
        [
            "control.law=prescribed_rate",
            "control.rate=1",
            "initial.length_rate=0",
            "initial.libration_deg=0",
            "initial.v_amplitude=0",
            "initial.u_factor=1",
            f"numerics.compression={compression}",
            f"run.duration={seconds}",
        ],
    )
    pb = Problem.from_scenario(sc)
    state, work = pb.state, Workspace.for_state(pb.state)
    assert pb.scheme.advance(state, pb.prm, pb.ctrl, pb.dt, round(seconds / sc.dt), work)
    m = state.m
    force = np.zeros_like(state.pos)
    eps = np.zeros(state.pos.shape[0])
    tether.elastic_forces(
        state.pos,
        m,
        state.length - m * pb.dx,
        pb.dx,
        STRAIN_MODELS[sc.numerics.strain],
        COMPRESSION_LAWS[compression],
        force,
        eps,
    )
    return m, eps[: m + 1], force[: m + 1], COMPRESSION_LAWS[compression]


@pytest.mark.parametrize("seconds", [5.0, 10.0, 20.0])
def test_no_compression_slack_segments_carry_no_force(seconds):
    """compression='none': every segment's tension max(eps, 0) >= 0, and every node between
    two slack segments feels exactly zero elastic force; with 'allowed' the same pay-out
    leaves such nodes loaded (compression transmitted)."""
    _, eps, force, law = _payout_state("none", seconds)
    tensions = np.array([tension(e, law) for e in eps])
    assert np.all(tensions >= 0)
    slack = eps < 0
    assert slack.any()
    both = np.nonzero(slack[1:] & slack[:-1])[0] + 1  # nodes 1..m with both segments slack
    assert both.size > 0
    assert np.all(force[both] == 0.0)
    _, eps_a, force_a, _ = _payout_state("allowed", 5.0)
    slack_a = eps_a < 0
    both_a = np.nonzero(slack_a[1:] & slack_a[:-1])[0] + 1
    assert both_a.size > 0
    assert np.max(np.abs(force_a[both_a])) > 0


def test_no_compression_payout_run_completes_and_reports_slack():
    """The whole 120-s pay-out with compression='none' completes, flags slack from the first
    output (first_slack_time_s ~ 0.5 s) and keeps every reported tension >= 0."""
    r = simulate(
        load_scenario(
            "stationkeep",
            [
                "control.law=prescribed_rate",
                "control.rate=1",
                "initial.libration_deg=0",
                "initial.v_amplitude=0",
                "numerics.compression=none",
                "run.duration=120",
                "output.interval=0.5",
            ],
        )
    )
    assert r.status == "completed", r.message
    assert r.series["slack"].any()
    assert r.attrs["first_slack_time_s"] <= 1.0
    assert np.all(r.series["tension_reelout"] >= 0)
    assert np.all(r.series["tension_subsatellite"] >= 0)


def test_reported_reelout_tension_shows_the_payout_compression():
    r = simulate(
        load_scenario(
            "stationkeep",
            [
                "control.law=prescribed_rate",
                "control.rate=1",
                "initial.libration_deg=0",
                "initial.v_amplitude=0",
                "initial.u_factor=1",
                "run.duration=5",
                "output.interval=5",
            ],
        )
    )
    m, eps, _, _ = _payout_state("allowed", 5.0)
    ea = r.scenario.system.axial_stiffness
    assert r.series["strain_min"][-1] < 0
    assert r.series["tension_reelout"][-1] == pytest.approx(eps[m] * ea, rel=1e-6)
