"""Sweeps and Monte Carlo campaigns on dask.distributed.

Every campaign here uses coarse meshes and short runs (dx = 2000 m, 30 min simulated), so
a case takes milliseconds and the time goes into the clusters.  Metrics must be the very
same floats as running the case alone with ``simulate()`` in this process.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import tetherdyn
from tetherdyn.config import load_scenario
from tetherdyn.errors import ConfigError
from tetherdyn.plotting_sweep import (
    DEFAULT_METRICS,
    NOT_REACHED,
    figure_lines,
    figure_maps,
    plot_sweep,
)
from tetherdyn.results import open_results
from tetherdyn.simulate import simulate
from tetherdyn.sweep import (
    RECORDS_FILE,
    build_cases,
    case_values,
    connect,
    dataset,
    load_records,
    open_sweep,
    read_sweep,
    run_case,
    sweep,
    table_rows,
)

BIN = Path(sys.executable).parent
EXE = BIN / "tetherdyn"
COARSE = {"numerics.dx": 2000, "numerics.courant": 0.9, "run.duration": 1800}
A2 = [0.001, 0.008]  # a2 = 0.008 with k = 0.5 diverges within 3 min
K = [0.5, 1.0, 1.5]

GRID_TOML = """\
base = "deploy"
[set]
"numerics.dx" = 2000
"numerics.courant" = 0.9
"run.duration" = 1800
[sweep]
mode = "grid"
[sweep.axes]
"control.a2" = [0.001, 0.008]
"control.k" = { start = 0.5, stop = 1.5, num = 3 }
"""


def grid_spec(keep_runs: bool = False, k: list[float] | None = None) -> dict:
    return {
        "base": "deploy",
        "set": dict(COARSE),
        "sweep": {"mode": "grid", "axes": {"control.a2": A2, "control.k": k or K}},
        "output": {"keep_runs": keep_runs},
    }


MC_SPEC = {
    "base": "stationkeep",
    "set": {"numerics.dx": 2000, "run.duration": 1800},
    "sweep": {
        "mode": "monte_carlo",
        "samples": 20,
        "seed": 7,
        "axes": {
            "initial.libration_deg": {"distribution": "normal", "mean": 5.0, "sd": 2.0},
            "initial.u_factor": {"distribution": "uniform", "low": 1.0, "high": 1.1},
            "initial.v_amplitude": [0.0, 10.0],
        },
    },
}

_ALONE: dict[str, dict[str, float]] = {}


def alone(base: str, overrides: dict) -> tuple[str, dict[str, float]]:
    """Status and metrics of the case run on its own, in this process (cached)."""
    key = json.dumps([base, overrides], sort_keys=True)
    if key not in _ALONE:
        r = simulate(load_scenario(base, overrides))
        _ALONE[key] = {"status": r.status, **r.summary()}  # type: ignore[dict-item]
    out = dict(_ALONE[key])
    return str(out.pop("status")), out  # type: ignore[return-value]


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def check_grid(ds: xr.Dataset) -> None:
    """Every cell of the 2 x 3 grid equals the case run alone (exactly)."""
    assert ds["status"].dims == ("control.a2", "control.k")
    assert list(ds["control.a2"].values) == A2 and list(ds["control.k"].values) == K
    for a2 in A2:
        for k in K:
            status, expected = alone("deploy", {**COARSE, "control.a2": a2, "control.k": k})
            cell = ds.sel({"control.a2": a2, "control.k": k})
            assert str(cell["status"].values) == status
            for name, value in expected.items():
                got = float(cell[name].values)
                assert same(got, value), (a2, k, name, got, value)
            assert float(cell["wall_time_s"].values) > 0


@pytest.fixture(scope="module")
def client():
    """One local cluster of 2 workers for the module, as ``tetherdyn sweep --workers 2`` builds it."""
    with connect(workers=2) as c:
        yield c


def cli(*args: str, cwd: Path, timeout: float = 180) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "120"}
    return subprocess.run(
        [str(EXE), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )


# ----------------------------------------------------------------------------- local cluster


def test_grid_on_local_cluster_matches_single_runs(client, tmp_path):
    out = tmp_path / "grid"
    ds = sweep(grid_spec(keep_runs=True), out, client=client, progress=False)
    check_grid(ds)
    # a case that diverges is recorded with its status and message; the others still ran
    bad = ds.sel({"control.a2": 0.008, "control.k": 0.5})
    assert str(bad["status"].values) == "diverged"
    assert str(bad["message"].values).strip()
    failed = int((ds["status"] != "completed").sum())
    assert ds.attrs["failed"] == failed and ds.attrs["completed"] == 6 - failed
    assert 1 <= failed < 6 and ds.attrs["computed"] == 6
    # units on every metric and axis
    assert ds["control.a2"].attrs["units"] == "1"
    assert ds["peak_libration_deg"].attrs["units"] == "deg"
    assert ds["torque_max_Nm"].attrs["units"] == "N m"
    assert ds["settle_time_1pct_s"].attrs["units"] == "s"
    assert ds["peak_abs_v_probe_m"].attrs["units"] == "m"
    # the files: netCDF (same values), CSV (same table), one record per case, the runs
    back = open_sweep(out)
    for name in ds.data_vars:
        np.testing.assert_array_equal(back[name].values, ds[name].values)
    rows = (out / "sweep.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert len(rows) == 7 and header[:3] == ["case", "control.a2", "control.k"]
    first = dict(zip(header, rows[1].split(","), strict=True))
    assert float(first["control.a2"]) == 0.001 and float(first["control.k"]) == 0.5
    _, expected = alone("deploy", {**COARSE, "control.a2": 0.001, "control.k": 0.5})
    assert all(same(float(first[m]), v) for m, v in expected.items())
    assert len((out / RECORDS_FILE).read_text().splitlines()) == 6
    runs = sorted((out / "runs").glob("*.nc"))
    assert len(runs) == 6
    run = open_results(str(ds.sel({"control.a2": 0.001, "control.k": 1.5})["run_file"].values))
    assert run.attrs["param.control.k"] == 1.5 and run.attrs["param.numerics.dx"] == 2000
    # maps: one PNG per default metric, named after it, then the page of all
    pngs = plot_sweep(out)
    names = [m for m in DEFAULT_METRICS if m in ds]
    assert [p.name for p in pngs] == [f"map_{m}.png" for m in names] + ["maps.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


def test_monte_carlo_on_local_cluster_matches_single_runs(client, tmp_path):
    ds = sweep(MC_SPEC, tmp_path / "mc", client=client, progress=False)
    assert ds.sizes == {"case": 20}
    lib = ds["initial.libration_deg"].values
    u = ds["initial.u_factor"].values
    v = ds["initial.v_amplitude"].values
    assert ds["initial.libration_deg"].attrs["units"] == "deg"
    assert np.all((u >= 1.0) & (u < 1.1)) and set(v) == {0.0, 10.0}
    assert 3.0 < lib.mean() < 7.0 and lib.std() > 0.5
    for i in range(20):
        status, expected = alone(
            "stationkeep",
            {
                "numerics.dx": 2000,
                "run.duration": 1800,
                "initial.libration_deg": float(lib[i]),
                "initial.u_factor": float(u[i]),
                "initial.v_amplitude": float(v[i]),
            },
        )
        assert str(ds["status"].values[i]) == status == "completed"
        for name, value in expected.items():
            assert same(float(ds[name].values[i]), value), (i, name)
    # the same seed gives the same campaign; histograms and scatter plots
    again = [vals for _, vals in case_values(read_sweep(MC_SPEC))]
    assert [c["initial.libration_deg"] for c in again] == list(lib)
    paths = plot_sweep(tmp_path / "mc", metrics=["peak_libration_deg", "torque_max_Nm"])
    assert [p.name for p in paths] == [
        "hist_peak_libration_deg.png",
        "hist_torque_max_Nm.png",
        "hists.png",
        "scatter.png",
    ]


def test_interrupted_sweep_resumes_without_recomputing(client, tmp_path):
    out = tmp_path / "resume"
    seen: list[int] = []
    first = sweep(grid_spec(), out, client=client, progress=False, max_cases=4)
    assert first.attrs["computed"] == 4 and first.attrs["pending"] == 2
    lines = (out / RECORDS_FILE).read_text().splitlines()
    assert len(lines) == 4
    run1 = {json.loads(x)["key"]: json.loads(x)["run_id"] for x in lines}
    ds = sweep(
        grid_spec(), out, client=client, progress=False, on_case=lambda c, r: seen.append(c.number)
    )
    assert ds.attrs["computed"] == 2 and ds.attrs["resumed"] == 4 and ds.attrs["pending"] == 0
    assert sorted(seen) == [4, 5]  # only the cases that were not recorded
    records = [json.loads(x) for x in (out / RECORDS_FILE).read_text().splitlines()]
    assert len(records) == 6 and len({r["key"] for r in records}) == 6
    assert {r["key"]: r["run_id"] for r in records[:4]} == run1
    check_grid(ds)
    # a third run computes nothing; widening an axis computes only the new cells
    assert sweep(grid_spec(), out, client=client, progress=False).attrs["computed"] == 0
    wider = sweep(grid_spec(k=[*K, 3.0]), out, client=client, progress=False)
    assert wider.attrs["computed"] == 2 and wider.attrs["resumed"] == 6


def test_zip_mode_has_a_case_dimension(client):
    spec = {
        "base": "deploy",
        "set": dict(COARSE),
        "sweep": {"mode": "zip", "axes": {"control.a2": [0.001, 0.002], "control.k": [2.0, 1.0]}},
    }
    ds = sweep(spec, client=client, progress=False)
    assert ds.sizes == {"case": 2}
    assert list(ds["control.k"].values) == [2.0, 1.0]
    _, expected = alone("deploy", {**COARSE, "control.a2": 0.002, "control.k": 1.0})
    assert same(float(ds["peak_libration_deg"].values[1]), expected["peak_libration_deg"])


def test_a_lost_worker_is_replaced_and_its_case_rerun(client, tmp_path):
    """SIGKILL the worker running a case: Dask reruns the case elsewhere, same floats."""
    spec = {
        "base": "deploy",
        "set": {"numerics.dx": 1000, "numerics.courant": 0.9, "run.duration": 21600},
        "sweep": {"mode": "grid", "axes": {"control.k": [0.5, 0.75, 1.0, 1.25]}},
    }
    pids = client.run(os.getpid)
    killed: list[int] = []

    after: list[int] = []

    def kill_a_busy_worker(case, record):
        if killed:
            after.append(record["pid"])
            return
        for address, keys in client.processing().items():
            if keys:
                killed.append(pids[address])
                os.kill(pids[address], signal.SIGKILL)
                return

    ds = sweep(spec, tmp_path / "lost", client=client, progress=False, on_case=kill_a_busy_worker)
    assert killed, "no case was running when the first one finished"
    assert ds.attrs["completed"] == 4
    assert len(after) == 3 and killed[0] not in after  # its case was finished by another
    for k in [0.5, 0.75, 1.0, 1.25]:
        _, expected = alone("deploy", {**spec["set"], "control.k": k})
        cell = ds.sel({"control.k": k})
        assert all(same(float(cell[m].values), v) for m, v in expected.items())
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it


# ----------------------------------------------------------------------------- external cluster


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def test_sweep_through_a_separate_dask_scheduler_and_worker(tmp_path):
    import psutil
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(BIN / "dask")
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker")]
    scheduler = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=logs[0],
        stderr=subprocess.STDOUT,
    )
    worker = None
    try:
        worker = subprocess.Popen(
            [dask, "worker", address, "--nthreads", "1", "--nworkers", "2", "--host", "127.0.0.1"],
            stdout=logs[1],
            stderr=subprocess.STDOUT,
        )
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        (tmp_path / "grid.toml").write_text(GRID_TOML)
        p = cli("sweep", "grid.toml", "--scheduler", address, "--out", "ext", "-q", cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        assert "6 computed" in p.stdout
        ds = open_sweep(tmp_path / "ext")
        check_grid(ds)
        # the cases ran in the worker's processes, not in the command's own
        pids = {r["pid"] for r in load_records(tmp_path / "ext" / RECORDS_FILE).values()}
        workers = {ch.pid for ch in psutil.Process(worker.pid).children(recursive=True)}
        assert pids and pids <= workers
        bad = cli("sweep", "grid.toml", "--scheduler", address, "--workers", "2", cwd=tmp_path)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)
        for f in logs:
            f.close()


def test_cli_unreachable_scheduler_is_one_line_exit_2(tmp_path):
    (tmp_path / "grid.toml").write_text(GRID_TOML)
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    p = cli("sweep", "grid.toml", "--scheduler", address, "--out", "x", cwd=tmp_path, timeout=60)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "--scheduler" in lines[0] and address in lines[0]
    assert not (tmp_path / "x" / RECORDS_FILE).exists()


# ----------------------------------------------------------------------------- CLI


SLOW_TOML = """\
base = "deploy"
[set]
"numerics.dx" = 1000
"numerics.courant" = 0.9
[sweep]
mode = "grid"
[sweep.axes]
"control.a2" = [0.001, 0.002]
"control.k" = [0.5, 1.0, 1.5, 2.0]
"""


def test_cli_sweep_killed_then_rerun_skips_recorded_cases(tmp_path):
    """SIGTERM a real `tetherdyn sweep` once some cases are recorded, then run it again."""
    (tmp_path / "slow.toml").write_text(SLOW_TOML)
    records = tmp_path / "slow" / RECORDS_FILE
    proc = subprocess.Popen(
        [str(EXE), "sweep", "slow.toml", "--workers", "2", "-q"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if records.exists() and len(records.read_text().splitlines()) >= 2:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, err
    assert "re-run the same command to resume" in err
    done = [json.loads(x) for x in records.read_text().splitlines()]
    assert 2 <= len(done) < 8
    p = cli("sweep", "slow.toml", "--workers", "2", "-q", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert f"({8 - len(done)} computed, {len(done)} already recorded)" in p.stdout
    again = [json.loads(x) for x in records.read_text().splitlines()]
    assert len(again) == 8 and len({r["key"] for r in again}) == 8
    assert again[: len(done)] == done  # the recorded cases were left alone
    ds = open_sweep(tmp_path / "slow")
    assert ds.attrs["pending"] == 0 and ds.attrs["cases"] == 8
    plot = cli("plot", "slow", cwd=tmp_path)  # `plot` takes a sweep folder too
    assert plot.returncode == 0, plot.stderr
    assert (tmp_path / "slow" / "map_settle_time_0.2pct_s.png").exists()
    assert (tmp_path / "slow" / "maps.png").exists()
    one = cli("plot-sweep", "slow", "--metric", "peak_libration_deg", "--out", "f", cwd=tmp_path)
    assert one.returncode == 0, one.stderr
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == ["map_peak_libration_deg.png"]


BAD_FILES = {
    "unknown mode": ('[sweep]\nmode = "gird"\n[sweep.axes]\n"control.k" = [1.0]\n', "sweep.mode"),
    "unknown top key": ('bogus = 1\n[sweep]\n[sweep.axes]\n"control.k" = [1.0]\n', "bogus"),
    "unknown sweep key": (
        '[sweep]\nmodes = "grid"\n[sweep.axes]\n"control.k" = [1.0]\n',
        "sweep.modes",
    ),
    "unknown axis key": ('[sweep]\n[sweep.axes]\n"control.kk" = [1.0]\n', "sweep.axes.control.kk"),
    "unknown set key": (
        '[set]\n"run.durations" = 5\n[sweep]\n[sweep.axes]\n"control.k" = [1.0]\n',
        "set.run.durations",
    ),
    "unknown output key": (
        '[output]\ninterval = 5\n[sweep]\n[sweep.axes]\n"control.k" = [1.0]\n',
        "output.interval",
    ),
    "empty axes": ("[sweep]\n[sweep.axes]\n", "sweep.axes"),
    "no axes": ('[sweep]\nmode = "grid"\n', "sweep.axes"),
    "empty list": ('[sweep]\n[sweep.axes]\n"control.k" = []\n', "sweep.axes.control.k"),
    "distribution in grid": (
        '[sweep]\n[sweep.axes]\n"control.k" = { distribution = "uniform", low = 0.5, high = 2 }\n',
        "sweep.axes.control.k",
    ),
    "unknown distribution": (
        '[sweep]\nmode = "monte_carlo"\nsamples = 3\n[sweep.axes]\n"control.k" = { distribution = "beta" }\n',
        "sweep.axes.control.k.distribution",
    ),
    "no samples": (
        '[sweep]\nmode = "monte_carlo"\n[sweep.axes]\n"control.k" = { distribution = "normal", mean = 1, sd = 0.1 }\n',
        "sweep.samples",
    ),
    "zip lengths": (
        '[sweep]\nmode = "zip"\n[sweep.axes]\n"control.k" = [1.0, 2.0]\n"control.a2" = [0.001]\n',
        "sweep.axes",
    ),
    "bad range": (
        '[sweep]\n[sweep.axes]\n"control.k" = { start = 1, stop = 2, num = 0 }\n',
        "sweep.axes.control.k.num",
    ),
    "refused case": ('[sweep]\n[sweep.axes]\n"control.k" = [1.0, -2.0]\n', "control.k"),
    "bad toml": ("[sweep\n", "sweep"),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_bad_sweep_files_are_refused_with_the_key(name, tmp_path):
    body, key = BAD_FILES[name]
    path = tmp_path / "bad.toml"
    path.write_text(('base = "deploy"\n' if "bad toml" not in name else "") + body)
    with pytest.raises(ConfigError) as info:
        build_cases(read_sweep(path))
    assert info.value.key == key, str(info.value)
    if name == "refused case":
        assert "case 1: control.k=-2" in str(info.value)


@pytest.mark.parametrize("name", ["unknown mode", "unknown axis key", "empty axes", "refused case"])
def test_cli_bad_sweep_file_is_one_line_exit_2(name, tmp_path):
    body, key = BAD_FILES[name]
    (tmp_path / "bad.toml").write_text('base = "deploy"\n' + body)
    p = cli("sweep", "bad.toml", cwd=tmp_path, timeout=60)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"tetherdyn: error: {key}"), p.stderr
    assert not (tmp_path / "bad").exists()  # nothing ran, nothing was written


# ----------------------------------------------------------------------------- units


def test_run_case_never_raises():
    out = run_case({"control": {"k": -1.0}})
    assert out["status"] == "error" and "k" in out["message"] and out["metrics"] == {}


def test_a_line_cut_by_a_killed_writer_is_skipped(tmp_path):
    from tetherdyn.sweep import _Recorder

    path = tmp_path / RECORDS_FILE
    path.write_text('{"key": "a", "status": "completed"}\n{"key": "b", "stat')
    rec = _Recorder(path)
    rec.write({"key": "c", "status": "completed"})
    rec.close()
    assert sorted(load_records(path)) == ["a", "c"]


def test_monte_carlo_samples_are_seeded_per_axis():
    spec = read_sweep(MC_SPEC)
    a = case_values(spec)
    assert a == case_values(read_sweep(MC_SPEC))
    other = json.loads(json.dumps(MC_SPEC))
    other["sweep"]["seed"] = 8
    assert case_values(read_sweep(other)) != a
    # adding an axis leaves the samples of the others as they were
    other = json.loads(json.dumps(MC_SPEC))
    other["sweep"]["axes"]["control.k"] = {"distribution": "uniform", "low": 0.5, "high": 2.0}
    b = case_values(read_sweep(other))
    assert [v["initial.libration_deg"] for _, v in b] == [v["initial.libration_deg"] for _, v in a]


def test_unquoted_dotted_keys_and_ranges(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        'base = "deploy"\n[set]\nrun.duration = "30min"\n[sweep]\n[sweep.axes]\n'
        "control.k = { start = 1, stop = 2, num = 3 }\ncontrol.a2 = [0.001]\n"
    )
    spec = read_sweep(path)
    assert spec.overrides == {"run.duration": "30min"}
    cases = build_cases(spec)
    assert [c.values["control.k"] for c in cases] == [1.0, 1.5, 2.0]
    assert cases[0].scenario.run.duration == 1800.0


def test_package_exports_sweep_without_loading_dask():
    assert tetherdyn.sweep is sweep and "sweep" in tetherdyn.__all__
    code = (
        "import sys, tetherdyn; import tetherdyn.sweep as m; from tetherdyn.sweep import read_sweep;"
        "assert callable(tetherdyn.sweep) and tetherdyn.sweep.__name__ == 'sweep';"
        "print(sorted(n for n in ('distributed', 'dask', 'xarray', 'numpy') if n in sys.modules))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_example_gain_study_file_builds_and_its_paper_cell_deploys():
    """The README's example: 25 validated cases; the paper's gains (a2 = 0.002, k = 1) reach
    100 km within 0.2 % in under 20 h (paper: about 15 h) with a positive torque and no
    slack (Figs. 4a, 4f)."""
    spec = read_sweep(Path(__file__).parents[1] / "examples" / "sweeps" / "deploy_gain_study.toml")
    cases = build_cases(spec)
    assert len(cases) == 25
    (paper,) = [
        c for c in cases if c.values["control.a2"] == 0.002 and c.values["control.k"] == 1.0
    ]
    out = run_case(paper.data)
    assert out["status"] == "completed", out["message"]
    m = out["metrics"]
    assert m["final_length_m"] == pytest.approx(100e3, rel=0.01)
    assert m["settle_time_0.2pct_s"] < 20 * 3600
    assert m["torque_min_Nm"] > 0 and m["slack"] == 0
    # gravity-gradient tension at the reel, 3 Omega^2 l (m_S + rho_T l / 2) r_D = 307 N m
    assert 250 < m["torque_steady_Nm"] < 350


# ----------------------------------------------------------------------------- figures

#: A one-axis sweep: the paper's 20-h deployment at k = 0.5 over five a2 values, coarse.
#: a2 = 0.0005 creeps (never within 0.2 % of 100 km), 0.008 diverges within minutes.
LINE_SPEC = {
    "base": "deploy",
    "set": {"numerics.dx": 2000, "numerics.courant": 0.9, "control.k": 0.5},
    "sweep": {"mode": "grid", "axes": {"control.a2": [0.0005, 0.001, 0.002, 0.004, 0.008]}},
}


@pytest.fixture(scope="module")
def line_sweep() -> xr.Dataset:
    """The one-axis sweep, each case run by the campaign's task function in this process."""
    spec = read_sweep(LINE_SPEC)
    cases = build_cases(spec)
    records = {c.key: {"key": c.key, **run_case(c.data)} for c in cases}
    return dataset(spec, cases, records)


