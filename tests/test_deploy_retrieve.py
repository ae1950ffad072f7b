"""The paper's deployment (Eq. 20, Figs. 4a-4g) and retrieval (Eq. 21, Figs. 5a-5g), full size.

Built-in ``deploy`` and ``retrieve`` scenarios: dx = 250 m, dt = 0.0365 s (Courant 0.9974),
20 h, mission-function law.  Each full run happens once per session (module fixtures);
the grid-independence runs use dx = 500 m and 125 m at the same Courant number.

Bands are the project's own (around the paper's values, read from the text of Sec. V);
"early" means the first 2 h, the "final phase" the last 5 h (t >= 15 h).  Every number
measured here is listed in docs/validation_deploy_retrieve.md.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tetherdyn.analysis import equilibrium_tension_n
from tetherdyn.config import load_scenario
from tetherdyn.metrics import last_exceedance, moving_average, settle_time
from tetherdyn.simulate import Result, simulate

HOUR = 3600.0
COURANT = 0.9973698745534  # the paper's dt = 0.0365 s at dx = 250 m
EARLY = 2 * HOUR
FINAL_PHASE = 15 * HOUR  # the last 5 h of the 20-h runs

_CACHE: dict[tuple[str, float], Result] = {}


def _run(name: str, dx: float = 250.0) -> Result:
    """The built-in scenario (snapshots every 60 s), at dx with the paper's Courant number."""
    key = (name, dx)
    if key not in _CACHE:
        overrides = ["output.snapshot_interval=60"]
        if dx != 250.0:
            overrides += [f"numerics.dx={dx}", f"numerics.courant={COURANT}"]
        result = simulate(load_scenario(name, overrides))
        _CACHE[key] = result
    return _CACHE[key]


@pytest.fixture(scope="module")
def deploy() -> Result:
    return _run("deploy")


@pytest.fixture(scope="module")
def retrieve() -> Result:
    return _run("retrieve")


def _h(r: Result) -> np.ndarray:
    return r.time / HOUR


def _deg(r: Result) -> np.ndarray:
    return np.degrees(r.series["libration"])


def _libration_period(r: Result) -> float:
    """2 pi / (sqrt(3) Omega): the in-plane libration period, s (51 min)."""
    return 2 * math.pi / (math.sqrt(3) * r.scenario.system.orbit_rate)


