"""What the command line loads at start-up, and the results writer that keeps it light.

No timings here (``benchmarks/startup.py`` measures them): these tests check which modules a
command imports, in a fresh interpreter, and that :func:`tetherdyn.results.save` (h5netcdf
only) writes the same file as xarray's ``to_netcdf`` of :func:`tetherdyn.results.to_dataset`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
import xarray as xr

from tetherdyn.config import load_scenario
from tetherdyn.results import open_results, save, to_dataset, write_netcdf
from tetherdyn.simulate import simulate

#: Loaded by no command that does not compute (or plot, or run a campaign).
HEAVY = ("numba", "llvmlite", "numpy", "scipy", "xarray", "pandas", "h5py", "h5netcdf")
NEVER_AT_START = ("matplotlib", "dask", "distributed", "tqdm", "PIL")

_REPORT = (
    "import atexit, json, sys\n"
    "atexit.register(lambda: sys.__stderr__.write("
    "'MODULES ' + json.dumps(sorted(sys.modules)) + '\\n'))\n"
)


def _all_modules(code: str) -> set[str]:
    """Modules imported by ``code`` in a fresh interpreter (at its exit)."""
    proc = subprocess.run(
        [sys.executable, "-c", _REPORT + code],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "COLUMNS": "120"},
    )
    assert proc.returncode == 0, proc.stderr
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith("MODULES ")][-1]
    return set(json.loads(line.removeprefix("MODULES ")))


def _modules(code: str) -> set[str]:
    """Top-level packages imported by ``code`` in a fresh interpreter."""
    return {name.split(".")[0] for name in _all_modules(code)}


def _cli(*args: str) -> str:
    return f"import sys\nfrom tetherdyn.cli import main\nsys.argv = ['tetherdyn', *{list(args)!r}]\nmain()\n"


def test_importing_the_cli_loads_no_scientific_stack():
    loaded = _modules("import tetherdyn.cli")
    assert not loaded & set(HEAVY + NEVER_AT_START), sorted(loaded & set(HEAVY + NEVER_AT_START))
    assert {"typer", "pydantic"} <= loaded  # the test sees imports at all


@pytest.mark.parametrize("args", [("--help",), ("run", "--help")])
def test_commands_that_compute_nothing_load_no_scientific_stack(args):
    loaded = _modules(_cli(*args))
    bad = loaded & set(HEAVY + NEVER_AT_START)
    assert not bad, f"tetherdyn {' '.join(args)} imported {sorted(bad)}"


@pytest.mark.parametrize("args", [("scenarios",), ("show", "deploy")])
def test_commands_that_validate_scenarios_compile_nothing(args):
    """Validating a scenario needs the control laws' settings, whose modules also define
    their compiled functions: numba is imported, but nothing is compiled or loaded from its
    cache (no CPU target, hence no scipy.linalg for its BLAS check), and no I/O stack."""
    full = _all_modules(_cli(*args))
    loaded = {name.split(".")[0] for name in full}
    bad = loaded & {"xarray", "pandas", "dask", "distributed", "matplotlib"}
    bad |= {name for name in full if name.startswith(("scipy.linalg", "scipy.sparse"))}
    assert not bad, f"tetherdyn {' '.join(args)} imported {sorted(bad)}"


def test_equilibrium_loads_numpy_only():
    loaded = _modules(_cli("equilibrium", "--length", "10km", "--json"))
    assert "numpy" in loaded  # Eqs. (6)-(7) are evaluated with numpy
    bad = loaded & (set(HEAVY + NEVER_AT_START) - {"numpy"})
    assert not bad, sorted(bad)


def test_a_run_loads_neither_xarray_nor_dask_nor_matplotlib(tmp_path):
    out = tmp_path / "sk.nc"
    modules = _all_modules(
        _cli("run", "stationkeep", "--set", "run.duration=20", "--out", str(out), "-q")
    )
    # the explicit scheme's kernels only, not the implicit scheme's
    assert "tetherdyn.numerics.explicit" in modules
    assert "tetherdyn.numerics.imex" not in modules
    loaded = {name.split(".")[0] for name in modules}
    assert {"numba", "h5netcdf"} <= loaded  # it did compute and write
    bad = loaded & {"xarray", "pandas", "dask", "distributed", "matplotlib", "tqdm"}
    assert not bad, sorted(bad)
    ds = open_results(out)
    assert ds.attrs["status"] == "completed"
    assert 20.0 <= float(ds.time[-1]) < 20.0 + float(ds.attrs["dt_s"])  # ran the 20 s


def test_a_command_freezes_its_objects_at_exit():
    probe = (
        "import atexit, gc, sys\n"
        "atexit.register(lambda: sys.__stderr__.write("  # runs after the CLI's exit handler
        "f'FROZEN {gc.get_freeze_count()}\\n'))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", probe + _cli("show", "deploy")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    frozen = int(proc.stderr.split("FROZEN ")[-1].split()[0])
    assert frozen > 10_000  # the objects of the start-up, skipped by the last collections


def _hdf5_layout(path) -> list[tuple]:
    """Everything of an HDF5 file but object references: groups' and datasets' attributes (in
    order, with types), shapes, types, chunks, filters, fill values and the data bytes."""

    def attrs(obj) -> list[tuple]:
        out = []
        for key in obj.attrs:
            value = obj.attrs[key]
            if key in ("DIMENSION_LIST", "REFERENCE_LIST"):  # object references: compare shapes
                value = np.asarray(value).shape
            elif isinstance(value, np.ndarray):
                value = (value.dtype.str, value.shape, value.tobytes())
            else:
                value = (type(value).__name__, value)
            out.append((key, value))
        return out

    with h5py.File(path, "r") as f:
        layout: list[tuple] = [("/", attrs(f))]
        for name in f:  # creation order
            d = f[name]
            layout.append(
                (
                    name,
                    d.shape,
                    d.dtype.str,
                    d.chunks,
                    d.compression,
                    d.compression_opts,
                    d.shuffle,
                    np.asarray(d.fillvalue).tobytes(),
                    attrs(d),
                    d[()].tobytes(),
                )
            )
    return layout


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        # mission-function law (M recorded), nodes reeled out: NaN in the snapshots
        ("deploy", ["run.duration=600", "numerics.dx=1000", "output.snapshot_interval=200"]),
        ("stationkeep", ["run.duration=20"]),  # locked reel: no M
    ],
)
def test_save_writes_the_file_xarray_writes(tmp_path, name, overrides):
    result = simulate(load_scenario(name, overrides))
    direct = save(result, tmp_path / "direct.nc")
    via_xarray = write_netcdf(to_dataset(result), tmp_path / "xarray.nc")
    a, b = _hdf5_layout(via_xarray), _hdf5_layout(direct)
    assert [x[0] for x in a] == [x[0] for x in b]  # the same variables, created in order
    for x, y in zip(a, b, strict=True):
        assert x == y, x[0]
    ds_a, ds_b = xr.load_dataset(via_xarray), xr.load_dataset(direct)
    assert ds_b.identical(ds_a)
    assert list(ds_b.variables) == list(ds_a.variables)
    for var in ds_a.variables:
        enc_a = {k: v for k, v in ds_a[var].encoding.items() if k != "source"}
        enc_b = {k: v for k, v in ds_b[var].encoding.items() if k != "source"}
        assert repr(enc_b) == repr(enc_a), var  # repr: _FillValue is NaN
    if name == "deploy":
        assert "mission_function" in ds_b and np.isnan(ds_b.u.values).any()
