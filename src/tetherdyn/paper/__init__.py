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

The package also generates the scenario-file reference from the pydantic models
(:func:`scenario_reference_markdown`), for the README and ``docs/scenarios.md``.

Parts: :mod:`~tetherdyn.paper.constants` (the paper's step, the Fig. 2 set-up),
:mod:`~tetherdyn.paper.checks` (every number the paper states, with its band),
:mod:`~tetherdyn.paper.cases` (the runs, :func:`run_paper`), :mod:`~tetherdyn.paper.report`
(report.md, report.html, Table 2) and :mod:`~tetherdyn.paper.reference` (the generated
scenario reference).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..config import PAPER_COURANT, PAPER_DT, PAPER_DX
from .cases import fig2_scenarios, paper_scenario, run_paper
from .checks import (
    CHECK_IDS,
    Check,
    dataset_summary,
    deployment_checks,
    elongation_checks,
    fig2_check,
    retrieval_checks,
    table2_checks,
)
from .constants import (
    EARLY,
    FIG2_DURATION,
    FIG2_INTERVAL,
    FIG2_STEPS,
    FINAL_PHASE,
    HOUR,
    QUICK_DX,
    QUICK_TABLE2_DURATION,
    TABLE2_DURATION,
    Log,
)
from .reference import (
    REFERENCE_BEGIN,
    REFERENCE_END,
    reference_block,
    scenario_reference_markdown,
    update_reference,
)
from .report import (
    SETTLE_NOTE,
    TABLE2_COLUMNS,
    PaperReport,
    RunInfo,
    report_html,
    report_markdown,
    table2_rows,
    write_table2,
)

__all__ = [
    "CHECK_IDS",
    "EARLY",
    "FIG2_DURATION",
    "FIG2_INTERVAL",
    "FIG2_STEPS",
    "FINAL_PHASE",
    "HOUR",
    "PAPER_COURANT",
    "PAPER_DT",
    "PAPER_DX",
    "QUICK_DX",
    "QUICK_TABLE2_DURATION",
    "REFERENCE_BEGIN",
    "REFERENCE_END",
    "SETTLE_NOTE",
    "TABLE2_COLUMNS",
    "TABLE2_DURATION",
    "Check",
    "Log",
    "PaperReport",
    "RunInfo",
    "dataset_summary",
    "deployment_checks",
    "elongation_checks",
    "fig2_check",
    "fig2_scenarios",
    "main",
    "paper_scenario",
    "reference_block",
    "report_html",
    "report_markdown",
    "retrieval_checks",
    "run_paper",
    "scenario_reference_markdown",
    "table2_checks",
    "table2_rows",
    "update_reference",
    "write_table2",
]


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