def _smoothed(r: Result, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) averaged over one libration period (the libration oscillation removed)."""
    dt_out = float(np.median(np.diff(r.time)))
    window = round(_libration_period(r) / dt_out)
    return moving_average(r.time, window), moving_average(values, window)


def _holding_torque(r: Result, length: float) -> float:
    """r_D T_e(l, x = 0): the drum torque that holds the static equilibrium (Eqs. 6-7, 2a)."""
    p = r.scenario.system
    return p.drum_radius * float(equilibrium_tension_n(p, length, 0.0))


def _probe_strain_ratio(r: Result, distance: float = 5000.0) -> np.ndarray:
    """(1/2)(dv/ds)^2 / eps of the segment at ``distance`` from the subsatellite, from the
    snapshots (u, v at the nodes; eps = du/ds + (1/2)(dv/ds)^2 as the kernel forms it).

    Not the series ``strain_ratio_probe``: while l changes it divides by the strain of the
    discrete equilibrium, not of the state (see tests/test_strain_models.py).
    """
    dx = r.scenario.numerics.dx
    j = round(distance / dx)
    u, v = r.snapshot_u, r.snapshot_v
    dus = (u[:, j] - u[:, j + 1]) / dx
    dvs = (v[:, j] - v[:, j + 1]) / dx
    return 0.5 * dvs**2 / (dus + 0.5 * dvs**2)


def _mission_function_decreasing(m: np.ndarray) -> tuple[float, float]:
    """(largest rise of M above its running minimum relative to it, decades of decrease)."""
    running_min = np.minimum.accumulate(m)
    return float(np.max(m / running_min - 1.0)), float(np.log10(m[0] / m[-1]))


# --------------------------------------------------------------------------------------
# both runs
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_full_runs_complete(name):
    r = _run(name)
    assert r.status == "completed", r.message
    assert r.time[-1] == pytest.approx(20 * HOUR, abs=1.0)
    for key in ("length", "libration", "elastic_u_subsatellite", "v_probe", "torque"):
        assert np.all(np.isfinite(r.series[key])), key
    assert r.attrs["courant"] == pytest.approx(COURANT, rel=1e-9)


@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_eq16_mission_function_decreases_as_minus_k_integral_of_rate_squared(name):
    """M(t) - M(0) = -k int l'^2 dt within 1 % of the integral's final value, every output.

    Measured max |M - M0 + D| / D(T): deploy 3.2e-5, retrieve 7.5e-5 (250 m); the residual
    halves with dx (6.5e-5 / 1.5e-5 and 1.5e-4 / 3.5e-5 at 500 / 125 m).
    """
    s = _run(name).series
    m, dis = s["mission_function"], s["mission_dissipation"]
    assert np.all(np.isfinite(m)) and dis[-1] > 0
    assert np.all(np.diff(dis) >= 0)  # k l'^2 >= 0
    err = np.max(np.abs((m - m[0]) + dis)) / dis[-1]
    assert err <= 0.01, err


@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_mission_function_decreases(name):
    """log M decreases: M never rises above its running minimum by more than 0.1 %.

    Eq. (16) holds to leading order only (docs/model.md, correction E7): the discrete dM/dt = -k l'^2 + r with r
    of second order in the strain and sign-indefinite.  Late in the run l' -> 0, so r can
    win for a moment: measured rises (deploy only, all after 18.8 h, when M has fallen six
    decades to ~3e-10) reach 1.25e-4 of M (1e-4 at 125 m); the retrieval never rises at
    250 m (2e-7 at 125 m).  Required: rises <= 1e-3 of M and M down >= 4 decades.
    """
    m = _run(name).series["mission_function"]
    assert np.all(m > 0)
    rise, decades = _mission_function_decreasing(m)
    assert rise <= 1e-3, rise
    assert decades >= 4.0, decades


@pytest.mark.parametrize(("name", "target"), [("deploy", 100e3), ("retrieve", 10e3)])
def test_steady_torque_is_the_equilibrium_holding_torque(name, target):
    """Mean torque over the final phase = r_D T_e(l_m, 0) within 0.5 % (measured -0.05 %, +0.01 %)."""
    r = _run(name)
    steady = float(np.mean(r.series["torque"][r.time >= FINAL_PHASE]))
    assert steady == pytest.approx(_holding_torque(r, target), rel=5e-3)


# --------------------------------------------------------------------------------------
# deployment, Figs. 4a-4g
# --------------------------------------------------------------------------------------


def test_deploy_length_rises_monotonically(deploy):
    """No decrease between outputs larger than 1 mm (numerical noise); measured: none at all,
    the smallest 10-s increment is +8 mm (at 20 h)."""
    dl = np.diff(deploy.series["length"])
    assert dl.min() > -1e-3, dl.min()
    assert deploy.series["length"][0] == pytest.approx(10e3)


def test_deploy_settles_at_100_km_in_15_hours(deploy):
    """Within 0.2 % of 100 km from 15 +- 2 h on (measured 15.12 h)."""
    s = deploy.summary()
    t02 = s["settle_time_0.2pct_s"] / HOUR
    assert 13.0 <= t02 <= 17.0, t02
    assert abs(s["final_length_m"] - 100e3) <= 0.002 * 100e3


def test_settle_times_depend_on_the_tolerance():
    """'Accomplished after N h' depends on the tolerance (docs/model.md, pitfall P1).

    Measured (250 m) deploy 1 / 0.5 / 0.2 / 0.1 %: 11.19 / 12.89 / 15.12 / 16.81 h;
    retrieve: 7.87 / 8.06 / 8.31 / 8.55 h.  Strictly later for every tighter tolerance,
    and the 1 % and 0.1 % times hours apart for the deployment.
    """
    for name, target in (("deploy", 100e3), ("retrieve", 10e3)):
        r = _run(name)
        times = [
            settle_time(r.time, r.series["length"], target, tol)
            for tol in (0.01, 0.005, 0.002, 0.001)
        ]
        assert all(np.isfinite(times)), times
        assert all(a < b for a, b in itertools.pairwise(times)), (name, times)
    dep = [
        settle_time(_run("deploy").time, _run("deploy")["length"], 100e3, t) for t in (0.01, 0.001)
    ]
    assert dep[1] - dep[0] >= 3 * HOUR


def test_deploy_libration_peak_and_sign(deploy):
    """Peak |Theta| 20-26 deg in the first 2 h (measured -23.72 deg at 0.36 h), then -> 0.

    Sign: negative.  Theta runs from the local vertical X towards the flight direction Y;
    the Coriolis acceleration -2 Omega z x (l' e_x) of material moving outward pushes it to
    -Y, behind the reel-out point.
    """
    s = deploy.summary()
    peak = s["peak_libration_deg"]
    assert 20.0 <= abs(peak) <= 26.0, peak
    assert peak < 0
    assert s["peak_libration_time_s"] <= EARLY
    lib = _deg(deploy)
    late = np.abs(lib[deploy.time >= FINAL_PHASE]).max()
    assert late <= 0.05, late  # measured 0.0099 deg
    assert late <= 0.01 * abs(peak)


def test_deploy_u_minus_ue_peaks_early_and_decays(deploy):
    """|u - u_e| at the subsatellite: peak 1.0-1.8 m early (1.36 m at 0.38 h), final phase
    below 5 % of the peak (measured 0.0096 m)."""
    du = np.abs(deploy.series["elastic_u_subsatellite"])
    i = int(np.argmax(du))
    assert 1.0 <= du[i] <= 1.8, du[i]
    assert deploy.time[i] <= EARLY
    late = du[deploy.time >= FINAL_PHASE].max()
    assert late <= 0.05 * du[i], late


def test_deploy_v_at_5_km_peaks_early_and_is_small_in_the_final_phase(deploy):
    """|v| at 5 km: peak 40-80 m early (58.3 m at 0.50 h); < 3 m in the last 5 h (2.59 m)."""
    v = np.abs(deploy.series["v_probe"])
    i = int(np.argmax(v))
    assert 40.0 <= v[i] <= 80.0, v[i]
    assert deploy.time[i] <= EARLY
    late = v[deploy.time >= FINAL_PHASE].max()
    assert late < 3.0, late


def test_deploy_steady_torque_about_300_N_m(deploy):
    """Mean torque over the last 5 h in 285-315 N m (measured 307.5 N m)."""
    steady = deploy.summary()["torque_steady_Nm"]
    assert 285.0 <= steady <= 315.0, steady


def test_deploy_strain_ratio_at_5_km_is_not_negligible(deploy):
    """Fig. 4g: (1/2)(dv/ds)^2 / eps at 5 km is not negligible (measured max 0.195 at 0.37 h,
    from the snapshots), and stays below 1 (du/ds > 0 at the probe)."""
    ratio = np.nanmax(_probe_strain_ratio(deploy))
    assert 0.05 <= ratio < 1.0, ratio
    assert deploy.summary()["slack"] == 0.0


# --------------------------------------------------------------------------------------
# retrieval, Figs. 5a-5g
# --------------------------------------------------------------------------------------


def test_retrieve_settles_at_10_km_in_9_hours(retrieve):
    """Within 0.2 % of 10 km from 9 +- 1.5 h on (measured 8.31 h)."""
    s = retrieve.summary()
    t02 = s["settle_time_0.2pct_s"] / HOUR
    assert 7.5 <= t02 <= 10.5, t02
    assert abs(s["final_length_m"] - 10e3) <= 0.002 * 10e3


def test_retrieve_libration_from_15_deg_to_zero(retrieve):
    """Theta(0) = 15 deg; |Theta| < 0.1 deg from 10.5 h on (measured max 0.018 deg)."""
    lib = _deg(retrieve)
    assert lib[0] == pytest.approx(15.0, abs=1e-9)
    late = np.abs(lib[retrieve.time >= 10.5 * HOUR]).max()
    assert late < 0.1, late


@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_coriolis_deflection_opposes_the_reel_rate(name):
    """While reeling, the libration averaged over one libration period has the sign of -l'.

    Criterion (better than the plain mean of ``reeling_mean_libration_deg``, which for the
    retrieval mixes in the decaying 15 deg start): the one-period moving average of Theta,
    where the one-period average of |l'| exceeds 1 m/s and t >= 2 h, is opposite in sign
    to l' everywhere and within 20 % of the quasi-static Coriolis deflection
    Theta_c = -(2/3) l' / (Omega l) of a point mass on a tether of varying length (from
    Theta'' + 2 (l'/l)(Theta' + Omega) + 3 Omega^2 sin Theta cos Theta = 0).  Measured:
    deployment -2.81 deg at 2 h, -0.58 at 5 h (Theta_c -2.61, -0.53); retrieval +1.81 at
    2 h, +3.60 at 5 h, +4.55 at 6 h (Theta_c +1.76, +3.42, +4.34); largest deviation from
    Theta_c 10.2 % (deploy) and 11.5 % (retrieve; 25 % at 1.5 h, where the 15 deg start has
    not yet been averaged out).  ``reeling_mean_libration_deg``: deploy -1.89, retrieve
    +2.65 deg.
    """
    r = _run(name)
    t, lib = _smoothed(r, _deg(r))
    _, rate = _smoothed(r, r.series["length_rate"])
    _, length = _smoothed(r, r.series["length"])
    omega = r.scenario.system.orbit_rate
    theta_c = np.degrees(-(2.0 / 3.0) * rate / (omega * length))
    sel = (np.abs(rate) > 1.0) & (t >= 2.0 * HOUR)
    assert sel.sum() >= 100
    assert np.all(np.sign(lib[sel]) == -np.sign(rate[sel]))
    dev = np.max(np.abs(lib[sel] / theta_c[sel] - 1.0))
    assert dev <= 0.20, dev
    mean = r.summary()["reeling_mean_libration_deg"]
    assert (mean < 0) if name == "deploy" else (mean > 0), mean


def test_retrieval_deflects_opposite_to_deployment(deploy, retrieve):
    """The paper's 'reverse direction': peak one-period-average libration -13.8 vs +4.6 deg."""
    _, dep = _smoothed(deploy, _deg(deploy))
    t, ret = _smoothed(retrieve, _deg(retrieve))
    ret = ret[t >= _libration_period(retrieve)]  # after the 15 deg start has been averaged out
    dep_peak = dep[np.argmax(np.abs(dep))]
    ret_peak = ret[np.argmax(np.abs(ret))]
    assert dep_peak < 0 < ret_peak, (dep_peak, ret_peak)


