"""Several control laws (or settings) on one scenario, side by side (`tetherdyn compare`).

Input: a comparison file (TOML) with the base scenario and a list of runs, each a label
and its ``--set``-style overrides::

    scenario = "deploy"                    # a built-in scenario or a scenario file
    set = ["numerics.dx=1000"]             # overrides shared by every run (optional)
    window = "5h"                          # residual window (optional; default 5 h)

    [[run]]
    label = "mission function"
    set = []

    [[run]]
    label = "Rupp"
    set = ['control.law="rupp_tension"']

or, from the command line, ``--law NAME`` repeated (one run per law, labelled by it).  A
shared ``control.*`` override applies to the runs whose law has that setting and is left
out of the others (it must be a setting of at least one run's law).

Every run is validated before any runs.  The runs go through
:func:`tetherdyn.sweep.run_case` (one process by default, or as Dask tasks on a local
cluster / an existing scheduler through :func:`tetherdyn.sweep.connect`, as
`tetherdyn sweep` does); each writes its results file ``runs/<label>.nc``.  The table
(``comparison.md``, ``comparison.csv``) is computed from those files only, with
:func:`comparison_metrics`; the figures are drawn from them by
:mod:`tetherdyn.plotting_compare`.
"""

from __future__ import annotations

import csv
import math
import re
import sys
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConfigError
from .metrics import interval_motor_power, settle_time, summarize

if TYPE_CHECKING:
    import xarray as xr

    from .config import Scenario

#: default residual window (s): |v| at the probe is averaged over the last 5 h
DEFAULT_WINDOW = 5 * 3600.0
RUNS_DIR = "runs"
TABLE_MD = "comparison.md"
TABLE_CSV = "comparison.csv"
#: the settle tolerance of "time to target" (fraction of the target length), as the run
#: summaries and sweeps report it
TARGET_TOLERANCE = 0.002


@dataclass(frozen=True)
class CompareRun:
    """One run of a comparison: its label and its own overrides."""

    label: str
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class CompareSpec:
    """A comparison: the base scenario, shared overrides, the runs and the residual window (s)."""

    scenario: str
    runs: tuple[CompareRun, ...]
    overrides: tuple[str, ...] = ()
    window: float = DEFAULT_WINDOW
    base_dir: Path = field(default_factory=Path)

    def overrides_without_control(self) -> tuple[str, ...]:
        """The shared overrides but the law's own keys (``control.law`` stays)."""
        out = []
        for o in self.overrides:
            key = o.split("=", 1)[0].strip()
            if not key.startswith("control.") or key == "control.law":
                out.append(o)
        return tuple(out)


