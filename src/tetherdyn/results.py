"""Results <-> xarray Dataset <-> netCDF (h5netcdf), with units on every variable.

Files are written atomically (a temporary file in the target folder, then a rename)
and checked on read (format name and version).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__
from .atomic import atomic_write
from .config import scenario_to_toml
from .control.laws import law_for
from .errors import ConfigError
from .simulate import SERIES, Result

FORMAT_NAME = "tetherdyn-results"
FORMAT_VERSION = 1


def _flatten(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, (list, tuple)):
            out[key] = np.asarray(v, dtype=float) if v else "[]"
        elif isinstance(v, bool):
            out[key] = int(v)
        elif v is not None:
            out[key] = v
    return out


def to_dataset(result: Result) -> xr.Dataset:
    """Build the Dataset of a :class:`~tetherdyn.simulate.Result`."""
    data_vars = {}
    for name, arr in result.series.items():
        if name == "mission_function" and not law_for(result.scenario.control).has_mission_function:
            continue  # M (Eq. 10) is defined only for a law that has one
        unit, long_name = SERIES[name]
        values = arr.astype(np.int8) if name == "slack" else arr
        data_vars[name] = xr.Variable(("time",), values, {"units": unit, "long_name": long_name})
    snap_dims = ("snapshot_time", "node")
    data_vars["u"] = xr.Variable(
        snap_dims,
        result.snapshot_u,
        {"units": "m", "long_name": "longitudinal elastic displacement u"},
    )
    data_vars["v"] = xr.Variable(
        snap_dims,
        result.snapshot_v,
        {"units": "m", "long_name": "transverse elastic displacement v"},
    )
    coords = {
        "time": ("time", result.time, {"units": "s", "long_name": "time", "standard_name": "time"}),
        "snapshot_time": (
            "snapshot_time",
            result.snapshot_time,
            {"units": "s", "long_name": "time of the snapshot"},
        ),
        "node_distance": (
            "node",
            result.node_distance,
            {"units": "m", "long_name": "unstretched distance of the node from the subsatellite"},
        ),
    }
    attrs: dict[str, object] = {
        "title": f"tetherdyn run: {result.scenario.name}",
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "tetherdyn_version": __version__,
        "status": result.status,
        "message": result.message,
        "scenario_toml": scenario_to_toml(result.scenario),
    }
    attrs.update({f"param.{k}": v for k, v in _flatten(result.scenario.to_dict()).items()})
    attrs.update({k: v for k, v in result.attrs.items() if v is not None})
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def write_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` to ``path`` (netCDF4 via h5netcdf), atomically."""
    encoding = {name: {"zlib": True, "complevel": 4} for name in ds.data_vars}
    return atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding))


def save(result: Result, path: str | Path) -> Path:
    return write_netcdf(to_dataset(result), path)


def open_results(path: str | Path) -> xr.Dataset:
    """Open a tetherdyn results file, refusing anything else with a clear message."""
    path = Path(path)
    if not path.exists():
        raise ConfigError("results", f"no such file: {path}")
    try:
        ds = xr.load_dataset(path, engine="h5netcdf")
    except Exception as exc:  # any reader failure means "not a readable results file"
        raise ConfigError(
            "results", f"{path} is not a readable netCDF results file ({type(exc).__name__})"
        ) from None
    if ds.attrs.get("format") != FORMAT_NAME:
        raise ConfigError("results", f"{path} is not a tetherdyn results file")
    if int(ds.attrs.get("format_version", -1)) != FORMAT_VERSION:
        raise ConfigError(
            "results",
            f"{path} has format version {ds.attrs.get('format_version')}, this tetherdyn reads {FORMAT_VERSION}",
        )
    return ds
