"""What a new user relies on without reading the code: the time step that follows the grid,
peaks of the response (not of the initial state), output times that are whole steps, one
overview figure, every key shown, hints that find the right section, energies in joules."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tetherdyn.config import (
    PAPER_DT,
    PAPER_DX,
    ConfigError,
    load_scenario,
    scenario_to_toml,
    valid_keys,
)
from tetherdyn.metrics import response_start, summarize
from tetherdyn.results import open_results, save
from tetherdyn.simulate import simulate

EXE = Path(sys.executable).with_name("tetherdyn")


def tetherdyn(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "120"}
    return subprocess.run(
        [str(EXE), *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=env
    )


# --- the time step -------------------------------------------------------------------


@pytest.mark.parametrize("name", ["deploy", "retrieve", "stationkeep"])
def test_inherited_step_follows_dx(name):
    paper = load_scenario(name)
    assert paper.dt == PAPER_DT  # exactly the paper's step on the paper's grid
    assert paper.numerics.dx == PAPER_DX
    coarse = load_scenario(name, ["numerics.dx=1000"])
    assert coarse.dt == pytest.approx(PAPER_DT * 4, rel=1e-15)
    assert coarse.courant == pytest.approx(paper.courant, rel=1e-15)
    assert "follows dx" in coarse.dt_origin


def test_a_step_the_user_sets_stays_as_set(tmp_path):
    assert load_scenario("deploy", ["numerics.dx=1000", "numerics.dt=0.05"]).dt == 0.05
    path = tmp_path / "mine.toml"
    path.write_text('[control]\nlaw = "locked"\n[numerics]\ndt = 0.02\n')
    sc = load_scenario(path, ["numerics.dx=500"])
    assert sc.dt == 0.02 and sc.dt_origin == "set by numerics.dt"


@pytest.mark.parametrize("name", ["deploy", "retrieve"])
@pytest.mark.parametrize("dx", [250.0, 1000.0])
def test_imex_picks_its_own_default_step(name, dx):
    sc = load_scenario(name, ["numerics.scheme=imex", f"numerics.dx={dx}"])
    own = sc.scheme.default_transverse_courant
    assert own == 0.5  # the column of the accuracy table where every headline number holds
    # at most the default transverse Courant number, and not needlessly smaller: one more
    # step per output interval would be the next smaller whole fraction
    assert sc.transverse_courant <= own * (1 + 1e-12)
    n = round(sc.output.interval / sc.dt)
    assert sc.output.interval / (n - 1) * sc.transverse_wave_speed / dx > (own)
    # output times on the requested grid, and far above the explicit stability limit
    assert n * sc.dt == pytest.approx(sc.output.interval, rel=1e-12)
    assert sc.courant > 5.0
    assert "imex default" in sc.dt_origin


# --- peaks of the response -----------------------------------------------------------


def test_response_start_skips_the_relaxation_from_the_initial_state():
    t = np.linspace(0.0, 10.0, 1001)
    decaying = 15.0 * np.exp(-t) * np.cos(2.0 * t)  # starts at its largest magnitude
    i0 = response_start(decaying)
    # the first local minimum of |x| is the first zero crossing, t = pi/4
    assert t[i0] == pytest.approx(math.pi / 4, abs=0.011)
    growing = 5.0 * np.sin(t)  # from 0: the response from the first sample
    assert response_start(growing) == 0


def test_summary_reports_response_peaks_and_initial_values():
    t = np.linspace(0.0, 7200.0, 721)
    lib = np.radians(15.0 * np.cos(2 * np.pi * t / 3000.0) * np.exp(-t / 1500.0))
    torque = 400.0 * np.exp(-t / 30.0) + 100.0 + 50.0 * np.sin(2 * np.pi * t / 600.0)
    zeros = np.zeros_like(t)
    series = {
        "length": np.full_like(t, 1e4),
        "length_rate": zeros,
        "libration": lib,
        "elastic_u_subsatellite": zeros,
        "v_probe": zeros,
        "torque": torque,
        "slack": zeros,
        "strain_ratio_probe": zeros,
    }
    m = summarize(t, series)
    assert m["initial_libration_deg"] == pytest.approx(15.0)
    assert m["initial_torque_Nm"] == pytest.approx(500.0)
    # the response's largest swing is the first negative extremum of 15 e^(-t/tau) cos(w t):
    # tan(w t) = -1/(w tau), i.e. w t = pi - atan(1/(w tau))
    w, tau = 2 * math.pi / 3000.0, 1500.0
    t_ext = (math.pi - math.atan(1.0 / (w * tau))) / w
    expected = 15.0 * math.exp(-t_ext / tau) * math.cos(w * t_ext)
    assert m["peak_libration_deg"] == pytest.approx(expected, rel=1e-3)
    assert m["peak_libration_time_s"] == pytest.approx(t_ext, abs=10.0)
    # torque: not the initial 500 N m, but the response's 100 + 50 + (decayed spike)
    assert 140.0 < m["torque_max_Nm"] < 160.0


def test_retrieval_summary_does_not_report_its_initial_libration():
    r = simulate(load_scenario("retrieve", ["numerics.dx=1000", "run.duration=2h"]))
    m = r.summary()
    assert m["initial_libration_deg"] == pytest.approx(15.0)
    assert abs(m["peak_libration_deg"]) < 14.0
    assert m["peak_libration_time_s"] > 600.0


# --- output times --------------------------------------------------------------------


@pytest.fixture(scope="module")
def coarse_deploy(tmp_path_factory):
    """The deployment on dx = 1000 m for 3 h: dt = 0.146 s, which does not divide 10 s."""
    folder = tmp_path_factory.mktemp("coarse")
    path = folder / "deploy.nc"
    sc = load_scenario("deploy", ["numerics.dx=1000", "run.duration=3h"])
    save(simulate(sc), path)
    return sc, path


def test_output_times_are_whole_steps(coarse_deploy):
    sc, path = coarse_deploy
    ds = open_results(path)
    steps = round(10.0 / sc.dt)
    assert steps == 68 and sc.steps_per_output == steps
    # every output a whole number of steps: 68 per interval, the last one at the run's end
    k = np.arange(ds.time.size - 1)
    np.testing.assert_allclose(ds.time.values[:-1], k * steps * sc.dt, rtol=1e-12, atol=1e-9)
    total = round(sc.run.duration / sc.dt)
    assert ds.time.values[-1] == pytest.approx(total * sc.dt, rel=1e-12)
    assert ds.attrs["output_interval_s"] == pytest.approx(steps * sc.dt, rel=1e-15)
    assert ds.attrs["snapshot_interval_s"] == pytest.approx(
        sc.outputs_per_snapshot * steps * sc.dt, rel=1e-15
    )
    assert "9.928" in sc.output_time_note()
    # the documented way to select by time
    assert float(ds.v.sel(snapshot_time=7200.0, method="nearest").snapshot_time) == (
        pytest.approx(12 * sc.outputs_per_snapshot * steps * sc.dt)
    )


def test_plot_time_prints_the_nearest_snapshot_and_refuses_times_beyond_the_run(
    coarse_deploy, tmp_path
):
    _, path = coarse_deploy
    p = tetherdyn("plot", str(path), "--time", "2h", "--out", str(tmp_path), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    shown = float(p.stdout.split("shape at t = ")[1].split(" s")[0])
    snapshots = open_results(path).snapshot_time.values
    nearest = snapshots[np.argmin(np.abs(snapshots - 7200.0))]
    assert shown == pytest.approx(nearest, abs=1e-3) and abs(nearest - 7200.0) > 1.0
    for beyond in ("4h", "-10s"):
        p = tetherdyn("plot", str(path), "--time", beyond, "--out", str(tmp_path), cwd=tmp_path)
        assert p.returncode == 2
        assert len(p.stderr.strip().splitlines()) == 1 and "outside the run" in p.stderr


# --- one overview figure, the energy ---------------------------------------------------


def test_run_plot_and_plot_draw_the_same_overview(coarse_deploy, tmp_path):
    p = tetherdyn(
        "run",
        "deploy",
        "--set",
        "numerics.dx=1000",
        "--set",
        "run.duration=1h",
        "--out",
        str(tmp_path / "d.nc"),
        "--plot",
        str(tmp_path / "run_plot.png"),
        "-q",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert "dx = 1000 m, dt = 0.146 s" in p.stdout and "Courant c dt/dx = 0.9974" in p.stdout
    assert "peak |v| at probe (5 km)" in p.stdout
    ds = open_results(tmp_path / "d.nc")
    assert ds.attrs["overrides"] == "--set numerics.dx=1000 --set run.duration=1h"
    q = tetherdyn("plot", str(tmp_path / "d.nc"), "--out", str(tmp_path / "plots"), cwd=tmp_path)
    assert q.returncode == 0, q.stderr
    assert (tmp_path / "run_plot.png").read_bytes() == (
        tmp_path / "plots" / "overview.png"
    ).read_bytes()
    assert (tmp_path / "plots" / "energy.png").stat().st_size > 10_000


def test_energies_are_in_joules_and_the_balance_closes(coarse_deploy):
    sc, path = coarse_deploy
    ds = open_results(path)
    for name in ("hamiltonian", "modified_hamiltonian", "equilibrium_hamiltonian"):
        assert ds[name].attrs["units"] == "J"
    assert ds["reel_work"].attrs["units"] == "J" and ds["energy_inflow"].attrs["units"] == "J"
    assert ds["mission_function"].attrs["units"] == "1"
    assert "dimensionless" in ds["mission_function"].attrs["long_name"]
    # the moving-boundary balance H_hat(t) - H_hat(0) = -W_reel + E_in, in J
    hat = ds.modified_hamiltonian.values
    work = ds.energy_inflow.values - ds.reel_work.values
    assert np.max(np.abs(hat - hat[0] - work)) < 1e-4 * np.max(np.abs(work))
    # the excess energy of the static equilibrium's motion: H_hat - H_hat_e >= 0, order kJ..MJ
    # (kinetic energy of the 500-kg subsatellite at 10 m/s alone is 25 kJ)
    excess = hat[0] - ds.equilibrium_hamiltonian.values[0]
    assert 0.5 * sc.system.subsatellite_mass * 10.0**2 < excess < 1e7
    assert "5000 m from the subsatellite" in ds["v_probe"].attrs["long_name"]


def test_results_files_of_the_earlier_layout_still_open(coarse_deploy, tmp_path):
    """Files that named the probe series elastic_v_probe and held energies dimensionless."""
    _, path = coarse_deploy
    ds = open_results(path)
    energy_unit = (
        ds.attrs["param.system.youngs_modulus"]
        * ds.attrs["param.system.cross_section"]
        * ds.attrs["param.system.tether_length"]
    )
    old = ds.rename({"v_probe": "elastic_v_probe"})
    old["hamiltonian"] = old["hamiltonian"] / energy_unit
    old["hamiltonian"].attrs["units"] = "1"
    old.to_netcdf(tmp_path / "old.nc", engine="h5netcdf")
    again = open_results(tmp_path / "old.nc")
    assert "v_probe" in again and "elastic_v_probe" not in again
    np.testing.assert_allclose(again.hamiltonian.values, ds.hamiltonian.values, rtol=1e-15)
    assert again.hamiltonian.attrs["units"] == "J"


# --- every key shown, hints ----------------------------------------------------------


@pytest.mark.parametrize("name", ["deploy", "retrieve", "stationkeep"])
def test_show_lists_every_key_and_the_file_runs_as_the_scenario(name, tmp_path):
    text = scenario_to_toml(load_scenario(name))
    listed = set()
    section = ""
    for line in text.splitlines():
        if line.startswith("["):
            section = line.strip("[]")
        elif "=" in line:
            key = line.lstrip("# ").split("=")[0].strip()
            listed.add(f"{section}.{key}" if section else key)
    # every key of every section; of [control], every key of the scenario's own law (a key
    # of another law is refused there)
    law_keys = {f"control.{k}" for k in type(load_scenario(name).control).model_fields}
    expected = {k for k in valid_keys() if not k.startswith("control.")} | law_keys
    assert listed == expected
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    again = load_scenario(path)
    assert again == load_scenario(name).model_copy(update={"name": again.name})
    # a step left unset in the shown file still follows dx
    assert load_scenario(path, ["numerics.dx=500"]).dt == pytest.approx(2 * PAPER_DT)


@pytest.mark.parametrize(
    ("key", "meant"),
    [
        ("numerics.a2", "control.a2"),
        ("system.dx", "numerics.dx"),
        ("run.interval", "output.interval"),
    ],
)
def test_unknown_key_hint_searches_every_section(key, meant):
    with pytest.raises(ConfigError, match=f"did you mean '{meant}'"):
        load_scenario("deploy", [f"{key}=1"])
