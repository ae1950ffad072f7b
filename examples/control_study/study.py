"""The control-law study: every law in 3-D under one torque limit, and tuned gains vs the paper's.

Runs, through the Python APIs of :mod:`tetherdyn.compare` and :mod:`tetherdyn.tune`:

1. the comparisons ``examples/compare/deploy_3d.toml`` and ``retrieve_3d.toml``: the paper's
   deployment (10 km -> 100 km) and retrieval (100 km -> 10 km) started 5 deg out of the
   orbit plane, every law with a target length side by side under
   ``control.torque_limit = 500`` N m (a law is one more ``[[run]]`` entry there);
2. a tuning of the mission-function gains a2 and k on the 3-D deployment (differential
   evolution, seeded, a small budget) with the objective settle time + peak in-plane
   libration + out-of-plane amplitude at the end + residual |v| at the probe + peak torque;
3. the paper's gains and the tuned gains rerun on the study's grid, side by side.

Writes into ``--out`` (default ``out/control_study``): ``deploy_3d/`` and ``retrieve_3d/`` (the
comparison folders of ``tetherdyn compare``: ``runs/*.nc``, ``comparison.md/.csv``, the
overlaid figures; the coarse check draws those of the retrieval only),
``study_deploy.md/.csv`` and ``study_retrieve.md/.csv`` (the study's
columns, below), ``tune/`` (the tuning folder of ``tetherdyn tune``), ``gains/`` (the rerun
of the paper's and the tuned gains) with ``study_gains.md/.csv``, and ``study.md`` (all the
tables).

The study's columns, per run (SI; from the results files): status; time to within 0.2 %
(and 1 %) of the target to the end; final length and its error against the target; peak in-plane
libration; the out-of-plane amplitude at the start (|phi(0)|, released at rest), its peak and at the
end (max |phi| over the last two periods pi/Omega), the end over the start and the ratio
the adiabatic invariant of a rigid tether predicts,
sqrt(I(l_0) / I(l_end)) with I(l) = m_S l^2 + rho_T l^3 / 3 (the out-of-plane libration at
2 Omega keeps its action I (2 Omega) A^2 / 2 when l changes slowly; a point mass:
A ~ 1/l); residual mean |v| at the probe over the last 5 h; peak |torque| and whether it
stayed within the limit (a torque law is held to it; a kinematic law's recorded torque is
what the reel needs and is not cut); peak motor power; minimum tension (the slack margin).

Grid: ``--full`` the comparison files as they are (dx = 250 m, the explicit scheme at
Courant number 0.8, 20 h; about 30 s per run); default a coarse check in seconds
(dx = 2000 m, 2 h), the grid ``tests/test_examples.py`` runs.  The tuning runs on
dx = 1000 m, 20 h with ``--full`` (about 2 s per evaluation) and on the coarse grid
otherwise, the explicit scheme at Courant number 0.8 both.  ``--workers N`` /
``--scheduler tcp://host:port`` run the comparisons and the tuning as Dask tasks.

The out-of-plane metrics are not among the metrics ``tetherdyn.tune`` knows (those of
``tetherdyn.metrics.summarize``): the tuning's evaluations go through :func:`evaluate`,
``sweep.run_case``'s metrics plus those, by a thin client that hands ``tune`` this task
instead of ``run_case`` (in this process, or on the Dask client given).  What should move
into tetherdyn: the out-of-plane metrics in ``metrics.summarize`` (then ``run_case`` and
``tune`` have them), and a way to add columns to ``compare``'s table.

Prints ``key = value`` lines (the numbers ``tests/test_examples.py`` reads).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tetherdyn.compare import CompareRun, CompareSpec, compare, print_progress, read_compare
from tetherdyn.metrics import settle_time
from tetherdyn.results import open_results
from tetherdyn.tune import Term, read_tune, tune

HERE = Path(__file__).resolve().parent
COMPARE_DIR = HERE.parent / "compare"
STUDIES = ("deploy", "retrieve")

#: the coarse check: the files' explicit scheme at Courant number 0.8 on dx = 2000 m, 2 h
COARSE = ("numerics.dx=2000", "run.duration=2h")
#: the tuning's grid with --full: about 2 s per 20-h evaluation
TUNE_FULL = {"numerics.dx": 1000, "numerics.courant": 0.8}
TUNE_COARSE = {"numerics.dx": 2000, "numerics.courant": 0.8, "run.duration": 7200}
#: out-of-plane periods (pi/Omega: a tether along the local vertical swings out of the
#: plane at 2 Omega) over which the amplitude at the end of a run is taken
OOP_PERIODS_END = 2


def inertia(length: float, ds: Any) -> float:
    """I(l) = m_S l^2 + rho_T l^3 / 3 (kg m^2): the rigid tether's inertia about the reel point."""
    m_s = float(ds.attrs["param.system.subsatellite_mass"])
    rho = float(ds.attrs["param.system.linear_density"])
    return m_s * length**2 + rho * length**3 / 3.0


