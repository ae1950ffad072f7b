"""Compare two tetherdyn results files series by series.

    python benchmarks/compare_results.py OLD.nc NEW.nc [--rtol 1e-12] [--json]

For every variable of OLD (time series and snapshots) the largest relative difference to
the same variable of NEW is reported, relative to the largest magnitude of the OLD series
(``max|new - old| / max|old|``; absolute where the series is identically zero).  Variables
renamed since the old file are matched through ``RENAMED``; a series that was recorded
dimensionless before (units ``1``) and is given in SI now (units ``J``) is compared after
multiplying the old values by the energy unit of the file's own scenario (``rho_T L c^2``),
so a change of units is not mistaken for a change of numbers.  The exit code is 1 when any
series differs by more than ``--rtol`` or is missing, else 0.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import xarray as xr

#: old name -> new name
RENAMED = {"elastic_v_probe": "v_probe"}


def _energy_unit(ds: xr.Dataset) -> float:
    L = float(ds.attrs["param.system.tether_length"])
    rho = float(ds.attrs["param.system.linear_density"])
    ea = float(ds.attrs["param.system.youngs_modulus"]) * float(
        ds.attrs["param.system.cross_section"]
    )
    # mass unit rho L, velocity unit c = sqrt(EA/rho): energy rho L c^2 = EA L
    return rho * L * (ea / rho)


def compare(old: xr.Dataset, new: xr.Dataset) -> dict[str, dict[str, object]]:
    """Per variable: largest relative difference (or a note when it cannot be compared)."""
    out: dict[str, dict[str, object]] = {}
    for name in [*old.coords, *old.data_vars]:
        new_name = RENAMED.get(str(name), str(name))
        if new_name not in new.variables:
            new_name = str(name) if str(name) in new.variables else new_name
        if new_name not in new.variables:
            out[str(name)] = {"status": "missing"}
            continue
        a = np.asarray(old[name].values, dtype=float)
        b = np.asarray(new[new_name].values, dtype=float)
        ua, ub = old[name].attrs.get("units"), new[new_name].attrs.get("units")
        factor = 1.0
        if ua != ub:
            if ua == "1" and ub == "J":
                factor = _energy_unit(old)
            else:
                out[str(name)] = {"status": f"units differ: {ua!r} -> {ub!r}"}
                continue
        a = a * factor
        if a.shape != b.shape:
            out[str(name)] = {"status": f"shape differs: {a.shape} -> {b.shape}"}
            continue
        both_nan = np.isnan(a) & np.isnan(b)
        if np.any(np.isnan(a) != np.isnan(b)):
            out[str(name)] = {"status": "NaN pattern differs"}
            continue
        diff = np.where(both_nan, 0.0, np.abs(b - a))
        scale = float(np.nanmax(np.abs(a))) if a.size and not np.all(both_nan) else 0.0
        worst = float(np.max(diff)) if diff.size else 0.0
        rel = worst / scale if scale > 0 else worst
        entry: dict[str, object] = {"status": "ok", "max_rel_diff": rel}
        if new_name != name:
            entry["renamed_to"] = new_name
        if factor != 1.0:
            entry["rescaled_by"] = factor
        out[str(name)] = entry
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    old = xr.load_dataset(args.old, engine="h5netcdf")
    new = xr.load_dataset(args.new, engine="h5netcdf")
    table = compare(old, new)
    bad = [
        n
        for n, e in table.items()
        if e["status"] != "ok" or float(e["max_rel_diff"]) > args.rtol  # type: ignore[arg-type]
    ]
    if args.json:
        print(json.dumps(table, indent=2))
    else:
        width = max(len(n) for n in table)
        for name, e in table.items():
            if e["status"] == "ok":
                note = f"  (-> {e['renamed_to']})" if "renamed_to" in e else ""
                note += "  (old x energy unit)" if "rescaled_by" in e else ""
                print(f"{name:<{width}}  {float(e['max_rel_diff']):.3e}{note}")  # type: ignore[arg-type]
            else:
                print(f"{name:<{width}}  {e['status']}")
        worst = max(
            (float(e["max_rel_diff"]) for e in table.values() if e["status"] == "ok"),  # type: ignore[arg-type]
            default=0.0,
        )
        print(f"largest relative difference: {worst:.3e}; over rtol {args.rtol:g}: {bad or 'none'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
