"""The report's rows: every number the paper states (:data:`CHECK_IDS`), the band we
accept and ours, computed from the results files (:class:`Check`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..metrics import last_exceedance, summarize
from ..modal import (
    PAPER_TABLE2_ANALYSIS,
    PAPER_TABLE2_NUMERICAL,
    ModeTable,
)
from ..simulate import SERIES
from .constants import EARLY, FINAL_PHASE, HOUR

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
