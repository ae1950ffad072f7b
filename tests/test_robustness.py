"""Robustness: bad input refused clearly, faults detected, no run ever lost.

* a table of bad inputs, each through the API (one exception type carrying the key) and
  the CLI (one line on stderr, exit code 2, no traceback);
* a hypothesis property test: random scenario values either run or are refused cleanly;
* SIGINT / SIGTERM during a deployment save partial results and a checkpoint, and the
  resumed run reproduces the uninterrupted one float for float;
* SIGKILL while a results file is being written over an existing one never leaves a
  broken file at the target path;
* a forced divergence stops with exit code 3 and a saved, marked partial file.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tetherdyn import ConfigError
from tetherdyn.config import load_scenario
from tetherdyn.control.laws import LAWS
from tetherdyn.results import open_results, save
from tetherdyn.simulate import Run, resume, simulate

TETHERDYN = str(Path(sys.executable).with_name("tetherdyn"))

# (overrides, expected key, fragment of the reason)
BAD_INPUTS = [
    (["initial.length=-5"], "initial.length", "> 0"),
    (["initial.length=0"], "initial.length", "> 0"),
    (["initial.length=200km"], "initial.length", "outside"),
    (["initial.length=130km"], "initial.length", "outside"),
    (["initial.length=100"], "initial.length", "outside"),  # shorter than 2 dx
    (["initial.length=abc"], "initial.length", "cannot read"),
    (["initial.length=10parsec"], "initial.length", "unit"),
    (["initial.libration_deg=95"], "initial.libration_deg", "< 90"),
    (["initial.u_factor=-1"], "initial.u_factor", ">= 0"),
    (["initial.v_amplitude=nan"], "initial.v_amplitude", "finite"),
    (["initial.v_modes=[1.0, inf]"], "initial.v_modes", "finite"),
    (["initial.length_rate=5"], "initial.length_rate", "locked"),
    (["initial.v_modes=[1.0, true]"], "initial.v_modes", "boolean"),
    (["system.tether_length=0"], "system.tether_length", "> 0"),
    (["system.youngs_modulus=-7e10"], "system.youngs_modulus", "> 0"),
    (["system.subsatellite_mass=0"], "system.subsatellite_mass", "> 0"),
    (["system.linear_density=inf"], "system.linear_density", "finite"),
    (["system.drum_mass=true"], "system.drum_mass", "boolean"),
    (["system.orbit_rate=-1e-3"], "system.orbit_rate", "> 0"),
    (["numerics.dx=0"], "numerics.dx", "> 0"),
    (["numerics.dx=50km"], "numerics.dx", "coarse"),
    (["numerics.dt=-0.01"], "numerics.dt", "> 0"),
    (["numerics.dt=0.05"], "numerics.dt", "stability limit"),
    (["numerics.courant=1.2"], "numerics.courant", "stability limit"),
    (['numerics.scheme="rk4"'], "numerics.scheme", "explicit"),
    (['numerics.strain="quadratic"'], "numerics.strain", "large_deflection"),
    (['numerics.compression="maybe"'], "numerics.compression", "allowed"),
    (["numerics.strain_limit=0"], "numerics.strain_limit", "> 0"),
    (["numerics.dtt=0.01"], "numerics.dtt", "did you mean 'numerics.dt'"),
    (["numeric.dx=250"], "numeric.dx", "unknown key"),
    (['control.law="bang_bang"'], "control.law", "mission_function"),
    (['control.law="mission_function"'], "control.target_length", "required by law"),
    (
        ['control.law="mission_function"', "control.target_length=140km"],
        "control.target_length",
        "outside",
    ),
    (
        ['control.law="mission_function"', "control.target_length=0"],
        "control.target_length",
        "> 0",
    ),
    (
        ['control.law="mission_function"', "control.target_length=20km", "control.a2=-0.002"],
        "control.a2",
        "> 0",
    ),
    (
        ['control.law="mission_function"', "control.target_length=20km", "control.k=0"],
        "control.k",
        "> 0",
    ),
    (["control.a2=0.004"], "control.a2", "not a setting of law 'locked'"),
    (
        ['control.law="prescribed_rate"', "control.torque=5"],
        "control.torque",
        "its settings: motor_efficiency, power_limit, rate, rate_limit, rate_loop_gain, regenerative_efficiency, target_length, torque_limit",
    ),
    (["control.torque_limit=-5"], "control.torque_limit", "> 0"),
    (["run.duration=0"], "run.duration", "> 0"),
    (["run.duration=-1h"], "run.duration", "> 0"),
    (["run.duration=5y"], "run.duration", "unit"),
    (["output.interval=0.001"], "output.interval", "shorter than the time step"),
    (["output.probe_distance=20km"], "output.probe_distance", "less than the deployed length"),
    (["output.probe_distance=-1"], "output.probe_distance", ">= 0"),
    (["runduration=5"], "runduration", "unknown key"),
]


@pytest.mark.parametrize(("overrides", "key", "fragment"), BAD_INPUTS)
def test_bad_input_api(overrides, key, fragment):
    with pytest.raises(ConfigError) as info:
        load_scenario("stationkeep", overrides)
    assert info.value.key == key
    assert fragment in str(info.value), str(info.value)


def _cli(args, cwd=None, timeout=120):
    return subprocess.run(
        [TETHERDYN, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout, check=False
    )


def test_bad_input_cli_table(tmp_path):
    """Every bad input of the table, through the real CLI: exit 2, one line, no traceback.

    One process per input would cost ~1 s each; the CLI's main() is driven in-process
    instead (it is what the console script calls), and one real subprocess is checked.
    """
    from tetherdyn import cli

    assert len(BAD_INPUTS) >= 30
    for overrides, key, fragment in BAD_INPUTS:
        argv = ["tetherdyn", "run", "stationkeep", "--out", str(tmp_path / "x.nc")]
        for o in overrides:
            argv += ["--set", o]
        code, err = _main_in_process(cli, argv)
        lines = [line for line in err.splitlines() if line.strip()]
        assert code == 2, (overrides, err)
        assert len(lines) == 1, (overrides, err)
        assert key in lines[0] and fragment in lines[0], lines[0]
        assert "Traceback" not in err
    proc = _cli(["run", "stationkeep", "--set", "numerics.courant=1.2"])
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "stability limit" in proc.stderr


def _main_in_process(cli, argv):
    import contextlib
    import io

    err = io.StringIO()
    old = sys.argv
    sys.argv = argv
    code = 0
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            cli.main()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    finally:
        sys.argv = old
    return code, err.getvalue()


def test_malformed_toml_names_file_line_and_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[initial]\nlength = 10000\nlibration_deg = = 5\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(bad)
    msg = str(info.value)
    assert str(bad) in msg and "line 3" in msg and "column" in msg
    proc = _cli(["run", str(bad)])
    assert proc.returncode == 2 and "line 3" in proc.stderr and "Traceback" not in proc.stderr


def test_both_transverse_shapes_in_a_file_are_refused(tmp_path):
    f = tmp_path / "both.toml"
    f.write_text("[initial]\nv_amplitude = 2.0\nv_modes = [1.0, 0.5]\n")
    with pytest.raises(ConfigError, match="either") as info:
        load_scenario(f)
    assert info.value.key == "initial.v_modes"
    # on the command line the later override replaces the other form
    sc = load_scenario("stationkeep", ["initial.v_modes=[1.0, 0.5]"])
    assert sc.initial.mode_amplitudes == (1.0, 0.5)


def test_unknown_section_and_missing_file(tmp_path):
    bad = tmp_path / "sec.toml"
    bad.write_text("[numeric]\ndx = 250\n")
    with pytest.raises(ConfigError, match="did you mean 'numerics'"):
        load_scenario(bad)
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="unknown scenario"):
        load_scenario("deploi")


# --- property test ---------------------------------------------------------------------

SCENARIO_VALUES = st.fixed_dictionaries(
    {
        "initial.length": st.one_of(
            st.floats(-5e3, 140e3), st.sampled_from([math.nan, math.inf, -math.inf])
        ),
        "initial.libration_deg": st.one_of(st.floats(-100, 100), st.just(math.nan)),
        "initial.u_factor": st.floats(-0.5, 3.0),
        "initial.v_amplitude": st.floats(-500, 500),
        "numerics.dx": st.sampled_from([500.0, 1000.0, 2000.0, -1.0, 0.0]),
        "numerics.courant": st.floats(0.05, 1.3),
        "control.law": st.sampled_from(["locked", "mission_function", "prescribed_rate", "warp"]),
        "control.target_length": st.floats(-1e3, 150e3),
        "control.rate": st.floats(-20, 20),
        "control.a2": st.floats(-0.01, 0.05),
        "run.duration": st.floats(-10, 900),
        "output.probe_distance": st.floats(0, 20e3),
    }
)


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(values=SCENARIO_VALUES)
def test_random_scenarios_run_or_are_refused_cleanly(values, tmp_path):
    overrides = dict(values)
    law = overrides["control.law"]
    if law in LAWS:  # only the chosen law's own keys (any other key is refused by name)
        own = LAWS[law].Settings.model_fields
        overrides = {
            k: v
            for k, v in overrides.items()
            if not k.startswith("control.") or k.split(".", 1)[1] in own
        }
    if overrides["control.law"] == "prescribed_rate":
        overrides["initial.length_rate"] = overrides["control.rate"]
    overrides["output.interval"] = 60.0
    try:
        scenario = load_scenario("stationkeep", overrides)
    except ConfigError as exc:
        assert exc.key and exc.reason  # refused with a key and a reason
        return
    result = simulate(scenario)  # anything but ConfigError must not raise
    assert result.status in {"completed", "diverged", "stopped"}
    path = save(result, tmp_path / "r.nc")
    ds = open_results(path)
    for name, var in ds.data_vars.items():
        if name in ("u", "v"):
            continue  # NaN marks undeployed nodes there, by definition
        assert np.isfinite(np.asarray(var.values, dtype=float)).all(), (name, ds.attrs["status"])
    if ds.attrs["status"] == "completed":
        assert ds["time"].values[-1] == pytest.approx(
            scenario.run.duration, abs=scenario.dt * 1.01 + 1e-9
        )


# --- faults during a run ----------------------------------------------------------------


def test_forced_divergence_exit_3_and_marked_partial_file(tmp_path):
    out = tmp_path / "div.nc"
    proc = _cli(
        [
            "run",
            "stationkeep",
            "--set",
            "numerics.courant=1.05",
            "--set",
            "numerics.unsafe=true",
            "--out",
            str(out),
            "-q",
        ]
    )
    assert proc.returncode == 3, proc.stderr
    assert "diverged" in proc.stderr and "Traceback" not in proc.stderr
    ds = open_results(out)
    assert ds.attrs["status"] == "diverged"
    assert "t = " in ds.attrs["message"]
    for name, var in ds.data_vars.items():
        if name not in ("u", "v"):
            assert np.isfinite(var.values).all(), name  # no NaN written, the last record is finite


def test_strain_beyond_limit_stops_as_diverged():
    """A physically absurd start (u = 10 u_e at 100 km: strain ~1.4 %) with a tight limit."""
    sc = load_scenario(
        "stationkeep",
        [
            "initial.length=100km",
            "initial.u_factor=10",
            "numerics.strain_limit=0.005",
            "run.duration=600",
            "numerics.dx=1000",
        ],
    )
    r = simulate(sc)
    assert r.status == "diverged"
    assert "strain" in r.message and "numerics.strain_limit" in r.message


def test_reeled_fully_in_stops_cleanly():
    sc = load_scenario(
        "stationkeep",
        [
            'control.law="prescribed_rate"',
            "control.rate=-20",
            "initial.length_rate=-20",
            "initial.length=5km",
            "output.probe_distance=1km",
            "numerics.dx=500",
            "run.duration=1h",
            "initial.libration_deg=0",
            "initial.v_amplitude=0",
        ],
    )
    r = simulate(sc)
    assert r.status == "stopped" and "reeled fully in" in r.message
    assert r.time[-1] < 3600.0


def test_torque_limit_saturates_and_is_reported(tmp_path):
    out = tmp_path / "sat.nc"
    proc = _cli(
        [
            "run",
            "deploy",
            "--set",
            "run.duration=30min",
            "--set",
            "numerics.dx=1000",
            "--set",
            "numerics.courant=0.99",
            "--set",
            "control.torque_limit=25",
            "--out",
            str(out),
            "-q",
        ]
    )
    assert proc.returncode == 0, proc.stderr
    assert "torque held at the limit" in proc.stderr
    ds = open_results(out)
    assert ds.attrs["torque_saturated_steps"] > 0
    assert np.max(np.abs(ds["torque"].values)) <= 25.0 + 1e-9


# --- no data lost -----------------------------------------------------------------------

DEPLOY_ARGS = ["run", "deploy", "-q"]


def _wait_for_progress(proc, seconds):
    time.sleep(seconds)
    assert proc.poll() is None, "the run ended before the signal could be sent"


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_saves_partial_results_and_checkpoint_then_resume_is_identical(tmp_path, sig, code):
    out = tmp_path / "deploy.nc"
    proc = subprocess.Popen(
        [TETHERDYN, *DEPLOY_ARGS, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for_progress(proc, 3.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    ckpt = Path(f"{out}.checkpoint")
    assert ckpt.exists() and str(ckpt) in err and "Traceback" not in err
    partial = open_results(out)
    assert partial.attrs["status"] == "interrupted"
    t_stop = float(partial["time"].values[-1])
    assert 0.0 < t_stop < 72000.0
    # resume through the CLI, compare with an uninterrupted run of the same scenario
    proc2 = _cli(["run", "--resume", str(ckpt), "-q"])
    assert proc2.returncode == 0, proc2.stderr
    resumed = open_results(out)
    ref = _reference_deploy()
    assert resumed.attrs["status"] == "completed"
    for name in ref.data_vars:
        np.testing.assert_array_equal(resumed[name].values, ref[name].values, err_msg=name)
    assert not ckpt.exists()  # removed once the run completed


_REF: dict[str, xr.Dataset] = {}


def _reference_deploy() -> xr.Dataset:
    if "deploy" not in _REF:
        from tetherdyn.results import to_dataset

        _REF["deploy"] = to_dataset(simulate(load_scenario("deploy")))
    return _REF["deploy"]


def test_periodic_checkpoint_survives_sigkill_and_resume_is_identical(tmp_path):
    out = tmp_path / "dep.nc"
    args = [
        TETHERDYN,
        "run",
        "deploy",
        "--set",
        "numerics.dx=500",
        "--set",
        "numerics.courant=0.99",
        "--set",
        "numerics.checkpoint_interval=1h",
        "--out",
        str(out),
        "-q",
    ]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    ckpt = Path(f"{out}.checkpoint")
    deadline = time.time() + 60
    while not ckpt.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.3)
    proc.kill()
    proc.wait()
    assert ckpt.exists()
    r = resume(ckpt)
    ref = simulate(load_scenario("deploy", ["numerics.dx=500", "numerics.courant=0.99"]))
    for name in ref.series:
        np.testing.assert_array_equal(r.series[name], ref.series[name], err_msg=name)
    np.testing.assert_array_equal(r.snapshot_v, ref.snapshot_v)


def test_sigkill_while_writing_never_leaves_a_broken_file(tmp_path):
    target = tmp_path / "results.nc"
    big = ["initial.length=100km", "run.duration=6h", "output.snapshot_interval=20"]
    save(simulate(load_scenario("stationkeep", ["run.duration=60"])), target)
    old_size = target.stat().st_size
    script = tmp_path / "writer.py"
    script.write_text(
        "import sys\n"
        "from tetherdyn.config import load_scenario\n"
        "from tetherdyn.simulate import simulate\n"
        "from tetherdyn.results import save\n"
        f"r = simulate(load_scenario('stationkeep', {big!r}))\n"
        "print('ready', flush=True)\n"
        "while True:\n"
        f"    save(r, {str(target)!r})\n"
    )
    rng = np.random.default_rng(7)
    for _ in range(4):
        proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(float(rng.uniform(0.05, 0.6)))
        proc.kill()
        proc.wait()
        ds = open_results(target)  # the old file intact or the new one complete
        assert ds.attrs["status"] == "completed"
        assert target.stat().st_size in (old_size, target.stat().st_size)
        assert len(ds["time"]) in (7, 2161)
    leftovers = [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]
    # a killed writer may leave its temporary file, never a broken target
    assert all(p.startswith(".results.nc.") for p in leftovers)


def test_rerun_is_bit_identical():
    sc = load_scenario("retrieve", ["numerics.dx=1000", "numerics.courant=0.99", "run.duration=2h"])
    a, b = simulate(sc), simulate(sc)
    for name in a.series:
        np.testing.assert_array_equal(a.series[name], b.series[name], err_msg=name)


def test_results_and_checkpoint_files_checked_on_read(tmp_path):
    junk = tmp_path / "junk.nc"
    junk.write_bytes(b"not a netcdf file at all")
    with pytest.raises(ConfigError, match="not a readable"):
        open_results(junk)
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", [1.0, 2.0])}).to_netcdf(other, engine="h5netcdf")
    with pytest.raises(ConfigError, match="not a tetherdyn results file"):
        open_results(other)
    good = tmp_path / "good.nc"
    save(simulate(load_scenario("stationkeep", ["run.duration=60"])), good)
    versioned = xr.load_dataset(good, engine="h5netcdf")
    versioned.attrs["format_version"] = 99
    versioned.to_netcdf(tmp_path / "v99.nc", engine="h5netcdf")
    with pytest.raises(ConfigError, match="format version 99"):
        open_results(tmp_path / "v99.nc")
    truncated = tmp_path / "trunc.nc"
    data = good.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(ConfigError, match="not a readable"):
        open_results(truncated)
    # checkpoints
    run = Run(load_scenario("stationkeep", ["run.duration=120"]))
    run.advance_output()
    ck = run.save_checkpoint(tmp_path / "a.checkpoint")
    cut = tmp_path / "cut.checkpoint"
    cut.write_bytes(ck.read_bytes()[:100])
    for bad, fragment in [(cut, "not a readable checkpoint"), (junk, "not a readable checkpoint")]:
        with pytest.raises(ConfigError, match=fragment):
            Run.from_checkpoint(bad)
        proc = _cli(["run", "--resume", str(bad)])
        assert proc.returncode == 2 and fragment in proc.stderr and "Traceback" not in proc.stderr
    assert math.isfinite(resume(ck).series["libration"][-1])
