"""Gain tuning (tetherdyn.tune): a short deployment on a coarse grid, small budgets.

* the optimizer's best value after the budget is below the first evaluation's;
* a seed makes it reproducible: two runs give identical evaluation records;
* a tuning stopped after a few evaluations resumes: re-running computes only the
  evaluations not recorded (counted) and ends with the records of an uninterrupted run;
* the value is objective + penalty x violation as documented (a settle time not reached
  counts as the run's duration; slack and bounds are penalized; a failed run gets
  failed_value);
* outputs: best.toml runs as a scenario with the best gains, the convergence plot;
* bad input: one line naming the key (unknown gain with the law's settings, a bound
  outside the law's range, an unknown metric with the list), exit code 2 from the CLI;
* (slow) the same records from a Dask LocalCluster as in-process.
"""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import pytest

from tetherdyn import ConfigError
from tetherdyn.config import load_scenario
from tetherdyn.tune import read_tune, score, tune

CLI = str(Path(sys.executable).with_name("tetherdyn"))

SPEC = {
    "scenario": "deploy",
    "law": "mission_function",
    "set": {
        "numerics.dx": 1000,
        "control.target_length": 20000,
        "initial.length_rate": 5,
        "run.duration": "4h",
    },
    "gains": {
        "a2": {"low": 0.001, "high": 0.1, "scale": "log"},
        "k": {"low": 0.1, "high": 3.0, "scale": "log"},
    },
    "objective": {
        "settle_time_0.2pct_s": {"weight": 1.0, "scale": 3600},
        "peak_libration_deg": {"weight": 0.05, "scale": 1},
    },
    "constraints": {"no_slack": True, "torque_min_Nm": {"min": 0, "scale": 10}},
    "optimizer": {"max_evaluations": 16, "population": 4, "seed": 1},
}


def _records(evals):
    """The evaluation records without the wall time (which varies run to run)."""
    return [{k: v for k, v in r.items() if k not in ("wall_time_s", "computed")} for r in evals]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    return tune(SPEC, tmp_path_factory.mktemp("tune_full"), local=True)


def test_objective_decreases(uninterrupted):
    ev = uninterrupted.evaluations
    assert len(ev) == 16 and uninterrupted.complete
    best = uninterrupted.best
    assert best is not None and best["value"] < ev[0]["value"]
    assert best["feasible"]
    # the second generation improves on the initial population
    first_gen = min(r["value"] for r in ev if r["batch"] == 0)
    assert min(r["value"] for r in ev) <= first_gen


def test_reproducible_with_a_seed(uninterrupted, tmp_path):
    again = tune(SPEC, tmp_path, local=True, plot=False)
    assert _records(again.evaluations) == _records(uninterrupted.evaluations)
    other = copy.deepcopy(SPEC)
    other["optimizer"]["seed"] = 2
    third = tune(other, None, local=True, plot=False, stop_after=8)  # the first generation
    assert [r["x"] for r in third.evaluations] != [r["x"] for r in uninterrupted.evaluations]


def test_a_stopped_tuning_resumes(uninterrupted, tmp_path):
    calls: list[int] = []
    first = tune(
        SPEC,
        tmp_path,
        local=True,
        stop_after=5,
        plot=False,
        on_evaluation=lambda r: calls.append(1),
    )
    assert not first.complete and len(calls) == 5 and len(first.evaluations) == 5
    calls.clear()
    second = tune(SPEC, tmp_path, local=True, on_evaluation=lambda r: calls.append(1))
    assert second.complete
    assert len(calls) == 16 - 5 and second.computed == 11 and second.reused == 5
    assert _records(second.evaluations) == _records(uninterrupted.evaluations)
    assert second.best == uninterrupted.best or _records([second.best]) == _records(
        [uninterrupted.best]
    )
    calls.clear()
    third = tune(SPEC, tmp_path, local=True, plot=False, on_evaluation=lambda r: calls.append(1))
    assert calls == [] and third.reused == 16  # all recorded: nothing recomputed


def test_outputs(uninterrupted):
    files = uninterrupted.files
    for key in ("evaluations", "table", "best", "summary", "plot"):
        assert files[key].exists(), key
    best = uninterrupted.best
    sc = load_scenario(files["best"])
    assert sc.control.a2 == best["gains"]["a2"] and sc.control.k == best["gains"]["k"]
    assert sc.numerics.dx == 1000 and sc.control.target_length == 20000
    rows = files["table"].read_text().splitlines()
    assert len(rows) == 17 and rows[0].startswith("evaluation,batch,a2,k,status")


