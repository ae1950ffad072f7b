"""The paper reproduced in one call: ``tetherdyn paper`` (:func:`run_paper`).

Runs every case of the paper, saves each run as a results file, draws the figures
from those files (:mod:`tetherdyn.plotting`; plotting never re-runs physics) and writes
a side-by-side report of every number the paper states:

* Fig. 2: u at the subsatellite, stationkeeping at 10 km, dx = 250 m and the paper's
  three time steps dt = 0.0365, 0.01825, 0.0073 s (dt/dx = 0.998, 0.499, 0.200; exactly
  0.9974, 0.4987, 0.1995 with Table 1; docs/model.md, correction E9), given as
  ``numerics.courant``;
* Figs. 4a-4g and 5a-5g: the built-in ``deploy`` and ``retrieve`` scenarios (20 h);
* Table 2: :func:`tetherdyn.modal.transverse_mode_table`;
* the static elongations at 10 km and 100 km (:func:`tetherdyn.analysis.equilibrium_summary`).

Output (in ``out_dir``): ``fig2.png``, ``fig4a.png`` ... ``fig4g.png``, ``fig4.png``,
``fig5a.png`` ... ``fig5g.png``, ``fig5.png``, ``table2.csv``, ``table2.md``,
``report.md``, ``report.html`` (self-contained, figures embedded), and the results files
``deploy.nc``, ``retrieve.nc``, ``fig2_courant*.nc``.

``quick=True`` runs the deployment and retrieval on a coarse grid (dx = 1000 m at the
paper's Courant number) and Table 2 from a 3-hour record; the report is marked QUICK.

This module also generates the scenario-file reference from the pydantic models
(:func:`scenario_reference_markdown`), for the README and ``docs/scenarios.md``.
"""

from __future__ import annotations

import base64
import csv
import html
import math
import os
import platform
import sys
import time
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from . import __version__
from .analysis import equilibrium_summary
from .config import Scenario, control_models, load_scenario
from .control.base import LawSettings
from .metrics import last_exceedance, summarize
from .modal import (
    PAPER_TABLE2_ANALYSIS,
    PAPER_TABLE2_NUMERICAL,
    ModeTable,
    format_table2_markdown,
    transverse_mode_table,
)
from .parameters import SystemParameters
from .plotting import fig2_max_difference, plot_fig2, plot_paper_figure
from .results import open_results, save
from .simulate import SERIES, simulate

HOUR = 3600.0
#: c dt / dx of the paper's dt = 0.0365 s at dx = 250 m (Table 1; the paper rounds to 0.998).
PAPER_COURANT = 0.9973698745534
#: Fig. 2: the paper's dt/dx (as printed) and the factor of each on the paper's 0.0365 s.
FIG2_STEPS = (("0.998", 1.0), ("0.499", 0.5), ("0.200", 0.2))
#: Fig. 2 output interval: 10 steps of 0.0365 s (a whole number of steps of each dt).
FIG2_INTERVAL = 0.365
#: Fig. 2 duration: 10080 output intervals (about one hour).
FIG2_DURATION = 10080 * FIG2_INTERVAL
#: Grid of ``--quick`` for the deployment and retrieval (m).
QUICK_DX = 1000.0
TABLE2_DURATION = 12 * HOUR
QUICK_TABLE2_DURATION = 3 * HOUR
#: "early" in the paper's statements: the first 2 h; "final phase": the last 5 h of 20 h.
EARLY = 2 * HOUR
FINAL_PHASE = 15 * HOUR

Log = Callable[[str], None]


# --------------------------------------------------------------------------------------
# the report's rows
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Check:
    """One number the paper states, beside ours.

    ``id``: a stable identifier (``D1``, ``T3``, ...); ``where``: the figure, table or
    section; ``paper``: the paper's value or words; ``band``: the accepted range;
    ``ours``: our value, formatted; ``passed``: within the band.
    """

    id: str
    where: str
    quantity: str
    paper: str
    band: str
    ours: str
    passed: bool


@dataclass(frozen=True)
class RunInfo:
    """Set-up and cost of one run (or analysis) behind the report."""

    name: str
    what: str
    dx_m: float
    dt_s: float
    courant: float
    duration_s: float
    steps: int
    wall_time_s: float
    file: str = ""


@dataclass
class PaperReport:
    """What :func:`run_paper` produced."""

    out_dir: Path
    quick: bool
    checks: list[Check]
    runs: list[RunInfo]
    files: list[Path]
    table: ModeTable
    elongations: dict[float, dict[str, float]]
    fig2_difference_pct: float
    fig2_difference_by_time: dict[float, float] = field(default_factory=dict)
    fig2_difference_coarse_pct: float = math.nan
    wall_time_s: float = 0.0
    setup: dict[str, str] = field(default_factory=dict)

    @property
    def passed(self) -> int:
        return sum(c.passed for c in self.checks)

    @property
    def missed(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]