def _edge_marks(ax) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Legend entry -> (x in data, y in axes fraction) of the marker-only lines."""
    to_axes = ax.transAxes.inverted()
    out = {}
    for line in ax.get_lines():
        label = line.get_label()
        if label.startswith("_") or line.get_linestyle() != "None":
            continue
        x = np.asarray(line.get_xdata(), dtype=float)
        display = line.get_transform().transform(np.column_stack([x, line.get_ydata()]))
        out[label] = (x, to_axes.transform(display)[:, 1])
    return out


def test_default_metric_is_the_0_2pct_settle_time(line_sweep, tmp_path):
    """The settle time that `run` and the paper report give (0.2 %) leads the table and the
    figures; the 1 % one is still in the table."""
    cols, _ = table_rows(line_sweep)
    metrics = cols[cols.index("wall_time_s") + 1 :]
    assert metrics[0] == "settle_time_0.2pct_s" and "settle_time_1pct_s" in metrics
    assert "0.2%" in line_sweep["settle_time_0.2pct_s"].attrs["long_name"]
    paths = plot_sweep(line_sweep, tmp_path)
    assert paths[0].name == "line_settle_time_0.2pct_s.png"
    assert not any("1pct" in p.name for p in paths)
    fig = figure_lines(line_sweep, DEFAULT_METRICS[:1], "control.a2")
    assert "0.2%" in fig.axes[0].get_ylabel()


def test_line_plot_marks_never_settled_and_failed_cases(line_sweep, tmp_path):
    """No case vanishes from a line plot: a completed case whose settle time is NaN is a
    mark on the top edge ("not reached within the run"), a diverged one on the bottom."""
    a2 = line_sweep["control.a2"].values
    status = line_sweep["status"].values
    t = line_sweep["settle_time_0.2pct_s"].values
    never = (status == "completed") & np.isnan(t)
    failed = status != "completed"
    settled = (status == "completed") & np.isfinite(t)
    # the physics the test relies on: a creeping, a settling and a diverging case
    assert never.any() and settled.any() and set(status[failed]) == {"diverged"}
    fig = figure_lines(line_sweep, ["settle_time_0.2pct_s", "peak_libration_deg"], "control.a2")
    ax, other = fig.axes[:2]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == [NOT_REACHED, "did not complete (diverged)"]
    marks = _edge_marks(ax)
    x_never, y_never = marks[NOT_REACHED]
    x_failed, y_failed = marks["did not complete (diverged)"]
    np.testing.assert_array_equal(x_never, a2[never])
    np.testing.assert_array_equal(x_failed, a2[failed])
    assert np.all(y_never > 0.9) and np.all(y_failed < 0.1)  # on the edges, inside the panel
    lo, hi = sorted(ax.get_xlim())
    assert lo < a2.min() and a2.max() < hi
    # the line has the settled cases (in h); together with the marks, every case once
    (line,) = [ln for ln in ax.get_lines() if ln.get_linestyle() != "None"]
    y = np.asarray(line.get_ydata(), dtype=float)
    shown = np.asarray(line.get_xdata(), dtype=float)[np.isfinite(y)]
    np.testing.assert_allclose(np.sort(y[np.isfinite(y)]), np.sort(t[settled] / 3600))
    assert sorted([*shown, *x_never, *x_failed]) == sorted(a2)
    # a metric every completed case has: only the diverged case is marked
    assert list(_edge_marks(other)) == ["did not complete (diverged)"]
    # the file is named after what it shows
    (png,) = plot_sweep(line_sweep, tmp_path, metrics=["settle_time_0.2pct_s"])
    assert png.name == "line_settle_time_0.2pct_s.png"


def _label_boxes(axis, renderer) -> list:
    lo, hi = sorted(axis.get_view_interval())
    return [
        t.label1.get_window_extent(renderer)
        for t in axis.get_major_ticks()
        if t.label1.get_visible() and t.label1.get_text() and lo <= t.get_loc() <= hi
    ]


def assert_no_tick_labels_overlap(fig) -> int:
    """No two drawn tick labels of an axis intersect (in the rendered figure); returns how
    many labels were checked."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    n = 0
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for axis in (ax.xaxis, ax.yaxis):
            boxes = _label_boxes(axis, renderer)
            n += len(boxes)
            for i, a in enumerate(boxes):
                for b in boxes[i + 1 :]:
                    assert not a.overlaps(b), (ax.get_ylabel(), a.bounds, b.bounds)
    return n


