"""The report of a reproduction (:class:`PaperReport`): ``report.md``, ``report.html``
(self-contained) and Table 2 as CSV and Markdown.
"""

from __future__ import annotations

import base64
import csv
import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..modal import (
    PAPER_TABLE2_ANALYSIS,
    PAPER_TABLE2_NUMERICAL,
    ModeTable,
    format_table2_markdown,
)
from .checks import Check
from .constants import (
    FIG2_DURATION,
    FIG2_INTERVAL,
    HOUR,
    QUICK_DX,
    QUICK_TABLE2_DURATION,
    TABLE2_DURATION,
)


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
