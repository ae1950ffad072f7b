"""``tetherdyn paper --quick``: every file, valid figures, a report row for every paper number.

The command runs once per module (a real subprocess, as a user runs it) into a temporary
folder; the tests then read what it wrote.  Also: the scenario-file reference in the
README and ``docs/scenarios.md`` is the current output of the generator.
"""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from tetherdyn import paper
from tetherdyn.results import open_results

EXE = Path(sys.executable).with_name("tetherdyn")
ROOT = Path(__file__).resolve().parents[1]

PANELS = [f"fig{n}{k}.png" for n in (4, 5) for k in "abcdefg"]
FIGURES = ["fig2.png", *PANELS, "fig4.png", "fig5.png"]
OTHER = ["table2.csv", "table2.md", "report.md", "report.html", "deploy.nc", "retrieve.nc"]
FIG2_RESULTS = ["fig2_courant0.998.nc", "fig2_courant0.499.nc", "fig2_courant0.200.nc"]

#: Every number the paper states, by the report's row identifier.
EXPECTED_ROWS = {
    "F2": "0.02 %",  # Fig. 2
    "D1": "15 ± 2 h",  # deployment settled
    "D2": "monoton",
    "D3": "20-26 deg",
    "D4": "0.05 deg",
    "D5": "1.0-1.8 m",
    "D6": "5 %",
    "D7": "40-80 m",
    "D8": "< 3 m",
    "D9": "285-315 N m",
    "D10": "log M",
    "D11": "strain ratio",
    "D12": "Eq. (16)",
    "R1": "9 ± 1.5 h",
    "R2": "15 deg",
    "R3": "opposite",
    "R4": "15-35 m",
    "R5": "15-19 h",
    "R6": "130-270 m",
    "R7": "never negative",
    "R8": "log M",
    "R9": "> 1",
    "R10": "Eq. (16)",
    "T1": "18.231",
    "T2": "41.621",
    "T3": "54.203",
    "T4": "72.097",
    "T5": "89.907",
    "S1": "0.9-1.1 m",
    "S2": "122-128 m",
}


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess, float]:
    out = tmp_path_factory.mktemp("paper") / "out"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [str(EXE), "paper", "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "COLUMNS": "120"},
    )
    return out, proc, time.perf_counter() - t0


def test_quick_paper_runs_cleanly(quick):
    _, proc, wall = quick
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert "paper numbers within their bands (QUICK)" in proc.stdout
    assert wall < 180, wall  # "about a minute" (measured ~30 s on 2 cores)


def test_every_file_is_written(quick):
    out, _, _ = quick
    missing = [f for f in (*FIGURES, *OTHER, *FIG2_RESULTS) if not (out / f).is_file()]
    assert not missing, missing


@pytest.mark.parametrize("name", FIGURES)
def test_figures_are_valid_pngs_of_sensible_size(quick, name):
    out, _, _ = quick
    path = out / name
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        w, h = im.size
        # single panels 768 x 480, pages 1320 x 1560, Fig. 2 900 x 1140
        assert 600 <= w <= 2500 and 400 <= h <= 2500, im.size
        if name in ("fig4.png", "fig5.png", "fig2.png"):
            assert h >= 1000, im.size
        # not blank: a plotted figure has many distinct grey levels
        assert len(np.unique(np.asarray(im.convert("L")))) > 20
    assert 5_000 < path.stat().st_size < 2_000_000


def _report_rows(text: str) -> dict[str, list[str]]:
    rows = {}
    for line in text.splitlines():
        if not line.startswith("| "):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip("|"))]
        if cells and re.fullmatch(r"[A-Z]\d+", cells[0]):
            rows[cells[0]] = cells
    return rows


def test_report_has_a_row_for_every_paper_number(quick):
    out, _, _ = quick
    text = (out / "report.md").read_text()
    rows = _report_rows(text)
    assert set(EXPECTED_ROWS) <= set(rows), sorted(set(EXPECTED_ROWS) - set(rows))
    assert set(rows) == set(paper.CHECK_IDS)
    for cid, needle in EXPECTED_ROWS.items():
        cells = rows[cid]
        # ID | where | quantity | paper | band | ours | result: 7 cells, none empty
        assert len(cells) == 7, (cid, cells)
        assert all(cells), (cid, cells)
        assert needle in " ".join(cells[1:5]), (cid, needle, cells)
        assert cells[6] in ("pass", "**MISS**"), cells
        assert re.search(r"\d", cells[5]), cells  # our value is a number
    assert "QUICK" in text.splitlines()[0]