def _strings(value: Any, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(where, "must be a list of overrides KEY=VALUE (strings)")
    return tuple(value)


def _window(value: Any) -> float:
    from .units import parse_time

    try:
        w = float(parse_time(value))  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ConfigError("window", str(exc)) from None
    if not (w > 0 and math.isfinite(w)):
        raise ConfigError("window", f"must be a time > 0 (got {value!r})")
    return w


def read_compare(source: str | Path | Mapping[str, Any]) -> CompareSpec:
    """The comparison of a file (TOML) or of its table; refused with one-line ConfigErrors."""
    base_dir = Path()
    if isinstance(source, Mapping):
        table = dict(source)
    else:
        path = Path(source)
        if not path.is_file():
            raise ConfigError("comparison", f"no such file: {path}")
        try:
            table = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("comparison", f"{path} is not valid TOML: {exc}") from None
        base_dir = path.parent
    known = {"scenario", "set", "window", "run"}
    for key in table:
        if key not in known:
            raise ConfigError(
                key, f"unknown key of a comparison file (keys: {', '.join(sorted(known))})"
            )
    scenario = table.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise ConfigError("scenario", "required: a built-in scenario name or a scenario file")
    runs_table = table.get("run")
    if not isinstance(runs_table, list) or not runs_table:
        raise ConfigError("run", "required: at least one [[run]] table with a label and its set")
    runs = []
    for i, r in enumerate(runs_table, 1):
        if not isinstance(r, dict):
            raise ConfigError(f"run[{i}]", "must be a table with label and set")
        for key in r:
            if key not in ("label", "set"):
                raise ConfigError(f"run[{i}].{key}", "unknown key (a run has label and set)")
        label = r.get("label")
        if not isinstance(label, str) or not label.strip():
            raise ConfigError(f"run[{i}].label", "required: a non-empty text")
        runs.append(CompareRun(label.strip(), _strings(r.get("set", []), f"run[{i}].set")))
    spec = CompareSpec(
        scenario=scenario,
        runs=tuple(runs),
        overrides=_strings(table.get("set", []), "set"),
        window=_window(table["window"]) if "window" in table else DEFAULT_WINDOW,
        base_dir=base_dir,
    )
    _check_labels(spec)
    return spec


def spec_from_laws(
    scenario: str, laws: Sequence[str], overrides: Sequence[str] = (), window: float | None = None
) -> CompareSpec:
    """One run per law (labelled by its name) on ``scenario`` with shared ``overrides``."""
    if not laws:
        raise ConfigError("--law", "give a comparison file or at least one --law NAME")
    runs = tuple(CompareRun(name, (f'control.law="{name}"',)) for name in laws)
    spec = CompareSpec(
        scenario, runs, tuple(overrides), DEFAULT_WINDOW if window is None else window
    )
    _check_labels(spec)
    return spec


def _check_labels(spec: CompareSpec) -> None:
    seen: dict[str, str] = {}
    for run in spec.runs:
        slug = slugify(run.label)
        if slug in seen:
            raise ConfigError(
                "run", f"labels {seen[slug]!r} and {run.label!r} name the same results file"
            )
        seen[slug] = run.label


def slugify(label: str) -> str:
    """The file name of a run's label: lower case, words joined by '_'."""
    slug = re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")
    return slug or "run"


def _scenario_source(spec: CompareSpec) -> str | Path:
    s = spec.scenario
    if s.endswith(".toml"):
        p = Path(s)
        return p if p.is_absolute() else spec.base_dir / p
    return s


def _law_named(overrides: Sequence[str], default: str) -> str:
    """The law the last ``control.law=`` of ``overrides`` names (else ``default``)."""
    law = default
    for o in overrides:
        key, _, value = o.partition("=")
        if key.strip() == "control.law":
            law = value.strip().strip("\"'")
    return law


def build_runs(spec: CompareSpec) -> list[tuple[CompareRun, Scenario]]:
    """Every run's validated scenario (all before any runs; errors name the run).

    A shared ``control.*`` override goes to the runs whose law has that key; one that no
    run's law has is refused."""
    from .config import load_scenario, read_toml
    from .control.laws import LAWS

    source = _scenario_source(spec)
    base_law = str(read_toml(source).get("control", {}).get("law", "locked"))
    built: list[tuple[CompareRun, Scenario]] = []
    used: set[str] = set()
    laws: list[str] = []
    for run in spec.runs:
        law = _law_named([*spec.overrides, *run.overrides], base_law)
        laws.append(law)
        keys = set(LAWS[law].Settings.model_fields) if law in LAWS else set()
        shared = []
        for o in spec.overrides:
            key = o.split("=", 1)[0].strip()
            if key.startswith("control.") and key != "control.law":
                if key.split(".", 1)[1] not in keys:
                    continue
                used.add(key)
            shared.append(o)
        try:
            sc = load_scenario(source, [*shared, *run.overrides])
        except ConfigError as exc:
            raise ConfigError(exc.key, f"{exc.reason} [run {run.label!r}]") from None
        built.append((run, sc))
    for o in spec.overrides:
        key = o.split("=", 1)[0].strip()
        if key.startswith("control.") and key != "control.law" and key not in used:
            raise ConfigError(
                key, f"not a setting of any compared law ({', '.join(dict.fromkeys(laws))})"
            )
    return built


# ----------------------------------------------------------------------------- metrics

#: The comparison table's columns: (csv name, Markdown header with its unit).
COLUMNS: tuple[tuple[str, str], ...] = (
    ("label", "run"),
    ("law", "control.law"),
    ("status", "status"),
    ("time_to_target_s", "time to 0.2 % of target [s]"),
    ("final_length_m", "final length [m]"),
    ("peak_libration_deg", "peak libration [deg]"),
    ("peak_libration_out_of_plane_deg", "peak out-of-plane libration [deg]"),
    ("end_libration_out_of_plane_deg", "out-of-plane amplitude, residual window [deg]"),
    ("residual_abs_v_probe_m", "residual mean abs(v) at probe [m]"),
    ("peak_abs_v_probe_m", "peak abs(v) at probe [m]"),
    ("torque_max_Nm", "peak torque [N m]"),
    ("torque_min_Nm", "min torque [N m]"),
    ("peak_power_W", "peak motor power (interval mean) [W]"),
    ("min_power_W", "min motor power (interval mean) [W]"),
    ("motor_energy_J", "motor energy, integral of positive power [J]"),
    ("braking_energy_J", "braking energy, integral of negative power [J]"),
    ("min_tension_N", "min tension [N]"),
    ("slack_fraction", "time slack [fraction]"),
    ("residual_window_s", "residual window [s]"),
    ("wall_time_s", "wall time [s]"),
)


def comparison_metrics(ds: xr.Dataset, window: float = DEFAULT_WINDOW) -> dict[str, float]:
    """The comparison metrics of one results file (SI; angles in degrees).

    * ``time_to_target_s``: time from which l stays within 0.2 % of the law's target length
      to the end of a completed run (``metrics.settle_time``; NaN if never, if the law has
      no target, or if the run stopped early);
    * ``peak_libration_deg``, ``torque_max_Nm``, ``torque_min_Nm``, ``peak_abs_v_probe_m``,
      ``final_length_m``: as :func:`tetherdyn.metrics.summarize` gives them (peaks of the
      response, from the first local minimum of the magnitude on);
    * ``peak_libration_out_of_plane_deg``: max abs of the series ``libration_out_of_plane``
      when the file has it (NaN otherwise), ``end_libration_out_of_plane_deg`` its max over
      the last ``window`` s (the amplitude left at the end);
    * ``residual_abs_v_probe_m``: mean abs(v) at the probe over the last ``window`` s of the
      run (the whole run if it is shorter; the window used is ``residual_window_s``);
    * ``peak_power_W``, ``min_power_W``: extremes of the motor power P = -Tr l'/r_D over
      the output intervals (> 0 when the motor does work on the system; the interval means
      of :func:`tetherdyn.metrics.interval_motor_power`), ``motor_energy_J`` the time
      integral of its positive part, ``braking_energy_J`` of its negative part (>= 0);
    * ``min_tension_N``: smallest tension at the reel-out point or the subsatellite;
      ``slack_fraction``: fraction of the output samples with slack somewhere.
    """
    from .config import build_scenario

    t = np.asarray(ds["time"].values, dtype=float)
    series = {str(k): np.asarray(ds[k].values) for k in ds.data_vars if ds[k].dims == ("time",)}
    goal = build_scenario(tomllib.loads(str(ds.attrs["scenario_toml"]))).control.goal_length
    s = summarize(t, series, goal)
    out: dict[str, float] = {
        "time_to_target_s": (
            settle_time(t, series["length"], goal, TARGET_TOLERANCE)
            if goal and ds.attrs.get("status") == "completed"
            else math.nan
        ),
        "final_length_m": s["final_length_m"],
        "peak_libration_deg": abs(s["peak_libration_deg"]),
        "peak_abs_v_probe_m": s["peak_abs_v_probe_m"],
        "torque_max_Nm": s["torque_max_Nm"],
        "torque_min_Nm": s["torque_min_Nm"],
    }
    if "libration_out_of_plane" in series:
        out["peak_libration_out_of_plane_deg"] = float(
            np.degrees(np.nanmax(np.abs(series["libration_out_of_plane"])))
        )
    else:
        out["peak_libration_out_of_plane_deg"] = math.nan
    used = min(window, float(t[-1] - t[0]))
    late = t >= t[-1] - used
    out["end_libration_out_of_plane_deg"] = (
        float(np.degrees(np.nanmax(np.abs(series["libration_out_of_plane"][late]))))
        if "libration_out_of_plane" in series
        else math.nan
    )
    out["residual_abs_v_probe_m"] = float(np.mean(np.abs(series["v_probe"][late])))
    out["residual_window_s"] = used
    p = interval_motor_power(
        t, series["length"], series["torque_mean"], float(ds.attrs["param.system.drum_radius"])
    )
    dt = np.diff(t)
    out["peak_power_W"] = float(np.nanmax(p))
    out["min_power_W"] = float(np.nanmin(p))
    out["motor_energy_J"] = float(np.sum(np.maximum(p, 0.0) * dt))
    out["braking_energy_J"] = float(np.sum(np.maximum(-p, 0.0) * dt))
    out["min_tension_N"] = float(
        min(np.nanmin(series["tension_reelout"]), np.nanmin(series["tension_subsatellite"]))
    )
    out["slack_fraction"] = float(np.mean(series["slack"] > 0))
    return out


# ----------------------------------------------------------------------------- running


@dataclass
class RunOutcome:
    """What one run of a comparison gave: its record from ``sweep.run_case`` and metrics."""

    label: str
    law: str
    path: Path
    record: dict[str, Any]
    metrics: dict[str, float] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        """The run's row of the comparison table (the ``COLUMNS`` names)."""
        row: dict[str, Any] = {
            "label": self.label,
            "law": self.law,
            "status": self.record.get("status", "error"),
            "wall_time_s": self.record.get("wall_time_s", math.nan),
        }
        for name, _ in COLUMNS:
            if name not in row:
                row[name] = self.metrics.get(name, math.nan)
        return row


@dataclass
class Comparison:
    """What :func:`compare` wrote: the runs, the two tables and the figures."""

    runs: list[RunOutcome]
    table_md: Path
    table_csv: Path
    figures: list[Path]


def compare(
    spec: CompareSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
    plot: bool = True,
) -> Comparison:
    """Run every case of ``spec``; write ``out/runs/<label>.nc``, the tables and the figures.

    In this process one after another by default; on Dask with ``scheduler`` (an existing
    cluster) or ``workers`` (a local cluster of that many processes), through the same
    helpers as `tetherdyn sweep`.  A run that fails is recorded as such in the table; the
    metrics of the others are computed from their results files.
    """
    from .results import open_results
    from .sweep import run_case

    built = build_runs(spec)
    folder = Path(out)
    runs_dir = folder / RUNS_DIR
    runs_dir.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _line: None)
    jobs = [(run, sc, (runs_dir / f"{slugify(run.label)}.nc").resolve()) for run, sc in built]
    for _, _, path in jobs:  # a file of an earlier comparison must not stand in for a run
        path.unlink(missing_ok=True)
    records: dict[str, dict[str, Any]] = {}
    n = len(jobs)
    if scheduler is None and workers is None:
        for i, (run, sc, path) in enumerate(jobs, 1):
            say(f"compare: [{i}/{n}] {run.label}: running ({sc.control.law})")
            rec = run_case(sc.to_dict(), str(path))
            records[run.label] = rec
            say(_done_line(i, n, run.label, rec))
    else:
        from distributed import as_completed

        from .sweep import connect

        with connect(scheduler, workers) as client:
            futures = {
                client.submit(run_case, sc.to_dict(), str(path), pure=False): run.label
                for run, sc, path in jobs
            }
            say(f"compare: {n} runs submitted to {client.scheduler.address}")
            for i, fut in enumerate(as_completed(list(futures)), 1):
                label = futures[fut]
                try:
                    rec = fut.result()
                except Exception as exc:  # a lost worker: recorded, the others go on
                    rec = {"status": "error", "message": " ".join(str(exc).split())}
                records[label] = rec
                say(_done_line(i, n, label, rec))
    outcomes = []
    for run, sc, path in jobs:
        rec = records[run.label]
        o = RunOutcome(run.label, sc.control.law, path, rec)
        if rec.get("run_file") and path.exists():
            o.metrics = comparison_metrics(open_results(path), spec.window)
        outcomes.append(o)
    md, csv_path = write_tables(outcomes, folder, spec)
    figures = draw_figures(outcomes, folder, spec.scenario) if plot else []
    return Comparison(outcomes, md, csv_path, figures)