def test_retrieve_u_minus_ue(retrieve):
    """|u - u_e|: peak 15-35 m (24.65 m at 0.20 h); below 1 m for good from 15-19 h on
    (metrics.last_exceedance: measured 18.22 h; paper 'after approximately 17 h')."""
    du = retrieve.series["elastic_u_subsatellite"]
    peak = np.abs(du).max()
    assert 15.0 <= peak <= 35.0, peak
    settled = last_exceedance(retrieve.time, du, 1.0) / HOUR
    assert 15.0 <= settled <= 19.0, settled


def test_retrieve_v_at_5_km(retrieve):
    """Extreme |v| at 5 km: 130-270 m (measured 209.4 m at 6.8 h)."""
    peak = retrieve.summary()["peak_abs_v_probe_m"]
    assert 130.0 <= peak <= 270.0, peak


def test_retrieve_torque_never_negative(retrieve):
    """Fig. 5e: Tr > 0 at every output (measured min 13.0 N m, max 405 N m)."""
    torque = retrieve.series["torque"]
    assert torque.min() > 0.0, torque.min()
    assert retrieve.summary()["slack"] == 0.0


def test_retrieve_strain_ratio_exceeds_one(retrieve):
    """Fig. 5g: (1/2)(dv/ds)^2 / eps > 1 at 5 km at some time (measured max 1.79 at 6.2 h,
    first at 5.5 h, from the snapshots every 60 s; the series ``strain_ratio_probe`` says 1.90)."""
    ratio = _probe_strain_ratio(retrieve)
    assert np.nanmax(ratio) > 1.0, np.nanmax(ratio)
    assert np.all(retrieve.series["strain_min"] > 0)  # eps > 0: du/ds < 0 there