def _synthetic(axes: dict[str, list[float]]) -> xr.Dataset:
    """A grid campaign with a made-up metric per case (only the layout is under test)."""
    spec = read_sweep({"base": "deploy", "sweep": {"mode": "grid", "axes": axes}})
    cases = build_cases(spec)
    records = {
        c.key: {"status": "completed", "metrics": {"peak_libration_deg": float(c.number)}}
        for c in cases
    }
    return dataset(spec, cases, records)


def test_tick_labels_do_not_overlap(line_sweep):
    # the one-axis sweep with one metric, as `plot-sweep --metric settle_time_0.2pct_s` draws it
    fig = figure_lines(line_sweep, ["settle_time_0.2pct_s"], "control.a2")
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels() if t.get_text()]
    assert labels == ["0.0005", "0.001", "0.002", "0.004", "0.008"]  # at the swept values
    assert assert_no_tick_labels_overlap(fig) >= 5
    # five a2 values whose automatic ticks ("0.0005", "0.0010", ...) ran into each other,
    # four evenly spaced ones (a linear axis), crowded values, and a map of 16 x 25 labels
    for values in ([0.00025, 0.0005, 0.001, 0.002, 0.004], [0.00025, 0.001, 0.00175, 0.0025]):
        fig = figure_lines(_synthetic({"control.a2": values}), ["peak_libration_deg"], "control.a2")
        assert assert_no_tick_labels_overlap(fig) >= len(values)
    crowded = _synthetic({"control.a2": [round(0.001 + 0.0001 * i, 6) for i in range(11)]})
    assert assert_no_tick_labels_overlap(
        figure_lines(crowded, ["peak_libration_deg"], "control.a2")
    )
    big = _synthetic(
        {
            "control.k": [round(0.123456 * (1 + i), 6) for i in range(16)],
            "control.a3": [round(10.00001 + i, 5) for i in range(25)],
        }
    )
    fig = figure_maps(big, ["peak_libration_deg"], "control.k", "control.a3")
    assert assert_no_tick_labels_overlap(fig) >= 10


def test_sweep_help_describes_the_file(tmp_path):
    """`sweep --help` names the parts of a sweep file (TOML table names are not eaten as
    markup, which left "base, , ,")."""
    p = cli("sweep", "--help", cwd=tmp_path, timeout=60)
    assert p.returncode == 0, p.stderr
    text = " ".join(p.stdout.replace("│", " ").split())
    assert ", ," not in text and ",," not in text
    start = text.index("Sweep file (TOML)")
    about = text[start : text.index("[required]", start)]
    for word in ("base", "scenario", "set", "sweep.axes", "mode", "output", "keep_runs"):
        assert word in about, (word, about)
