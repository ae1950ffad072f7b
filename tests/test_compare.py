"""`tetherdyn compare`: several laws on one scenario, side by side.

* a two-law comparison on a coarse grid end to end: a results file per run, the tables
  (a row per run, units in the header), the overlaid figures (no out-of-plane panel for
  planar results); the table's metrics are those computed from each run's own results
  file, and the motor energy balance closes on the Hamiltonian: the integral of the motor
  power -Tr l'/r_D equals H(t) - H(0) (Sec. 2.5 of docs/model.md) to the sampling error;
* shared control overrides go to the laws that have them;
* bad input is refused before any run, by the CLI with exit code 2 and one line.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tetherdyn import ConfigError
from tetherdyn.compare import (
    COLUMNS,
    build_runs,
    compare,
    comparison_metrics,
    read_compare,
    spec_from_laws,
)
from tetherdyn.results import open_results

CLI = str(Path(sys.executable).with_name("tetherdyn"))

TWO_LAWS = """
scenario = "deploy"
set = ["numerics.dx=1000", "run.duration=900", "output.interval=10"]
window = "5min"

[[run]]
label = "mission function"
set = []

[[run]]
label = "Rupp, quintic reference"
set = ['control.law="rupp_tension"', "control.start_length=10km", "control.duration=10h"]
"""


@pytest.fixture(scope="module")
def two_law_comparison(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cmp")
    (folder / "two.toml").write_text(TWO_LAWS)
    lines: list[str] = []
    result = compare(read_compare(folder / "two.toml"), folder / "out", progress=lines.append)
    return folder / "out", result, lines


def test_a_two_law_comparison_writes_every_file(two_law_comparison):
    out, result, lines = two_law_comparison
    assert [o.label for o in result.runs] == ["mission function", "Rupp, quintic reference"]
    assert [o.path.name for o in result.runs] == [
        "mission_function.nc",
        "rupp_quintic_reference.nc",
    ]
    for o in result.runs:
        assert o.record["status"] == "completed", o.record
        assert o.path.is_file() and o.path.parent == (out / "runs").resolve()
    assert (out / "comparison.md").is_file() and (out / "comparison.csv").is_file()
    names = {p.name for p in result.figures}
    assert names == {
        "compare_length.png",
        "compare_libration.png",
        "compare_v_probe.png",
        "compare_torque.png",
        "compare_power.png",
        "comparison.png",
    }  # planar results: no out-of-plane libration panel
    assert all(p.stat().st_size > 10_000 for p in result.figures)
    assert any("[2/2] Rupp, quintic reference: completed" in line for line in lines)


def test_the_table_has_a_row_per_run_with_the_metrics_of_its_results_file(two_law_comparison):
    out, result, _ = two_law_comparison
    with open(out / "comparison.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["label"] for r in rows] == [o.label for o in result.runs]
    assert list(rows[0]) == [c for c, _ in COLUMNS]
    for row, o in zip(rows, result.runs, strict=True):
        ds = open_results(o.path)
        assert row["law"] == ds.attrs["control_law"]
        expected = comparison_metrics(ds, 300.0)
        for name, value in expected.items():
            got = float(row[name])
            assert (math.isnan(got) and math.isnan(value)) or got == value, name
        # a few of them computed here from the file's series
        t = ds["time"].values
        late = t >= t[-1] - 300.0
        assert float(row["residual_abs_v_probe_m"]) == pytest.approx(
            np.mean(np.abs(ds["v_probe"].values[late])), rel=1e-12
        )
        tension = min(ds["tension_reelout"].min(), ds["tension_subsatellite"].min())
        assert float(row["min_tension_N"]) == pytest.approx(float(tension), rel=1e-12)
        assert math.isnan(float(row["peak_libration_out_of_plane_deg"]))  # planar
    md = (out / "comparison.md").read_text().splitlines()
    header = next(line for line in md if line.startswith("| run |"))
    for unit in ("[s]", "[deg]", "[m]", "[N m]", "[W]", "[J]", "[N]"):
        assert unit in header
    assert sum(1 for line in md if line.startswith("| mission function |")) == 1
    assert sum(1 for line in md if line.startswith("| Rupp, quintic reference |")) == 1


def test_motor_energy_closes_on_the_hamiltonian(two_law_comparison):
    """dH/dt = -Tr l'/r_D (the reel equation with the work-conjugate reel force): the net
    motor energy (positive minus negative power, from the interval means of the torque
    and the reel rate) equals H(end) - H(0) to 5e-3 (measured 6.3e-4 for the mission
    function and 3.0e-3 for Rupp's law over 900 s; the torque sampled every 10 s alone
    would miss by 0.6 % and 65 %: Rupp's torque oscillates faster than the interval).
    Both deployments brake: the torque opposes the tension while the reel pays out."""
    _, result, _ = two_law_comparison
    for o in result.runs:
        ds = open_results(o.path)
        m = o.metrics
        h = ds["hamiltonian"].values
        net = m["motor_energy_J"] - m["braking_energy_J"]
        assert net == pytest.approx(h[-1] - h[0], rel=5e-3), o.label
        assert m["braking_energy_J"] > 0


def test_shared_control_overrides_go_to_the_laws_that_have_them():
    spec = spec_from_laws(
        "deploy",
        ["mission_function", "rupp_tension"],
        ["numerics.dx=1000", "control.a2=0.003", "control.virtual_mass=80"],
    )
    (_, mf), (_, rupp) = build_runs(spec)
    assert mf.control.law == "mission_function" and mf.control.a2 == 0.003
    assert rupp.control.law == "rupp_tension" and rupp.control.virtual_mass == 80
    assert rupp.control.target_length == 100e3  # kept from the scenario file
    with pytest.raises(ConfigError) as info:
        build_runs(spec_from_laws("deploy", ["mission_function"], ["control.virtual_mass=80"]))
    assert info.value.key == "control.virtual_mass"
    assert "not a setting of any compared law (mission_function)" in info.value.reason


@pytest.mark.parametrize(
    ("args", "toml", "needle"),
    [
        (["deploy", "--law", "bang_bang"], None, "control.law"),
        (["deploy", "--law", "rupp_tension", "--set", "control.zz=1"], None, "control.zz"),
        (["deploy", "--law", "rupp_tension", "--set", "control.damping=-1"], None, "[0, 1000]"),
        (["FILE"], 'scenario = "deploy"\n[[run]]\nset = []\n', "run[1].label: required"),
        (["FILE"], 'scenario = "deploy"\n', "run: required"),
        (["FILE"], 'scenario = "deploy"\nruns = 1\n', "unknown key"),
        (
            ["FILE"],
            'scenario = "deploy"\n[[run]]\nlabel = "a"\nset = ["control.k=-1"]\n',
            "[run 'a']",
        ),
        (
            ["FILE", "--set", "numerics.dx=-5"],
            'scenario = "deploy"\n[[run]]\nlabel = "a"\nset = []\n',
            "numerics.dx",
        ),
        (["missing.toml"], None, "no such file"),
        (["deploy"], None, "give --law NAME"),
    ],
)
def test_bad_input_is_refused_with_exit_2_and_one_line(tmp_path, args, toml, needle):
    if toml is not None:
        (tmp_path / "c.toml").write_text(toml)
    argv = [str(tmp_path / "c.toml") if a == "FILE" else a for a in args]
    p = subprocess.run(
        [CLI, "compare", *argv, "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert lines[0].startswith("tetherdyn: error: ")
    assert not (tmp_path / "out" / "runs").exists()  # refused before any run


def test_set_and_window_on_the_command_line_join_a_comparison_file(tmp_path):
    """``--set`` is applied to every run of a comparison file after the file's own shared
    overrides (here coarsening and shortening it), ``--window`` replaces its window."""
    import xarray as xr

    (tmp_path / "c.toml").write_text(
        'scenario = "stationkeep"\nset = ["run.duration=600"]\nwindow = "1h"\n'
        '[[run]]\nlabel = "locked"\nset = []\n'
    )
    p = subprocess.run(
        [
            CLI,
            "compare",
            str(tmp_path / "c.toml"),
            "--set",
            "numerics.dx=2000",
            "--set",
            "run.duration=120",
            "--window",
            "60s",
            "--out",
            str(tmp_path / "out"),
            "-q",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    (nc,) = (tmp_path / "out" / "runs").glob("*.nc")
    with xr.open_dataset(nc) as ds:
        # the command line's duration (to one step) and grid, not the file's
        assert float(ds["time"][-1]) == pytest.approx(120.0, abs=0.5)
        assert float(ds.attrs["param.numerics.dx"]) == 2000.0
    table = (tmp_path / "out" / "comparison.md").read_text()
    assert "residual window: the last 60 s" in table  # --window, not the file's 1 h


@pytest.mark.slow
def test_the_cli_on_a_local_dask_cluster(tmp_path):
    """--workers 1: the runs go through the sweep's cluster helpers; same table."""
    p = subprocess.run(
        [
            CLI,
            "compare",
            "stationkeep",
            "--law",
            "locked",
            "--law",
            "prescribed_torque",
            "--set",
            "numerics.dx=1000",
            "--set",
            "run.duration=300",
            "--workers",
            "1",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    with open(tmp_path / "out" / "comparison.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["label"] for r in rows] == ["locked", "prescribed_torque"]
    assert all(r["status"] == "completed" for r in rows)


def test_the_example_comparison_file_validates():
    """examples/compare/deploy_laws.toml (the table in docs/control.md): every run builds."""
    path = Path(__file__).parents[1] / "examples" / "compare" / "deploy_laws.toml"
    built = build_runs(read_compare(path))
    assert [sc.control.law for _, sc in built] == [
        "mission_function",
        "rupp_tension",
        "reference_profile",
        "prescribed_rate",
        "exponential_rate",
    ]
    assert all(sc.numerics.dx == 1000 and sc.run.duration == 72000 for _, sc in built)


def test_the_retrieval_comparison_file_validates():
    """examples/compare/retrieve_laws.toml (the boundary damper beside the paper's law)."""
    path = Path(__file__).parents[1] / "examples" / "compare" / "retrieve_laws.toml"
    built = build_runs(read_compare(path))
    assert [sc.control.law for _, sc in built] == [
        "mission_function",
        "boundary_damper",
        "rupp_tension",
    ]
    assert all(sc.numerics.dx == 1000 and sc.run.duration == 72000 for _, sc in built)


def test_a_run_that_stops_early_is_a_row_with_its_status(tmp_path):
    """The exponential law stopping at once at 10.5 km from 2.1 m/s stops as diverged at
    318 s at the paper's Courant number (tests/test_laws_classic.py); its row says so, has
    no time to target, and the metrics of what it recorded; a stale file of an earlier
    comparison under the same label is not read."""
    spec = read_compare(
        {
            "scenario": "stationkeep",
            "set": [
                "numerics.dx=1000",
                "run.duration=600",
                "initial.libration_deg=0",
                "initial.v_amplitude=0",
                "initial.u_factor=1",
            ],
            "run": [
                {"label": "held", "set": []},
                {
                    "label": "stop",
                    "set": [
                        'control.law="exponential_rate"',
                        "control.rate_constant=2e-4",
                        "control.target_length=10.5km",
                        "initial.length_rate=2",
                    ],
                },
            ],
        }
    )
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "stop.nc").write_text("stale")
    result = compare(spec, tmp_path, plot=False)
    held, stop = result.runs
    assert held.record["status"] == "completed"
    assert stop.record["status"] == "diverged", stop.record
    assert math.isnan(stop.metrics["time_to_target_s"])
    assert stop.metrics["final_length_m"] == 10.5e3
    assert stop.metrics["residual_window_s"] < 600
    md = (tmp_path / "comparison.md").read_text()
    assert "| stop | exponential_rate | diverged | n/a |" in md
    assert result.figures == []


def test_out_of_plane_libration_is_drawn_and_tabled_only_when_recorded(
    two_law_comparison, tmp_path
):
    """Results with the series ``libration_out_of_plane`` (the 3-D kernels' results) get
    the panel and the metric; planar ones neither (the fixture's files)."""
    from tetherdyn.plotting_compare import plot_comparison

    _, result, _ = two_law_comparison
    planar = open_results(result.runs[0].path)
    spatial = planar.copy()
    phi = 0.02 * np.sin(2e-3 * planar["time"].values)
    spatial["libration_out_of_plane"] = ("time", phi, {"units": "rad"})
    names = {p.name for p in plot_comparison([("planar", planar), ("3-D", spatial)], tmp_path)}
    assert "compare_libration_out_of_plane.png" in names
    m = comparison_metrics(spatial, 300.0)
    assert m["peak_libration_out_of_plane_deg"] == pytest.approx(np.degrees(np.max(np.abs(phi))))
    names = {p.name for p in plot_comparison([("planar", planar)], tmp_path / "planar")}
    assert "compare_libration_out_of_plane.png" not in names