# --------------------------------------------------------------------------------------
# grid independence: dx = 500 m and 125 m at the same Courant number
# --------------------------------------------------------------------------------------


def _headline(r: Result, name: str) -> dict[str, float]:
    s = r.summary()
    _, lib = _smoothed(r, _deg(r))
    out = {
        "settle_0.2pct_h": s["settle_time_0.2pct_s"] / HOUR,
        "peak_abs_u_minus_ue_m": s["peak_abs_u_subsatellite_m"],
        "peak_abs_v_probe_m": s["peak_abs_v_probe_m"],
        "steady_torque_Nm": s["torque_steady_Nm"],
        "peak_coriolis_libration_deg": float(np.max(np.abs(lib))),
    }
    if name == "deploy":  # the retrieval's peak is its initial 15 deg
        out["peak_libration_deg"] = abs(s["peak_libration_deg"])
    return out


# Measured differences from 250 m (500 m / 125 m), %: deploy settle 0.000/-0.000, peak
# libration -0.007/+0.003, |u - u_e| +0.13/-0.002, |v| -0.004/-0.019, torque -0.003/-0.001;
# retrieve settle +0.033/0.000, Coriolis libration -0.006/+0.002, |u - u_e| +0.006/-0.008,
# |v| +0.64/-0.52, torque +0.002/+0.151.  dx = 125 m deploy: ~36 s, retrieve ~16 s.
@pytest.mark.parametrize("dx", [500.0, pytest.param(125.0, marks=pytest.mark.slow)])
@pytest.mark.parametrize("name", ["deploy", "retrieve"])
def test_grid_independence(name, dx):
    ref = _run(name)
    r = _run(name, dx)
    assert r.status == "completed", r.message
    assert r.scenario.courant == pytest.approx(COURANT, rel=1e-9)
    assert r.time[-1] == pytest.approx(ref.time[-1], abs=1.0)
    for key in ("length", "libration", "elastic_u_subsatellite", "v_probe", "torque"):
        assert np.all(np.isfinite(r.series[key])), key
    a, b = _headline(ref, name), _headline(r, name)
    for key in a:
        assert b[key] == pytest.approx(a[key], rel=0.03), (key, a[key], b[key])