def out_of_plane_amplitudes(ds: Any) -> dict[str, float]:
    """Out-of-plane amplitude (deg) at the start, its peak, at the end, and the adiabatic ratio.

    Start: |phi(0)| (the runs start at rest, phi' = 0, so this is the amplitude); peak: max
    |phi| over the run; end: max |phi| over the last ``OOP_PERIODS_END`` periods pi/Omega
    (half the run if shorter).  The adiabatic ratio is sqrt(I(l_0) / I(l_end)): the end
    amplitude over the start if the action of the 2-Omega libration is kept."""
    if "libration_out_of_plane" not in ds:
        return {}
    t = np.asarray(ds["time"].values, dtype=float)
    phi = np.degrees(np.abs(np.asarray(ds["libration_out_of_plane"].values, dtype=float)))
    length = np.asarray(ds["length"].values, dtype=float)
    period = math.pi / float(ds.attrs["param.system.orbit_rate"])
    last = t >= t[-1] - min(OOP_PERIODS_END * period, 0.5 * (t[-1] - t[0]))
    a0, a1 = float(phi[0]), float(np.max(phi[last]))
    l0, l1 = float(length[0]), float(np.mean(length[last]))
    return {
        "oop_start_deg": a0,
        "oop_peak_deg": float(np.max(phi)),
        "oop_end_deg": a1,
        "oop_ratio": a1 / a0 if a0 > 0 else math.nan,
        "oop_ratio_adiabatic": math.sqrt(inertia(l0, ds) / inertia(l1, ds)),
    }


# ----------------------------------------------------------------------------- tables

#: (key, Markdown header) of the study tables
STUDY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("label", "run"),
    ("law", "control.law"),
    ("status", "status"),
    ("time_to_target_h", "time to 0.2 % of target [h]"),
    ("time_to_1pct_h", "time to 1 % of target [h]"),
    ("final_length_m", "final length [m]"),
    ("length_error_m", "final length - target [m]"),
    ("peak_libration_deg", "peak in-plane libration [deg]"),
    ("oop_start_deg", "out-of-plane amplitude, start [deg]"),
    ("oop_peak_deg", "peak out-of-plane libration [deg]"),
    ("oop_end_deg", "out-of-plane amplitude, last 2 periods [deg]"),
    ("oop_ratio", "end / start"),
    ("oop_ratio_adiabatic", "adiabatic sqrt(I0/I_end)"),
    ("residual_abs_v_probe_m", "residual mean abs(v) at probe, last 5 h [m]"),
    ("peak_abs_torque_Nm", "peak abs(torque) [N m]"),
    ("within_limit", "abs(torque) <= limit"),
    ("torque_saturated_steps", "steps at the limit"),
    ("peak_power_W", "peak motor power [W]"),
    ("min_tension_N", "min tension [N]"),
    ("wall_time_s", "wall time [s]"),
)


def study_rows(outcomes: Sequence[Any], limit: float | None) -> list[dict[str, Any]]:
    """The study's columns of a comparison's runs (read back from their results files)."""
    rows = []
    for o in outcomes:
        row: dict[str, Any] = {k: math.nan for k, _ in STUDY_COLUMNS}
        full = o.row()
        row.update(label=o.label, law=o.law, status=full["status"])
        row["wall_time_s"] = full["wall_time_s"]
        if o.metrics:
            ds = open_results(o.path)
            m = o.metrics
            target = _target(ds)
            tq = np.asarray(ds["torque"].values, dtype=float)
            peak_tq = float(np.nanmax(np.abs(tq)))
            t = np.asarray(ds["time"].values, dtype=float)
            done = ds.attrs.get("status") == "completed" and target
            row.update(
                time_to_target_h=m["time_to_target_s"] / 3600.0,
                time_to_1pct_h=(
                    settle_time(t, np.asarray(ds["length"].values), target, 0.01) / 3600.0
                    if done
                    else math.nan
                ),
                final_length_m=m["final_length_m"],
                length_error_m=m["final_length_m"] - target if target else math.nan,
                peak_libration_deg=m["peak_libration_deg"],
                residual_abs_v_probe_m=m["residual_abs_v_probe_m"],
                peak_abs_torque_Nm=peak_tq,
                within_limit=("yes" if limit is None or peak_tq <= limit else "no"),
                torque_saturated_steps=int(ds.attrs.get("torque_saturated_steps", 0)),
                peak_power_W=m["peak_power_W"],
                min_tension_N=m["min_tension_N"],
                **out_of_plane_amplitudes(ds),
            )
        rows.append(row)
    return rows


