"""The paper's cases, run and saved as results files, and the whole reproduction
(:func:`run_paper`).
"""

from __future__ import annotations

import os
import platform
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr

from .. import __version__
from ..analysis import equilibrium_summary
from ..config import PAPER_COURANT, Scenario, load_scenario
from ..modal import (
    transverse_mode_table,
)
from ..parameters import SystemParameters
from ..plotting import fig2_max_difference, plot_fig2, plot_paper_figure
from ..results import open_results, save
from ..simulate import simulate
from .checks import (
    deployment_checks,
    elongation_checks,
    fig2_check,
    retrieval_checks,
    table2_checks,
)
from .constants import (
    FIG2_DURATION,
    FIG2_INTERVAL,
    FIG2_STEPS,
    HOUR,
    QUICK_DX,
    QUICK_TABLE2_DURATION,
    TABLE2_DURATION,
    Log,
)
from .report import PaperReport, RunInfo, report_html, report_markdown, write_table2

# --------------------------------------------------------------------------------------
# running the cases
# --------------------------------------------------------------------------------------


def _run_and_save(
    scenario: Scenario, path: Path, what: str, log: Log | None
) -> tuple[xr.Dataset, RunInfo]:
    result = simulate(scenario)
    if result.status != "completed":
        if log:
            log(f"  warning: {scenario.name} {result.status}: {result.message}")
    save(result, path)
    ds = open_results(path)  # every figure and number below comes from the file
    a = result.attrs
    info = RunInfo(
        name=path.stem,
        what=what,
        dx_m=float(a["dx_m"]),
        dt_s=float(a["dt_s"]),
        courant=float(a["courant"]),
        duration_s=float(result.time[-1]),
        steps=int(a["steps"]),
        wall_time_s=float(a["wall_time_s"]),
        file=path.name,
    )
    if log:
        log(
            f"  {path.name}: {info.duration_s / HOUR:.2f} h simulated, dx = {info.dx_m:g} m, "
            f"dt = {info.dt_s:.4g} s, {info.wall_time_s:.1f} s wall"
        )
    return ds, info


def fig2_scenarios() -> list[tuple[str, Scenario]]:
    """Fig. 2's three stationkeeping runs (label = the paper's dt/dx, scenario)."""
    out = []
    for label, factor in FIG2_STEPS:
        sc = load_scenario(
            "stationkeep",
            {
                "name": f"fig2_courant{label}",
                "initial.length": 10e3,
                "numerics.dx": 250.0,
                "numerics.courant": PAPER_COURANT * factor,
                "run.duration": FIG2_DURATION,
                "output.interval": FIG2_INTERVAL,
                "output.snapshot_interval": FIG2_DURATION,
            },
        )
        out.append((label, sc))
    return out


def paper_scenario(name: str, quick: bool = False) -> Scenario:
    """The built-in ``deploy`` or ``retrieve`` scenario; on the coarse grid if ``quick``."""
    overrides = [f"numerics.dx={QUICK_DX}", f"numerics.courant={PAPER_COURANT}"] if quick else []
    return load_scenario(name, overrides)


def _versions() -> dict[str, str]:
    out = {"tetherdyn": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "numba", "xarray", "h5netcdf", "matplotlib", "pydantic"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:  # pragma: no cover
            out[pkg] = "not installed"
    out["platform"] = platform.platform()
    out["cpus"] = str(os.cpu_count())
    return out


def run_paper(
    out_dir: str | Path = "out/paper", quick: bool = False, log: Log | None = None
) -> PaperReport:
    """Run every case of the paper into ``out_dir`` and write the figures and the report.

    ``log(line)`` receives progress lines.  Returns the :class:`PaperReport`; misses are
    reported, not raised.
    """
    wall0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    runs: list[RunInfo] = []

    if log:
        log("Fig. 2: stationkeeping at 10 km, three time steps")
    fig2 = []
    for label, sc in fig2_scenarios():
        ds, info = _run_and_save(
            sc, out / f"fig2_courant{label}.nc", f"Fig. 2, dt/dx = {label}", log
        )
        fig2.append(ds)
        runs.append(info)
        files.append(out / info.file)
    difference = fig2_max_difference(fig2)
    scale = max(float(np.max(np.abs(ds["u_subsatellite"].values))) for ds in fig2)
    # the same runs read only every 10.22 s (every 28th output; tests/test_fig2.py reads them
    # every 0.365 s, as above)
    coarse = fig2_max_difference([ds.isel(time=slice(None, None, 28)) for ds in fig2])
    by_time = {}
    for hours in (0.25, 0.5, 1.0):
        k = int(np.sum(fig2[0]["time"].values <= hours * HOUR + 1e-6))
        by_time[hours] = fig2_max_difference([ds.isel(time=slice(0, k)) for ds in fig2], scale)
    files.append(plot_fig2(fig2, out / "fig2.png"))

    datasets = {}
    for name, figure, what in (("deploy", 4, "Figs. 4a-4g"), ("retrieve", 5, "Figs. 5a-5g")):
        if log:
            log(f"{what}: {name}")
        ds, info = _run_and_save(paper_scenario(name, quick), out / f"{name}.nc", what, log)
        runs.append(info)
        files.append(out / info.file)
        files.extend(plot_paper_figure(ds, figure, out))
        datasets[name] = ds

    if log:
        log("Table 2: transverse frequencies at 10 km")
    params = SystemParameters()
    t0 = time.perf_counter()
    duration = QUICK_TABLE2_DURATION if quick else TABLE2_DURATION
    table = transverse_mode_table(params, 10e3, 5, 250.0, duration_s=duration)
    spec = table.spectrum
    runs.append(
        RunInfo(
            name="table2",
            what="Table 2 (stationkeeping, reel locked, + eigenvalues)",
            dx_m=250.0,
            dt_s=spec.dt_s,
            courant=spec.courant,
            duration_s=float(spec.times_s[-1]),
            steps=round(float(spec.times_s[-1]) / spec.dt_s),
            wall_time_s=time.perf_counter() - t0,
        )
    )
    files.extend(write_table2(table, out))
    if log:
        log(f"  {runs[-1].wall_time_s:.1f} s wall")

    elongations = {length: equilibrium_summary(params, length) for length in (10e3, 100e3)}

    checks = [
        fig2_check(difference),
        *deployment_checks(datasets["deploy"]),
        *retrieval_checks(datasets["retrieve"], datasets["deploy"]),
        *table2_checks(table),
        *elongation_checks(elongations),
    ]
    report = PaperReport(
        out_dir=out,
        quick=quick,
        checks=checks,
        runs=runs,
        files=files,
        table=table,
        elongations=elongations,
        fig2_difference_pct=difference,
        fig2_difference_by_time=by_time,
        fig2_difference_coarse_pct=coarse,
        setup=_versions(),
    )
    report.wall_time_s = time.perf_counter() - wall0
    (out / "report.md").write_text(report_markdown(report))
    files.append(out / "report.md")
    (out / "report.html").write_text(report_html(report))
    files.append(out / "report.html")
    if log:
        log(f"{report.passed}/{len(checks)} paper numbers within their bands")
    return report
