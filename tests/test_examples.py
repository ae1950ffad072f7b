"""Each script under ``examples/`` runs as a script and produces the number it promises.

Coarse grids and short runs through the scripts' own arguments (each well under 20 s).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, *args: str, cwd: Path) -> str:
    p = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    return p.stdout


def number(text: str, key: str) -> float:
    match = re.search(rf"^{re.escape(key)} = (\S+)", text, re.M)
    assert match, (key, text)
    return float(match.group(1))


def test_reproduce_fig4a(tmp_path):
    out = run_example("reproduce_fig4a.py", "--dx", "1000", "--out", str(tmp_path), cwd=tmp_path)
    hours = number(out, "settle_time_0.2pct_h")
    assert 13.0 <= hours <= 17.0, hours  # the paper: about 15 h (measured 15.13 h at 1000 m)
    with Image.open(tmp_path / "fig4a.png") as im:
        assert im.format == "PNG" and im.size[0] >= 600
    assert (tmp_path / "deploy.nc").is_file()


def test_compare_strain_models(tmp_path):
    out = run_example("compare_strain_models.py", "--dx", "1000", "--hours", "10", cwd=tmp_path)
    # du/ds < 0 on the large-deflection solution (measured 46 of 122 snapshots), never slack
    assert number(out, "negative_du_ds_snapshots_large_deflection") > 0
    assert number(out, "slack_outputs_large_deflection") == 0


def test_gain_study_a2(tmp_path):
    out = run_example(
        "gain_study_a2.py", "--a2", "0.002", "0.004", "--out", str(tmp_path), cwd=tmp_path
    )
    paper_gain = number(out, "settle_time_0.2pct_h[a2=0.002]")
    faster = number(out, "settle_time_0.2pct_h[a2=0.004]")
    assert 13.0 <= paper_gain <= 17.0, paper_gain  # measured 15.13 h
    assert faster < paper_gain, (faster, paper_gain)  # measured 7.01 h
    assert (tmp_path / "gain_study_a2.png").is_file()


def test_out_of_plane_study(tmp_path):
    out = run_example(
        "out_of_plane/study.py",
        "--dx",
        "2000",
        "--hours",
        "4",
        "--out",
        str(tmp_path),
        cwd=tmp_path,
    )
    for case in ("deploy", "retrieve", "retrieve_rate", "retrieve_2deg", "retrieve_rate_2deg"):
        # the rigid rod through the simulated l(t) is the flexible tether's envelope
        # (measured within 0.07 %)
        assert number(out, f"ratio_rod[{case}]") == pytest.approx(1.0, abs=5e-3), case
    # a constant-rate retrieval to 57 km follows the adiabatic law (measured 0.991)
    assert number(out, "ratio_adiabatic[retrieve_rate]") == pytest.approx(1.0, abs=0.03)
    # the deployment to 81 km shrinks the swing from 5 deg to 0.62 deg
    assert number(out, "final_deg[deploy]") < 0.15 * number(out, "initial_deg[deploy]")
    for name in ("amplitude.png", "mechanism.png", "length.png", "table.md", "table.csv"):
        assert (tmp_path / name).is_file(), name


def test_control_study(tmp_path):
    out = run_example("control_study/study.py", "--out", str(tmp_path), cwd=tmp_path)
    # every torque law holds the shared 500 N m limit (a kinematic law's torque is not cut)
    for scenario in ("deploy", "retrieve"):
        for label in (
            "mission_function",
            "Rupp,_quintic_reference_10_h",
            "PD_torque,_critical,_10_h",
        ):
            assert number(out, f"peak_abs_torque_Nm[{scenario}:{label}]") <= 500.0 * (1 + 1e-12)
    assert 0.0005 <= number(out, "tuned_a2") <= 0.01  # within the tuning's bounds
    assert 0.3 <= number(out, "tuned_k") <= 3.0
    for name in ("study_deploy", "study_retrieve", "study_gains"):
        assert (tmp_path / f"{name}.csv").is_file() and (tmp_path / f"{name}.md").is_file()
    assert (tmp_path / "tune" / "best.toml").is_file()
    with Image.open(tmp_path / "retrieve_3d" / "compare_libration_out_of_plane.png") as im:
        assert im.format == "PNG" and im.size[0] >= 600