#: Identifiers of the report's rows, in order (every number the paper states).
CHECK_IDS = (
    "F2",
    *(f"D{i}" for i in range(1, 13)),
    *(f"R{i}" for i in range(1, 11)),
    *(f"T{i}" for i in range(1, 6)),
    "S1",
    "S2",
)


def dataset_summary(ds: xr.Dataset) -> dict[str, float]:
    """:func:`tetherdyn.metrics.summarize` of a results file (the same numbers as
    ``Result.summary()`` of the run that wrote it)."""
    series = {name: np.asarray(ds[name].values, dtype=float) for name in SERIES if name in ds}
    target = ds.attrs.get("param.control.target_length")
    return summarize(
        np.asarray(ds["time"].values, dtype=float),
        series,
        None if target is None else float(target),
    )


def _mission_function_decrease(m: np.ndarray) -> tuple[float, float]:
    """(largest rise of M above its running minimum, relative; decades fallen overall)."""
    if not (np.isfinite(m).all() and (m > 0).all()):
        return math.inf, float("nan")
    running_min = np.minimum.accumulate(m)
    return float(np.max(m / running_min - 1.0)), float(np.log10(m[0] / m[-1]))


def _argmax_time(t: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    i = int(np.nanargmax(np.abs(values)))
    return float(np.abs(values[i])), float(t[i])


def _band(x: float, lo: float, hi: float) -> bool:
    return bool(np.isfinite(x) and lo <= x <= hi)


def _settle_text(s: dict[str, float]) -> str:
    others = ", ".join(
        f"{tol} %: {s[f'settle_time_{tol}pct_s'] / HOUR:.2f} h" for tol in ("1", "0.5", "0.1")
    )
    return f"{s['settle_time_0.2pct_s'] / HOUR:.2f} h ({others})"


def _eq16_check(cid: str, where: str, s: dict[str, float]) -> Check:
    err = s.get("eq16_max_relative_error", math.nan)
    return Check(
        cid,
        where,
        "Eq. (16): M(t) − M(0) = −k ∫ l'² dt, largest deviation / final integral",
        "M' = −k l'² (leading order, docs/model.md correction E7)",
        "≤ 1 %",
        f"{100 * err:.4f} %",
        bool(np.isfinite(err) and err <= 0.01),
    )


def _m_check(cid: str, where: str, ds: xr.Dataset) -> Check:
    rise, decades = _mission_function_decrease(np.asarray(ds["mission_function"].values))
    return Check(
        cid,
        where,
        "log M decreasing",
        "log M decreases as time increases",
        "never > 0.1 % above its running minimum; ≥ 4 decades overall",
        f"largest rise {100 * rise:.4f} %, {decades:.1f} decades",
        bool(rise <= 1e-3 and decades >= 4.0),
    )


def deployment_checks(ds: xr.Dataset) -> list[Check]:
    """Rows D1-D12: the deployment (Eq. 20, Figs. 4a-4g, Sec. V)."""
    s = dataset_summary(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    lib = np.degrees(np.asarray(ds["libration"].values, dtype=float))
    du = np.asarray(ds["elastic_u_subsatellite"].values, dtype=float)
    v = np.asarray(ds["v_probe"].values, dtype=float)
    length = np.asarray(ds["length"].values, dtype=float)
    final = t >= FINAL_PHASE
    t02 = s["settle_time_0.2pct_s"] / HOUR
    dl_min = float(np.min(np.diff(length)))
    peak_lib, t_lib = s["peak_libration_deg"], s["peak_libration_time_s"]
    late_lib = float(np.max(np.abs(lib[final]))) if final.any() else math.nan
    u_peak, t_u = _argmax_time(t, du)
    u_late = float(np.max(np.abs(du[final]))) if final.any() else math.nan
    v_peak, t_v = _argmax_time(t, v)
    ratio = s["strain_ratio_probe_max"]
    return [
        Check(
            "D1",
            "Fig. 4a",
            "deployment accomplished (within 0.2 % of 100 km from then on)",
            "≈ 15 h",
            "15 ± 2 h",
            _settle_text(s),
            _band(t02, 13.0, 17.0),
        ),
        Check(
            "D2",
            "Fig. 4a",
            "length rises monotonically",
            "increases monotonously",
            "no decrease > 1 mm between outputs",
            f"smallest 10-s change {1e3 * dl_min:+.1f} mm",
            dl_min > -1e-3,
        ),
        Check(
            "D3",
            "Fig. 4b",
            "peak |Θ| early (t ≤ 2 h), sign",
            "≈ 23 deg",
            "20-26 deg, t ≤ 2 h",
            f"{abs(peak_lib):.2f} deg at {t_lib / HOUR:.2f} h (sign {'+' if peak_lib >= 0 else '−'})",
            _band(abs(peak_lib), 20.0, 26.0) and t_lib <= EARLY,
        ),
        Check(
            "D4",
            "Fig. 4b",
            "Θ converges to zero (max |Θ| for t ≥ 15 h)",
            "converges to zero after ≈ 15 h",
            "≤ 0.05 deg",
            f"{late_lib:.4f} deg",
            _band(late_lib, 0.0, 0.05),
        ),
        Check(
            "D5",
            "Fig. 4c",
            "peak |u − u_e| at the subsatellite, early",
            "≈ 1.4 m",
            "1.0-1.8 m, t ≤ 2 h",
            f"{u_peak:.3f} m at {t_u / HOUR:.2f} h",
            _band(u_peak, 1.0, 1.8) and t_u <= EARLY,
        ),
        Check(
            "D6",
            "Fig. 4c",
            "|u − u_e| converges to zero (max for t ≥ 15 h)",
            "converges to zero",
            "≤ 5 % of the peak",
            f"{u_late:.4f} m ({100 * u_late / u_peak:.1f} %)",
            _band(u_late, 0.0, 0.05 * u_peak),
        ),
        Check(
            "D7",
            "Fig. 4d",
            "peak |v| at 5 km from the subsatellite, early",
            "≈ 60 m",
            "40-80 m, t ≤ 2 h",
            f"{v_peak:.2f} m at {t_v / HOUR:.2f} h",
            _band(v_peak, 40.0, 80.0) and t_v <= EARLY,
        ),
        Check(
            "D8",
            "Fig. 4d",
            "|v| at 5 km in the final phase (t ≥ 15 h)",
            "< 3 m",
            "< 3 m",
            f"{s['late_abs_v_probe_m']:.2f} m",
            bool(s["late_abs_v_probe_m"] < 3.0),
        ),
        Check(
            "D9",
            "Fig. 4e",
            "steady-state torque (mean over t ≥ 15 h)",
            "≈ 300 N m",
            "285-315 N m",
            f"{s['torque_steady_Nm']:.1f} N m",
            _band(s["torque_steady_Nm"], 285.0, 315.0),
        ),
        _m_check("D10", "Fig. 4f", ds),
        Check(
            "D11",
            "Fig. 4g",
            "strain ratio ½(∂v/∂x)²/ε at 5 km, max",
            "never negligible",
            "≥ 0.05 (and < 1: no ∂u/∂x < 0)",
            f"{ratio:.3f}",
            bool(0.05 <= ratio < 1.0),
        ),
        _eq16_check("D12", "Eq. (16), deployment", s),
    ]


def retrieval_checks(ds: xr.Dataset, deployment: xr.Dataset | None = None) -> list[Check]:
    """Rows R1-R10: the retrieval (Eq. 21, Figs. 5a-5g, Sec. V)."""
    s = dataset_summary(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    lib = np.degrees(np.asarray(ds["libration"].values, dtype=float))
    du = np.asarray(ds["elastic_u_subsatellite"].values, dtype=float)
    t02 = s["settle_time_0.2pct_s"] / HOUR
    late_lib = (
        float(np.max(np.abs(lib[t >= 10.5 * HOUR]))) if (t >= 10.5 * HOUR).any() else math.nan
    )
    mean_ret = s["reeling_mean_libration_deg"]
    mean_dep = dataset_summary(deployment)["reeling_mean_libration_deg"] if deployment else math.nan
    opposite = bool(np.isfinite(mean_dep) and mean_ret * mean_dep < 0)
    u_peak, t_u = _argmax_time(t, du)
    below = last_exceedance(t, du, 1.0) / HOUR
    v_peak = s["peak_abs_v_probe_m"]
    return [
        Check(
            "R1",
            "Fig. 5a",
            "retrieval accomplished (within 0.2 % of 10 km from then on)",
            "≈ 9 h",
            "9 ± 1.5 h",
            _settle_text(s),
            _band(t02, 7.5, 10.5),
        ),
        Check(
            "R2",
            "Fig. 5b",
            "Θ from 15 deg converges to zero (max |Θ| for t ≥ 10.5 h)",
            "converges to zero after ≈ 9 h",
            "Θ(0) = 15 deg; < 0.1 deg",
            f"Θ(0) = {lib[0]:.2f} deg; {late_lib:.4f} deg",
            bool(abs(lib[0] - 15.0) < 1e-6 and late_lib < 0.1),
        ),
        Check(
            "R3",
            "Fig. 5b",
            "Coriolis deflection opposite to the deployment's (mean Θ while |l'| > 0.1 m/s)",
            "reverse direction of the deployment phase",
            "opposite sign",
            f"{mean_ret:+.2f} deg (deployment {mean_dep:+.2f} deg)",
            opposite,
        ),
        Check(
            "R4",
            "Fig. 5c",
            "peak |u − u_e| at the subsatellite",
            "≈ 25 m",
            "15-35 m",
            f"{u_peak:.2f} m at {t_u / HOUR:.2f} h",
            _band(u_peak, 15.0, 35.0),
        ),
        Check(
            "R5",
            "Fig. 5c",
            "|u − u_e| below 1 m for good from",
            "≈ 17 h",
            "15-19 h",
            f"{below:.2f} h",
            _band(below, 15.0, 19.0),
        ),
        Check(
            "R6",
            "Fig. 5d",
            "extreme |v| at 5 km from the subsatellite",
            "≈ 200 m",
            "130-270 m",
            f"{v_peak:.1f} m",
            _band(v_peak, 130.0, 270.0),
        ),
        Check(
            "R7",
            "Fig. 5e",
            "torque never negative (minimum)",
            "never becomes negative",
            "> 0 N m",
            f"{s['torque_min_Nm']:.1f} N m",
            bool(s["torque_min_Nm"] > 0.0),
        ),
        _m_check("R8", "Fig. 5f", ds),
        Check(
            "R9",
            "Fig. 5g",
            "strain ratio ½(∂v/∂x)²/ε at 5 km exceeds 1 (max)",
            "> 1 (∂u/∂x < 0, tether not slack)",
            "> 1",
            f"{s['strain_ratio_probe_max']:.3f}",
            bool(s["strain_ratio_probe_max"] > 1.0),
        ),
        _eq16_check("R10", "Eq. (16), retrieval", s),
    ]


def table2_checks(table: ModeTable) -> list[Check]:
    """Rows T1-T5: Table 2, the simulated transverse frequencies against the eigenvalues."""
    out = []
    for r in table.rows:
        n = int(r["mode"])
        sim, mesh, cont = r["simulated"], r["eigenvalue_mesh"], r["eigenvalue_continuum"]
        e_mesh, e_cont = 100 * (sim / mesh - 1), 100 * (sim / cont - 1)
        out.append(
            Check(
                f"T{n}",
                "Table 2",
                f"transverse frequency / Ω, mode {n} (10 km)",
                f"{PAPER_TABLE2_NUMERICAL[n - 1]:.3f} (analysis {PAPER_TABLE2_ANALYSIS[n - 1]:.3f})",
                "within 0.5 % of eigen (mesh), 1 % of eigen (continuum)",
                f"{sim:.3f} (mesh {mesh:.3f}: {e_mesh:+.3f} %; continuum {cont:.3f}: {e_cont:+.3f} %)",
                bool(abs(e_mesh) <= 0.5 and abs(e_cont) <= 1.0),
            )
        )
    return out


def elongation_checks(elongations: dict[float, dict[str, float]]) -> list[Check]:
    """Rows S1-S2: the static elongation at the subsatellite, Eq. (6)."""
    rows = [("S1", 10e3, "≈ 1 m", 0.9, 1.1), ("S2", 100e3, "≈ 125 m", 122.0, 128.0)]
    out = []
    for cid, length, paper, lo, hi in rows:
        e = elongations[length]["elongation_subsatellite_m"]
        out.append(
            Check(
                cid,
                "Sec. II, Eq. (6)",
                f"static elongation at the subsatellite, l = {length / 1e3:g} km",
                paper,
                f"{lo:g}-{hi:g} m",
                f"{e:.4f} m",
                _band(e, lo, hi),
            )
        )
    return out


def fig2_check(difference_pct: float) -> Check:
    """Row F2: Fig. 2's largest difference between the three time steps."""
    return Check(
        "F2",
        "Fig. 2, Sec. IV",
        "u at the subsatellite, dt/dx = 0.998, 0.499, 0.200: largest difference / max |u|",
        "at most 0.02 %",
        "≤ 0.02 %",
        f"{difference_pct:.4f} %",
        bool(difference_pct <= 0.02),
    )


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


# --------------------------------------------------------------------------------------
# writing: Table 2, report.md, report.html
# --------------------------------------------------------------------------------------

TABLE2_COLUMNS = (
    "mode",
    "paper_numerical",
    "paper_analysis",
    "paper_error_pct",
    "simulated",
    "uniform_string",
    "eigenvalue_mesh",
    "eigenvalue_continuum",
    "sim_vs_mesh_pct",
    "sim_vs_continuum_pct",
    "mesh_dispersion_pct",
    "free_end_pct",
)


def table2_rows(table: ModeTable) -> list[dict[str, float]]:
    """Table 2 as rows of :data:`TABLE2_COLUMNS` (frequencies / Omega, differences in %)."""
    rows = []
    for r in table.rows:
        n = int(r["mode"])
        pn, pa = PAPER_TABLE2_NUMERICAL[n - 1], PAPER_TABLE2_ANALYSIS[n - 1]
        sim, mesh, cont, string = (
            r["simulated"],
            r["eigenvalue_mesh"],
            r["eigenvalue_continuum"],
            r["uniform_string"],
        )
        rows.append(
            {
                "mode": n,
                "paper_numerical": pn,
                "paper_analysis": pa,
                "paper_error_pct": 100 * abs(pn / pa - 1),
                "simulated": sim,
                "uniform_string": string,
                "eigenvalue_mesh": mesh,
                "eigenvalue_continuum": cont,
                "sim_vs_mesh_pct": 100 * (sim / mesh - 1),
                "sim_vs_continuum_pct": 100 * (sim / cont - 1),
                "mesh_dispersion_pct": 100 * (mesh / cont - 1),
                "free_end_pct": 100 * (cont / string - 1),
            }
        )
    return rows


def write_table2(table: ModeTable, out_dir: Path) -> list[Path]:
    """``table2.csv`` and ``table2.md`` (:func:`tetherdyn.modal.format_table2_markdown`)."""
    csv_path = out_dir / "table2.csv"
    with csv_path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=TABLE2_COLUMNS)
        writer.writeheader()
        for row in table2_rows(table):
            writer.writerow({k: (v if k == "mode" else f"{v:.6f}") for k, v in row.items()})
    md_path = out_dir / "table2.md"
    md_path.write_text(
        "# Table 2: transverse dimensionless frequencies (10 km, stationkeeping)\n\n"
        + format_table2_markdown(table)
    )
    return [csv_path, md_path]


SETTLE_NOTE = (
    "Settle times: the length stays within the tolerance of the target from then on "
    "(docs/model.md, pitfall P1: the paper's 'accomplished after approximately N h' "
    "depends on the tolerance; 1 %, 0.5 % and 0.1 % are given beside 0.2 %). 'Early' is the first 2 h, "
    "the 'final phase' the last 5 h (t >= 15 h)."
)


def _mark(c: Check) -> str:
    return "pass" if c.passed else "MISS"


_GROUPS = (
    ("Fig. 2: time-step independence (Sec. IV)", "F"),
    ("Deployment: Eq. (20), Figs. 4a-4g", "D"),
    ("Retrieval: Eq. (21), Figs. 5a-5g", "R"),
    ("Table 2: transverse frequencies at 10 km (Sec. IV)", "T"),
    ("Static elongation, Eq. (6) (Sec. II)", "S"),
)


def _quick_note(report: PaperReport) -> str:
    return (
        f"**QUICK run**: deployment and retrieval on dx = {QUICK_DX:g} m (the paper: 250 m), "
        f"Table 2 from a {QUICK_TABLE2_DURATION / HOUR:g}-h record (full: "
        f"{TABLE2_DURATION / HOUR:g} h). Numbers are indicative; run `tetherdyn paper` "
        "without `--quick` for the reproduction."
    )


def report_markdown(report: PaperReport) -> str:
    """``report.md``: every paper number beside ours, the set-up, links to the figures."""
    lines = ["# tetherdyn: the paper reproduced" + (" (QUICK)" if report.quick else ""), ""]
    if report.quick:
        lines += [_quick_note(report), ""]
    lines += [
        "*Deployment/Retrieval Control of a Tethered Subsatellite Under Effect of Tether "
        "Elasticity*: every number the paper states, the band we accept, our value.",
        "",
        f"**{report.passed} of {len(report.checks)} within their bands.**"
        + (
            " Missed: " + ", ".join(f"{c.id} ({c.quantity})" for c in report.missed) + "."
            if report.missed
            else ""
        ),
        "",
        "| ID | Where | Quantity | Paper | Band | Ours | Result |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in report.checks:
        mark = "pass" if c.passed else "**MISS**"
        cells = [c.id, c.where, c.quantity, c.paper, c.band, c.ours]
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + f" | {mark} |")
    lines += [
        "",
        SETTLE_NOTE,
        "",
        _fig2_note(report),
        "",
        "## Table 2",
        "",
        format_table2_markdown(report.table),
        "## Static elongation and tension, Eqs. (6)-(7)",
        "",
        "| l (km) | u_e at subsatellite (m) | T reel-out (N) | T subsatellite (N) |",
        "|---:|---:|---:|---:|",
    ]
    for length, e in report.elongations.items():
        lines.append(
            f"| {length / 1e3:g} | {e['elongation_subsatellite_m']:.4f} | "
            f"{e['tension_reelout_N']:.3f} | {e['tension_subsatellite_N']:.3f} |"
        )
    lines += ["", "## Figures", ""]
    for name, caption in _FIGURES:
        lines += [f"![{caption}]({name})", ""]
    lines += [
        "Single panels: "
        + ", ".join(f"[{f}{k}]({f}{k}.png)" for f in ("fig4", "fig5") for k in "abcdefg"),
        "",
        "## Set-up",
        "",
        *_setup_lines(report),
    ]
    return "\n".join(lines) + "\n"


def _fig2_note(report: PaperReport) -> str:
    growth = ", ".join(
        f"{v:.4f} % over the first {h:g} h" for h, v in report.fig2_difference_by_time.items()
    )
    return (
        "Fig. 2 (F2): the paper gives neither the initial condition nor the duration. Ours: "
        "the `stationkeep` scenario's perturbed start (libration 5 deg, v = 10 m sin(pi x/l), "
        f"u = 1.05 u_e), {FIG2_DURATION / HOUR:.2f} h, u sampled every {FIG2_INTERVAL:g} s. "
        f"The difference (relative to max |u| over the whole run) grows with time (phase "
        f"drift): {growth}. Read every 10.22 s only (every 28th sample of the same "
        f"runs), the largest difference is {report.fig2_difference_coarse_pct:.4f} %: the "
        "coarser sampling misses the peaks of the ~30-s oscillation."
    )


_FIGURES = (
    ("fig2.png", "Fig. 2: u at the subsatellite, three time steps"),
    ("fig4.png", "Fig. 4: deployment"),
    ("fig5.png", "Fig. 5: retrieval"),
)


def _setup_lines(report: PaperReport) -> list[str]:
    versions = ", ".join(
        f"{k} {v}" for k, v in report.setup.items() if k not in ("platform", "cpus")
    )
    lines = [
        f"- Versions: {versions}",
        f"- Machine: {report.setup.get('platform', '?')}, {report.setup.get('cpus', '?')} CPUs",
        f"- Mode: {'QUICK' if report.quick else 'full (the paper grid)'}; total wall time "
        f"{report.wall_time_s:.1f} s",
        "- System: Table 1 of the paper, orbit radius 6620 km (`tetherdyn show deploy`).",
        "",
        "| Run | For | dx (m) | dt (s) | dt/dx (Courant) | simulated (h) | steps | wall time (s) | file |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in report.runs:
        lines.append(
            f"| {r.name} | {r.what} | {r.dx_m:g} | {r.dt_s:.5g} | {r.courant:.4f} | "
            f"{r.duration_s / HOUR:.2f} | {r.steps} | {r.wall_time_s:.2f} | {r.file} |"
        )
    return lines


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.5em; vertical-align: top; }
th { background: #f0f0f0; }
td.num { text-align: right; }
.pass { color: #186a3b; font-weight: bold; }
.miss { color: #b03a2e; font-weight: bold; }
.quick { background: #fff3cd; border: 1px solid #e0c36a; padding: 0.6em 1em; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; }
"""


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}"><figcaption>{html.escape(alt)}</figcaption></figure>'


def _html_table(
    header: Sequence[str], rows: Sequence[Sequence[str]], num: Sequence[int] = ()
) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = []
    for row in rows:
        cells = []
        for i, cell in enumerate(row):
            cls = ' class="num"' if i in num else ""
            cells.append(f"<td{cls}>{cell}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def report_html(report: PaperReport) -> str:
    """``report.html``: the same content as ``report.md`` in one self-contained file
    (the figures embedded as base64 PNG)."""
    e = html.escape
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>tetherdyn: the paper reproduced{' (QUICK)' if report.quick else ''}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>tetherdyn: the paper reproduced{' (QUICK)' if report.quick else ''}</h1>",
    ]
    if report.quick:
        parts.append(f"<p class='quick'>{e(_quick_note(report)).replace('**', '')}</p>")
    missed = ", ".join(f"{c.id} ({c.quantity})" for c in report.missed)
    parts.append(
        f"<p><b>{report.passed} of {len(report.checks)} paper numbers within their bands.</b>"
        + (f" Missed: {e(missed)}." if missed else "")
        + "</p>"
    )
    for title, prefix in _GROUPS:
        rows = [
            [
                e(c.id),
                e(c.where),
                e(c.quantity),
                e(c.paper),
                e(c.band),
                e(c.ours),
                f"<span class='{'pass' if c.passed else 'miss'}'>{_mark(c)}</span>",
            ]
            for c in report.checks
            if c.id.startswith(prefix)
        ]
        parts.append(f"<h2>{e(title)}</h2>")
        parts.append(
            _html_table(["ID", "Where", "Quantity", "Paper", "Band", "Ours", "Result"], rows)
        )
        if prefix == "F":
            parts.append(f"<p>{e(_fig2_note(report))}</p>")
        if prefix == "R":
            parts.append(f"<p>{e(SETTLE_NOTE)}</p>")
    parts.append("<h2>Table 2 in full (frequencies / Ω)</h2>")
    t2 = [
        [f"{v:.3f}" if k != "mode" else str(v) for k, v in row.items()]
        for row in table2_rows(report.table)
    ]
    parts.append(_html_table(list(TABLE2_COLUMNS), t2, num=range(len(TABLE2_COLUMNS))))
    parts.append(
        f"<p>Libration (lowest transverse mode): {report.table.libration_mesh:.5f} (mesh), "
        f"{report.table.libration_continuum:.5f} (continuum); √3 = {math.sqrt(3):.5f}.</p>"
    )
    parts.append("<h2>Static elongation and tension, Eqs. (6)-(7)</h2>")
    parts.append(
        _html_table(
            ["l (km)", "u_e at subsatellite (m)", "T reel-out (N)", "T subsatellite (N)"],
            [
                [
                    f"{length / 1e3:g}",
                    f"{v['elongation_subsatellite_m']:.4f}",
                    f"{v['tension_reelout_N']:.3f}",
                    f"{v['tension_subsatellite_N']:.3f}",
                ]
                for length, v in report.elongations.items()
            ],
            num=(0, 1, 2, 3),
        )
    )
    parts.append("<h2>Figures</h2>")
    for name, caption in _FIGURES:
        parts.append(_img(report.out_dir / name, caption))
    parts.append("<h2>Set-up</h2><ul>")
    versions = ", ".join(
        f"{k} {v}" for k, v in report.setup.items() if k not in ("platform", "cpus")
    )
    parts.append(f"<li>Versions: {e(versions)}</li>")
    parts.append(
        f"<li>Machine: {e(report.setup.get('platform', '?'))}, {e(report.setup.get('cpus', '?'))} CPUs</li>"
    )
    parts.append(
        f"<li>Mode: {'QUICK' if report.quick else 'full (the paper grid)'}; total wall time "
        f"{report.wall_time_s:.1f} s</li></ul>"
    )
    run_rows = [
        [
            e(r.name),
            e(r.what),
            f"{r.dx_m:g}",
            f"{r.dt_s:.5g}",
            f"{r.courant:.4f}",
            f"{r.duration_s / HOUR:.2f}",
            str(r.steps),
            f"{r.wall_time_s:.2f}",
            e(r.file),
        ]
        for r in report.runs
    ]
    parts.append(
        _html_table(
            [
                "Run",
                "For",
                "dx (m)",
                "dt (s)",
                "dt/dx",
                "simulated (h)",
                "steps",
                "wall time (s)",
                "file",
            ],
            run_rows,
            num=(2, 3, 4, 5, 6, 7),
        )
    )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


# --------------------------------------------------------------------------------------
# the scenario-file reference, generated from the pydantic models
# --------------------------------------------------------------------------------------

REFERENCE_BEGIN = "<!-- scenario-reference: begin (generated by `python -m tetherdyn.paper --update-reference`; do not edit) -->"
REFERENCE_END = "<!-- scenario-reference: end -->"


def _section_models() -> list[tuple[str, type[BaseModel]]]:
    out = []
    for name, info in Scenario.model_fields.items():
        model = info.annotation
        if isinstance(model, type) and issubclass(model, BaseModel):
            out.append((name, model))
    return out


def _format_default(info: FieldInfo) -> str:
    if info.default_factory is not None:
        value: Any = info.default_factory()  # type: ignore[call-arg]
    else:
        value = info.default
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "`true`" if value else "`false`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, tuple | list):
        return "`[" + ", ".join(repr(v) for v in value) + "]`"
    if isinstance(value, float):
        return f"`{value:.10g}`"
    return f"`{value}`"


def _allowed(info: FieldInfo) -> str:
    choices = _literal_choices(info.annotation)
    if choices:
        return ", ".join(f'`"{c}"`' for c in choices)
    bounds = []
    for m in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            value = getattr(m, attr, None)
            if value is not None and type(m).__name__.lower() == attr:
                bounds.append(f"{sym} {value:.6g}")
    return ", ".join(bounds)


def _literal_choices(annotation: Any) -> tuple[Any, ...]:
    if typing.get_origin(annotation) is typing.Literal:
        return typing.get_args(annotation)
    return ()


def _unit(info: FieldInfo) -> str:
    extra = info.json_schema_extra
    unit = extra.get("unit", "") if isinstance(extra, dict) else ""
    return "" if unit in ("", "1") else str(unit)


def _first_sentence(text: str) -> str:
    """Up to the first full stop outside parentheses (``"Initial state (Eqs. 20-21)"``)."""
    depth = 0
    for i, ch in enumerate(text):
        depth += (ch == "(") - (ch == ")")
        if ch == "." and depth == 0 and (i + 1 == len(text) or text[i + 1] == " "):
            return text[:i]
    return text


_SECTION_TITLES = {"run": "Length of the run", "output": "What is recorded, and how often"}


def scenario_reference_markdown() -> str:
    """Every scenario key with its default, unit, allowed values and meaning (Markdown),
    generated from the pydantic models of :class:`tetherdyn.config.Scenario`."""
    lines = [
        "Every key of a scenario file (TOML), by section. SI units; lengths accept `m`/`km` "
        'suffixes and times `s`/`min`/`h` in strings (`length = "10km"`). Unset keys take the '
        "default shown. The top-level key `name` (text) names the run; it defaults to the "
        "file's stem.",
        "",
    ]
    for name, model in _section_models():
        doc = " ".join((model.__doc__ or "").split())
        title = _first_sentence(doc) if doc else _SECTION_TITLES.get(name, name)
        lines += [
            f"### `[{name}]`: {title}",
            "",
            "| Key | Default | Unit | Allowed | Meaning |",
            "|---|---|---|---|---|",
        ]
        for key, info in model.model_fields.items():
            allowed = _allowed(info)
            if name == "control" and key == "law":
                allowed = ", ".join(f'`"{law}"`' for law in control_models())
            lines.append(_reference_row(name, key, info, allowed))
        lines.append("")
        if name == "control":
            lines += _law_tables()
    return "\n".join(lines)


def _reference_row(section: str, key: str, info: FieldInfo, allowed: str) -> str:
    desc = (info.description or "").replace("|", "\\|")
    default = "required" if info.is_required() else _format_default(info)
    return f"| `{section}.{key}` | {default} | {_unit(info)} | {allowed} | {desc} |"


def _law_tables() -> list[str]:
    """The keys of each control law (only the chosen law's keys are accepted)."""
    lines = []
    for law, model in control_models().items():
        doc = " ".join((model.__doc__ or "").split())
        own = [k for k in model.model_fields if k not in LawSettings.model_fields]
        lines += [f'#### `control.law = "{law}"`: {_first_sentence(doc)}', ""]
        if not own:
            lines += ["No settings of its own.", ""]
            continue
        lines += ["| Key | Default | Unit | Allowed | Meaning |", "|---|---|---|---|---|"]
        for key in own:
            info = model.model_fields[key]
            lines.append(_reference_row("control", key, info, _allowed(info)))
        lines.append("")
    return lines


def reference_block() -> str:
    """:func:`scenario_reference_markdown` between the markers kept in the README and docs."""
    return f"{REFERENCE_BEGIN}\n\n{scenario_reference_markdown()}\n{REFERENCE_END}"


def update_reference(path: str | Path) -> bool:
    """Replace the marked scenario-reference block in ``path``; True if the file changed."""
    path = Path(path)
    text = path.read_text()
    start = text.find(REFERENCE_BEGIN)
    end = text.find(REFERENCE_END)
    if start < 0 or end < start:
        raise ValueError(f"{path}: no scenario-reference markers")
    new = text[:start] + reference_block() + text[end + len(REFERENCE_END) :]
    if new != text:
        path.write_text(new)
        return True
    return False


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tetherdyn.paper --update-reference FILE...`` (or print the reference)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "--update-reference":
        for name in args[1:]:
            changed = update_reference(name)
            print(f"{name}: {'updated' if changed else 'up to date'}")
        return 0
    print(scenario_reference_markdown())
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