def draw_figures(outcomes: Sequence[RunOutcome], folder: Path, title: str = "") -> list[Path]:
    """The overlaid figures of the runs that wrote a results file (read back from it)."""
    from .plotting_compare import plot_comparison
    from .results import open_results

    runs = [(o.label, open_results(o.path)) for o in outcomes if o.metrics]
    return plot_comparison(runs, folder, title) if runs else []


def _done_line(i: int, n: int, label: str, rec: dict[str, Any]) -> str:
    status = rec.get("status", "error")
    wall = rec.get("wall_time_s", math.nan)
    msg = f": {rec['message']}" if rec.get("message") and status != "completed" else ""
    return f"compare: [{i}/{n}] {label}: {status} in {wall:.1f} s{msg}"


def _fmt(v: Any) -> str:
    """4 significant digits, positional from 1e-3 to 1e7 (n/a for NaN)."""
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


def write_tables(
    outcomes: Sequence[RunOutcome], folder: Path, spec: CompareSpec
) -> tuple[Path, Path]:
    """``comparison.csv`` (full precision) and ``comparison.md`` (4 significant digits)."""
    from .atomic import atomic_write

    rows = [o.row() for o in outcomes]
    names = [c for c, _ in COLUMNS]
    csv_path = folder / TABLE_CSV

    def _csv(tmp: str) -> None:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for r in rows:
                w.writerow([r[c] for c in names])

    atomic_write(csv_path, _csv)
    lines = [
        f"# Comparison on `{spec.scenario}`",
        "",
        f"Shared overrides: {', '.join(f'`{o}`' for o in spec.overrides) or 'none'}; "
        f"residual window: the last {spec.window:g} s of each run (or the whole run); "
        "motor power P = -Tr l'/r_D (> 0 when the motor does work on the system), "
        "its mean over each output interval.",
        "",
        "| " + " | ".join(h for _, h in COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r[c]) for c in names) + " |")
    lines.append("")
    for o in outcomes:
        extra = "; ".join(f"`{x}`" for x in spec.overrides_without_control())
        run_set = "; ".join(
            f"`{x}`" for x in next(r for r in spec.runs if r.label == o.label).overrides
        )
        lines.append(
            f"* {o.label}: {run_set or 'the scenario as it is'}{'; ' + extra if extra else ''}"
        )
    md_path = folder / TABLE_MD
    text = "\n".join(lines) + "\n"
    atomic_write(md_path, lambda tmp: Path(tmp).write_text(text))
    return md_path, csv_path


def print_progress(line: str) -> None:
    """Progress lines go to stderr (the CLI's default)."""
    print(line, file=sys.stderr, flush=True)


__all__ = [
    "COLUMNS",
    "CompareRun",
    "CompareSpec",
    "Comparison",
    "RunOutcome",
    "build_runs",
    "compare",
    "comparison_metrics",
    "draw_figures",
    "read_compare",
    "spec_from_laws",
]