def _target(ds: Any) -> float | None:
    v = ds.attrs.get("param.control.target_length")
    return None if v is None else float(v)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "n/a"
        if v == 0.0:
            return "0"
        if 1e-3 <= abs(v) < 1e7:
            return np.format_float_positional(
                v, precision=4, unique=False, fractional=False, trim="-"
            )
        return f"{v:.3e}"
    return str(v)


def write_table(rows: Sequence[dict[str, Any]], stem: Path, title: str, note: str) -> str:
    """``stem.csv`` (full precision) and ``stem.md`` (4 significant digits); the Markdown."""
    names = [k for k, _ in STUDY_COLUMNS]
    with open(stem.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for r in rows:
            w.writerow([r[k] for k in names])
    lines = [f"## {title}", "", note, ""]
    lines.append("| " + " | ".join(h for _, h in STUDY_COLUMNS) + " |")
    lines.append("|" + "---|" * len(STUDY_COLUMNS))
    lines += ["| " + " | ".join(_fmt(r[k]) for k in names) + " |" for r in rows]
    text = "\n".join(lines) + "\n"
    stem.with_suffix(".md").write_text(text)
    return text


# ----------------------------------------------------------------------------- tuning


def evaluate(data: dict[str, Any]) -> dict[str, Any]:
    """One tuning evaluation: the record of ``sweep.run_case`` plus the out-of-plane metrics.

    ``peak_libration_out_of_plane_deg``: max |phi| over the run (deg);
    ``late_libration_out_of_plane_deg``: max |phi| over the last quarter (deg).  Runs the
    scenario as ``run_case`` does (status, message, wall time, ``Result.summary()``) and
    keeps its series for phi; never raises (a failure is ``status = "error"``)."""
    import time

    from tetherdyn.config import build_scenario
    from tetherdyn.simulate import simulate

    t0 = time.perf_counter()
    rec: dict[str, Any] = {"status": "error", "message": "", "metrics": {}}
    try:
        result = simulate(build_scenario(data))
        rec.update(status=result.status, message=result.message)
        rec["wall_time_s"] = float(result.attrs["wall_time_s"])
        metrics = {k: float(v) for k, v in result.summary().items()}
        t = np.asarray(result.time, dtype=float)
        phi = np.degrees(np.abs(np.asarray(result.series["libration_out_of_plane"])))
        late = t >= t[0] + 0.75 * (t[-1] - t[0])
        metrics["peak_libration_out_of_plane_deg"] = float(np.max(phi))
        metrics["late_libration_out_of_plane_deg"] = float(np.max(phi[late]))
        rec["metrics"] = metrics
    except Exception as exc:  # recorded, as run_case does: one bad case cannot stop a tuning
        rec.update(status="error", message=" ".join(f"{type(exc).__name__}: {exc}".split()))
        rec["wall_time_s"] = time.perf_counter() - t0
    return rec


class _Future:
    def __init__(self, value: dict[str, Any]) -> None:
        self.value = value

    def result(self) -> dict[str, Any]:
        return self.value


class EvaluateClient:
    """What ``tune`` asks of a Dask client (``submit(task, data, pure=False).result()``),
    with the task replaced by :func:`evaluate`: on ``client`` if given, else here."""

    def __init__(self, client: Any = None) -> None:
        self.client = client

    def submit(self, _task: Callable[..., Any], data: dict[str, Any], **kw: Any) -> Any:
        if self.client is not None:
            return self.client.submit(evaluate, data, **kw)
        return _Future(evaluate(data))


def tuning_spec(full: bool, budget: int, seed: int) -> Any:
    """The tuning of a2 and k on the 3-D deployment under the torque limit."""
    grid = TUNE_FULL if full else TUNE_COARSE
    table = {
        "scenario": "deploy",
        "law": "mission_function",
        "set": {
            "initial.out_of_plane_deg": 5,
            "control.torque_limit": 500,
            "run.duration": 72000,
            **grid,
        },
        "gains": {  # the paper: a2 = 0.002, k = 1
            "a2": {"low": 0.0005, "high": 0.01, "scale": "log"},
            "k": {"low": 0.3, "high": 3.0, "scale": "log"},
        },
        "objective": {
            "settle_time_0.2pct_s": {"weight": 1.0, "scale": 3600},  # per hour
            "peak_libration_deg": {"weight": 0.05, "scale": 1},  # per degree
            "late_abs_v_probe_m": {"weight": 0.05, "scale": 1},  # per metre of late |v|
            "torque_max_Nm": {"weight": 1.0, "scale": 100},  # per 100 N m of peak torque
        },
        "constraints": {
            "no_slack": True,
            "torque_min_60s_mean_Nm": {"min": 0, "scale": 10},  # the drum brakes
            "torque_max_Nm": {"max": 500},  # within the limit without holding it there
            "peak_libration_deg": {"max": 30},
        },
        "optimizer": {
            "max_evaluations": budget,
            "population": 5 if full else 3,
            "seed": seed,
            "penalty": 10,
        },
    }
    if full:
        table["constraints"]["settle_band"] = 0.002
    spec = read_tune(table)
    # the out-of-plane amplitude at the end, 1 per degree (a metric of `evaluate`)
    extra = (Term("late_libration_out_of_plane_deg", 1.0, 1.0),)
    return dataclasses.replace(spec, objective=spec.objective + extra)


# ----------------------------------------------------------------------------- main


def _spec(name: str, full: bool) -> CompareSpec:
    spec = read_compare(COMPARE_DIR / f"{name}_3d.toml")
    if not full:
        spec = dataclasses.replace(spec, overrides=spec.overrides + COARSE)
    return spec


def _limit(spec: CompareSpec) -> float | None:
    for o in spec.overrides:
        key, _, value = o.partition("=")
        if key.strip() == "control.torque_limit":
            return float(value)
    return None


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the comparison files' full grid")
    ap.add_argument("--out", type=Path, default=Path("out/control_study"))
    ap.add_argument("--budget", type=int, default=None, help="tuning evaluations")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=None, help="a local Dask cluster")
    ap.add_argument("--scheduler", default=None, help="an existing Dask scheduler")
    ap.add_argument("--no-tune", action="store_true", help="the comparisons only")
    args = ap.parse_args(argv)
    budget = args.budget or (30 if args.full else 12)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    dask = {"scheduler": args.scheduler, "workers": args.workers}
    say = print_progress  # progress lines to stderr
    report = ["# Control-law study", ""]

    for name in STUDIES:
        spec = _spec(name, args.full)
        plot = args.full or name == "retrieve"  # coarse: one set of figures is check enough
        c = compare(spec, out / f"{name}_3d", progress=say, plot=plot, **dask)
        rows = study_rows(c.runs, _limit(spec))
        note = "Shared overrides: " + ", ".join(f"`{o}`" for o in spec.overrides)
        report.append(write_table(rows, out / f"study_{name}", f"{name}, 3-D", note))
        for r in rows:
            key = r["label"].replace(" ", "_")
            print(f"status[{name}:{key}] = {r['status']}")
            for col in ("final_length_m", "peak_abs_torque_Nm", "oop_ratio"):
                print(f"{col}[{name}:{key}] = {r[col]}")

    if not args.no_tune:
        spec = tuning_spec(args.full, budget, args.seed)
        if args.scheduler or args.workers:
            from tetherdyn.sweep import connect

            with connect(args.scheduler, args.workers) as real:
                result = tune(spec, out / "tune", client=EvaluateClient(real), progress=say)
        else:
            result = tune(spec, out / "tune", client=EvaluateClient(), progress=say)
        best = result.best
        assert best is not None
        a2, k = best["gains"]["a2"], best["gains"]["k"]
        print(f"tuned_a2 = {a2}")
        print(f"tuned_k = {k}")
        print(f"tuned_value = {best['value']}")
        base = _spec("deploy", args.full)
        gains = CompareSpec(
            scenario=base.scenario,
            runs=(
                CompareRun("paper gains a2 = 0.002, k = 1", ()),
                CompareRun(
                    f"tuned gains a2 = {a2:.4g}, k = {k:.4g}",
                    (f"control.a2={a2!r}", f"control.k={k!r}"),
                ),
            ),
            # the kinematic laws' rate-loop key has no run here (mission function only)
            overrides=tuple(o for o in base.overrides if not o.startswith("control.rate_loop")),
            window=base.window,
            base_dir=base.base_dir,
        )
        c = compare(gains, out / "gains", progress=say, plot=args.full, **dask)
        rows = study_rows(c.runs, _limit(gains))
        note = (
            f"Tuned on `{', '.join(f'{k}={v}' for k, v in spec.overrides.items())}` "
            f"({len(result.evaluations)} evaluations, seed {args.seed}, best value "
            f"{best['value']:.4g}); rerun here with " + ", ".join(f"`{o}`" for o in gains.overrides)
        )
        report.append(write_table(rows, out / "study_gains", "paper vs tuned gains", note))
        for r, tag in zip(rows, ("paper", "tuned"), strict=True):
            print(f"time_to_target_h[{tag}] = {r['time_to_target_h']}")
            print(f"peak_abs_torque_Nm[{tag}] = {r['peak_abs_torque_Nm']}")
    (out / "study.md").write_text("\n".join(report))
    print(f"study = {out / 'study.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
