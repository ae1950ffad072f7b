"""The ``tetherdyn`` console script, run as a real subprocess (what a user sees).

Bad input must give exit code 2 and exactly one line on stderr, never a traceback.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from tetherdyn.analysis import static_elongation_m
from tetherdyn.parameters import SystemParameters

EXE = Path(sys.executable).with_name("tetherdyn")


def tetherdyn(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    assert EXE.exists(), EXE
    env = {**os.environ, "COLUMNS": "120"}
    return subprocess.run(
        [str(EXE), *args], cwd=cwd, capture_output=True, text=True, timeout=120, env=env
    )


def test_equilibrium_json(tmp_path):
    p = tetherdyn("equilibrium", "--length", "100km", "--json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert set(out) >= {
        "length_m",
        "elongation_subsatellite_m",
        "tension_reelout_N",
        "tension_subsatellite_N",
    }
    assert out["length_m"] == 100e3
    # Sec. II: about 125 m at 100 km
    assert 122.0 <= out["elongation_subsatellite_m"] <= 128.0
    assert out["elongation_subsatellite_m"] == pytest.approx(
        static_elongation_m(SystemParameters(), 100e3), rel=1e-12
    )
    # the subsatellite hangs in the gravity gradient: T_L = 3 Omega^2 m_S (d cos a + l + u_L)
    P = SystemParameters()
    dca = P.drum_offset * math.cos(P.drum_angle)
    pull = (
        3 * P.orbit_rate**2 * P.subsatellite_mass * (dca + 100e3 + out["elongation_subsatellite_m"])
    )
    assert out["tension_subsatellite_N"] == pytest.approx(pull, rel=1e-9)
    assert out["tension_reelout_N"] > out["tension_subsatellite_N"] > 0


def test_run_writes_netcdf_with_units_and_long_names(tmp_path):
    out = tmp_path / "tmp.nc"
    p = tetherdyn(
        "run", "stationkeep", "--set", "run.duration=600", "--out", str(out), cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    assert out.exists()
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        names = list(ds.data_vars) + list(ds.coords)
        assert {"u_subsatellite", "modified_hamiltonian", "u", "v", "time"} <= set(names)
        for name in names:
            attrs = ds[name].attrs
            assert isinstance(attrs.get("units"), str) and attrs["units"], name
            assert isinstance(attrs.get("long_name"), str) and attrs["long_name"], name
        assert ds["time"].values[-1] == pytest.approx(600.0, abs=0.0365)
        assert ds["u_subsatellite"].attrs["units"] == "m"
        assert ds["libration"].attrs["units"] == "rad"
        # the stationkeep start: u = 1.05 u_e at the subsatellite (u_e ~ 0.98 m at 10 km)
        u_e = static_elongation_m(SystemParameters(), 10e3)
        assert float(ds["u_subsatellite"].values[0]) == pytest.approx(1.05 * u_e, rel=1e-4)


def _bad_toml(tmp_path: Path) -> str:
    f = tmp_path / "bad.toml"
    f.write_text("[initial]\nlength = = 3\n")
    return str(f)


BAD = {
    "negative length": (["--set", "initial.length=-5"], "initial.length"),
    "longer than the tether": (["--set", "initial.length=200km"], "initial.length"),
    "courant above 1": (["--set", "numerics.courant=1.5"], "numerics.courant"),
    "unknown key": (["--set", "numerics.dxx=100"], "numerics.dxx"),
    "wrong type": (["--set", "run.duration=abc"], "run.duration"),
    "malformed toml": (None, "scenario"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, case):
    extra, key = BAD[case]
    if extra is None:
        args = ["run", _bad_toml(tmp_path)]
    else:
        args = ["run", "stationkeep", *extra]
    out = tmp_path / "never.nc"
    p = tetherdyn(*args, "--out", str(out), cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr + p.stdout
    lines = p.stderr.splitlines()
    assert len(lines) == 1, p.stderr
    assert key in lines[0]
    assert not out.exists()


def test_equilibrium_bad_length_is_one_line(tmp_path):
    p = tetherdyn("equilibrium", "--length", "200km", cwd=tmp_path)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert len(p.stderr.splitlines()) == 1