def test_report_numbers_come_from_the_results_files(quick):
    out, _, _ = quick
    rows = _report_rows((out / "report.md").read_text())
    dep = paper.dataset_summary(open_results(out / "deploy.nc"))
    ret = paper.dataset_summary(open_results(out / "retrieve.nc"))
    assert rows["D1"][5].startswith(f"{dep['settle_time_0.2pct_s'] / 3600:.2f} h")
    assert rows["D9"][5] == f"{dep['torque_steady_Nm']:.1f} N m"
    assert rows["R6"][5] == f"{ret['peak_abs_v_probe_m']:.1f} m"
    assert rows["R7"][5] == f"{ret['torque_min_Nm']:.1f} N m"
    # the quick grid
    assert open_results(out / "deploy.nc").attrs["dx_m"] == paper.QUICK_DX


def test_quick_results_meet_the_robust_bands(quick):
    """Even on the coarse grid the headline deployment/retrieval numbers are in band."""
    out, _, _ = quick
    rows = _report_rows((out / "report.md").read_text())
    for cid in ("D1", "D3", "D5", "D9", "R1", "R4", "R6", "R7", "R9", "T1", "T3", "S1", "S2"):
        assert rows[cid][6] == "pass", rows[cid]


def test_report_html_is_self_contained(quick):
    out, _, _ = quick
    html = (out / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>")
    assert html.count("data:image/png;base64,") == 3
    assert not re.search(r'src="(?!data:)', html)  # nothing loaded from outside the file
    assert "QUICK" in html
    for cid in paper.CHECK_IDS:
        assert f"<td>{cid}</td>" in html, cid
    assert "wall time" in html


def test_report_lists_the_setup(quick):
    out, _, _ = quick
    text = (out / "report.md").read_text()
    assert "## Set-up" in text
    for word in ("tetherdyn 0.1.0", "numpy", "numba", "dt/dx (Courant)", "wall time (s)"):
        assert word in text, word
    for run in ("fig2_courant0.998", "deploy", "retrieve", "table2"):
        assert re.search(rf"^\| {run} \|", text, re.M), run


def test_table2_csv(quick):
    out, _, _ = quick
    with (out / "table2.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["mode"]) for r in rows] == [1, 2, 3, 4, 5]
    assert list(rows[0]) == list(paper.TABLE2_COLUMNS)
    for r, pn in zip(rows, (18.231, 41.621, 54.203, 72.097, 89.907), strict=True):
        assert float(r["paper_numerical"]) == pytest.approx(pn)
        assert abs(float(r["sim_vs_mesh_pct"])) < 0.5
    assert "| Mode | Paper numerical |" in (out / "table2.md").read_text()


def test_fig2_runs_share_output_times_and_courant_numbers(quick):
    out, _, _ = quick
    runs = [open_results(out / f) for f in FIG2_RESULTS]
    np.testing.assert_allclose(
        [ds.attrs["courant"] for ds in runs], [0.998, 0.499, 0.200], atol=0.0015
    )
    np.testing.assert_allclose(
        [ds.attrs["dt_s"] for ds in runs], [0.0365, 0.01825, 0.0073], rtol=1e-9
    )
    for ds in runs[1:]:
        np.testing.assert_allclose(ds["time"].values, runs[0]["time"].values, atol=1e-6)


def test_fig2_difference_is_the_pairwise_maximum():
    t = np.arange(5.0)
    mk = [
        xr.Dataset({"u_subsatellite": ("time", u)}, coords={"time": t})
        for u in (np.ones(5), np.ones(5) * 1.001, np.ones(5) * 0.9995)
    ]
    from tetherdyn.plotting import fig2_max_difference

    assert fig2_max_difference(mk) == pytest.approx(100 * 0.0015 / 1.001)


# --------------------------------------------------------------------------------------
# the generated scenario reference cannot drift
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("doc", ["README.md", "docs/scenarios.md"])
def test_scenario_reference_is_current(doc):
    text = (ROOT / doc).read_text()
    assert paper.reference_block() in text, (
        f"{doc}: the scenario-file reference is out of date; run "
        "`.venv/bin/python -m tetherdyn.paper --update-reference README.md docs/scenarios.md` "
        "(or `make docs`)"
    )


def test_scenario_reference_lists_every_key_with_unit_and_default():
    from tetherdyn.config import valid_keys

    ref = paper.scenario_reference_markdown()
    for key in valid_keys():
        if key != "name":
            assert f"| `{key}` |" in ref, key
    assert "| `numerics.dx` | `250` | m | > 0 |" in ref
    assert '| `control.law` | `"locked"` |' in ref
    assert '`"mission_function"`' in ref
    assert "| `system.youngs_modulus` | `7e+10` | Pa |" in ref