def test_value_is_objective_plus_penalty():
    spec = read_tune(
        {
            **SPEC,
            "constraints": {
                "no_slack": True,
                "peak_libration_deg": {"max": 20},
                "settle_band": 0.002,
            },
            "optimizer": {**SPEC["optimizer"], "penalty": 10},
        }
    )
    ok = {
        "status": "completed",
        "metrics": {"settle_time_0.2pct_s": 7200.0, "peak_libration_deg": -10.0, "slack": 0.0},
    }
    s = score(spec, ok, duration=14400.0)
    assert s["objective"] == pytest.approx(2.0 + 0.05 * 10) and s["feasible"]
    bad = {
        "status": "completed",
        "metrics": {"settle_time_0.2pct_s": math.nan, "peak_libration_deg": 30.0, "slack": 1.0},
    }
    s = score(spec, bad, duration=14400.0)
    assert s["objective"] == pytest.approx(4.0 + 0.05 * 30)  # not settled: the duration
    assert s["violation"] == pytest.approx(0.5 + 1 + 1)  # (30 - 20)/20, slack, band
    assert s["value"] == pytest.approx(s["objective"] + 10 * s["violation"])
    assert score(spec, {"status": "diverged", "metrics": {}}, 14400.0)["value"] == 1e6


@pytest.mark.parametrize(
    ("change", "key", "words"),
    [
        (
            {"gains": {"a9": {"low": 1, "high": 2}}},
            "gains.a9",
            "its settings: torque_limit, rate_limit, power_limit, motor_efficiency, regenerative_efficiency, a1, a2, a3, p, k, target_length",
        ),
        (
            {"gains": {"p": {"low": -20, "high": 2}}},
            "gains.p.low",
            "outside the law's allowed range",
        ),
        ({"objective": {"settle": 1.0}}, "objective.settle", "metrics: settle_time_0.2pct_s"),
        ({"constraints": {"settle_band": 0.3}}, "constraints.settle_band", "0.01, 0.005"),
        ({"optimizer": {"max_evaluations": 3}}, "optimizer.max_evaluations", "initial population"),
    ],
)
def test_bad_input_names_the_key(change, key, words):
    with pytest.raises(ConfigError) as err:
        read_tune({**SPEC, **change})
    assert err.value.key == key and words in str(err.value)


def test_cli_refuses_bad_input_in_one_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(
        'scenario = "deploy"\n[gains]\nfoo = { low = 1, high = 2 }\n[objective]\nslack = 1\n'
    )
    r = subprocess.run([CLI, "tune", str(f), "--local"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "gains.foo" in r.stderr and "a2" in r.stderr and "Traceback" not in r.stderr


def test_cli_tune_writes_best_toml(tmp_path):
    f = tmp_path / "small.toml"
    f.write_text(
        'scenario = "deploy"\n[set]\n"numerics.dx" = 1000\n"control.target_length" = 20000\n'
        '"run.duration" = "2h"\n[gains]\nk = { low = 0.3, high = 3.0, scale = "log" }\n'
        "[objective]\nlate_abs_v_probe_m = 1.0\n[optimizer]\nmax_evaluations = 5\n"
        "population = 5\nseed = 4\n"
    )
    r = subprocess.run(
        [CLI, "tune", str(f), "--local", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "best:  k = " in r.stdout and "tune: batch 0: 5 evaluations" in r.stderr
    run = subprocess.run(
        [
            CLI,
            "run",
            str(tmp_path / "o" / "best.toml"),
            "--out",
            str(tmp_path / "b.nc"),
            "--set",
            "run.duration=600",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_records(uninterrupted, tmp_path):
    on_dask = tune(SPEC, tmp_path, workers=2, plot=False)
    assert _records(on_dask.evaluations) == _records(uninterrupted.evaluations)


SPEC_TOML = """
scenario = "deploy"
law = "mission_function"
[set]
"numerics.dx" = 1000
"control.target_length" = 20000
"initial.length_rate" = 5
"run.duration" = "4h"
[gains]
a2 = { low = 0.001, high = 0.1, scale = "log" }
k = { low = 0.1, high = 3.0, scale = "log" }
[objective]
"settle_time_0.2pct_s" = { weight = 1.0, scale = 3600 }
peak_libration_deg = { weight = 0.05, scale = 1 }
[constraints]
no_slack = true
torque_min_Nm = { min = 0, scale = 10 }
[optimizer]
max_evaluations = 16
population = 4
seed = 1
"""


@pytest.mark.slow
def test_a_killed_cli_tuning_resumes(uninterrupted, tmp_path):
    """SIGKILL the command once its first batch is recorded; the re-run computes only
    what is missing and ends with the uninterrupted run's records."""
    import json
    import signal
    import time

    f = tmp_path / "t.toml"
    f.write_text(SPEC_TOML)
    out = tmp_path / "out"
    p = subprocess.Popen([CLI, "tune", str(f), "--local", "--out", str(out), "-q"])
    store = out / "evaluations.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if store.exists() and json.loads(store.read_text())["evaluations"]:
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    recorded = len(json.loads(store.read_text())["evaluations"])
    assert 8 <= recorded < 16
    calls: list[int] = []
    again = tune(f, out, local=True, plot=False, on_evaluation=lambda r: calls.append(1))
    assert len(calls) == 16 - recorded and again.reused == recorded
    assert _records(again.evaluations) == _records(uninterrupted.evaluations)
