"""Parameter sweeps and Monte Carlo campaigns on ``dask.distributed``.

A sweep file (TOML) names a base scenario, overrides for every case and the axes to
vary::

    base = "deploy"                 # a built-in scenario or a path to a scenario file
    [set]                           # overrides for every case, same keys as `run --set`
    "run.duration" = 3600
    [sweep]
    mode = "grid"                   # grid (product) | zip | monte_carlo
    [sweep.axes]
    "control.a2" = [0.001, 0.004]                         # a list
    "control.k" = { start = 0.5, stop = 2.0, num = 4 }    # a range (both ends included)
    [output]
    keep_runs = false               # true: keep each case's results file in OUT/runs/

Every case is built and validated before any runs.  The cases run as Dask tasks (one
task per case, a pure function of the case's scenario dict), on a ``LocalCluster`` sized
to the machine or on an existing scheduler.  Each finished case is appended to
``OUT/cases.jsonl`` as it finishes, keyed by a hash of its full scenario, so re-running
the same campaign skips the cases already done.  The per-case metrics
(:func:`tetherdyn.metrics.summarize`, status, message, wall time) are gathered into an
:class:`xarray.Dataset` (``OUT/sweep.nc``, plus the same table as ``OUT/sweep.csv``).
"""

from __future__ import annotations

import contextlib
import csv
import difflib
import hashlib
import io
import itertools
import json
import math
import os
import socket
import sys
import time
import tomllib
import uuid
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import __version__
from .errors import ConfigError, TetherdynError

# numpy, the scenario layer, Dask and xarray are imported where used: `import tetherdyn`
# (which exports :func:`sweep`) stays light.
if TYPE_CHECKING:
    import numpy as np
    import xarray as xr
    from distributed import Client

    from .config import Scenario

MODES = ("grid", "zip", "monte_carlo")
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "sd")}
RANGE_KEYS = ("start", "stop", "num")

FORMAT_NAME = "tetherdyn-sweep"
FORMAT_VERSION = 1

#: Most cases a campaign may have (every case is built and validated before any runs).
MAX_CASES = 100_000

#: File names inside a sweep's output folder.
RECORDS_FILE = "cases.jsonl"
DATASET_FILE = "sweep.nc"
TABLE_FILE = "sweep.csv"
RUNS_DIR = "runs"

#: Status of a case that has not finished (only in a campaign stopped early).
PENDING = "pending"

_METRIC_NAMES = {
    "final_length_m": "final deployed length",
    "peak_libration_deg": "libration angle at its largest magnitude",
    "peak_libration_time_s": "time of the peak libration",
    "peak_abs_u_subsatellite_m": "peak |u - u_e| at the subsatellite",
    "late_abs_u_subsatellite_m": "peak |u - u_e| at the subsatellite over the last quarter",
    "peak_abs_v_probe_m": "peak |v| at the probe",
    "late_abs_v_probe_m": "peak |v| at the probe over the last quarter",
    "torque_min_Nm": "minimum drum torque",
    "torque_max_Nm": "maximum drum torque",
    "torque_steady_Nm": "mean drum torque over the last quarter",
    "torque_min_60s_mean_Nm": "minimum of the 60-s mean drum torque",
    "slack": "tether went slack (strain <= 0) at some time: 1, else 0",
    "reeling_mean_libration_deg": "mean libration while |l'| > 0.1 m/s",
    "strain_ratio_probe_max": "peak ratio of the transverse to the total strain at the probe",
    "initial_libration_out_of_plane_deg": "initial |phi|, the out-of-plane libration (3-D runs)",
    "peak_libration_out_of_plane_deg": "largest |phi| over the run, the start included (3-D runs)",
    "late_libration_out_of_plane_deg": "largest |phi| over the last quarter (3-D runs)",
    "eq16_max_relative_error": "largest relative error of the mission-function balance, Eq. (16)",
    "energy_balance_error": "largest residual of the energy balance over the energy of the motion",
    "wall_time_s": "wall time of the run",
}


class SweepError(TetherdynError, RuntimeError):
    """A campaign that could not finish (its scheduler or cluster was lost)."""


# ----------------------------------------------------------------------------- sweep files


@dataclass(frozen=True)
class Axis:
    """One swept scenario key: explicit ``values`` (list or range) or a ``distribution``."""

    key: str
    values: tuple[Any, ...] = ()
    distribution: tuple[str, float, float] | None = None  # (name, first, second parameter)

    def describe(self) -> str:
        if self.distribution is not None:
            name, a, b = self.distribution
            p1, p2 = DISTRIBUTIONS[name]
            return f"{name}({p1}={a:g}, {p2}={b:g})"
        return f"{len(self.values)} values"


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, checked sweep file (the cases are built by :func:`build_cases`)."""

    base: str
    overrides: dict[str, Any]
    mode: str
    axes: tuple[Axis, ...]
    samples: int | None = None
    seed: int | None = None
    keep_runs: bool = False
    name: str = "sweep"
    text: str = ""

    @property
    def axis_keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.axes)


def _suggest(key: str, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(key, list(choices), n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _flatten(table: Mapping[str, Any], prefix: str, leaf: Callable[[Any], bool]) -> dict[str, Any]:
    """``{"control": {"a2": x}}`` -> ``{"control.a2": x}`` (unquoted dotted TOML keys)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not leaf(v):
            out.update(_flatten(v, key + ".", leaf))
        else:
            out[key] = v
    return out


def _is_axis_table(v: dict[str, Any]) -> bool:
    return "distribution" in v or any(k in v for k in RANGE_KEYS)


def _check_scenario_key(key: str, where: str) -> None:
    from .config import valid_keys

    keys = [k for k in valid_keys() if k != "name"]
    if key not in keys:
        raise ConfigError(f"{where}{key}", f"unknown scenario key{_suggest(key, keys)}")


def _parse_axis(key: str, value: Any, mode: str) -> Axis:
    import numpy as np

    where = f"sweep.axes.{key}"
    _check_scenario_key(key, "sweep.axes.")
    if isinstance(value, list):
        if not value:
            raise ConfigError(where, "empty list: give at least one value")
        return Axis(key, values=tuple(value))
    if isinstance(value, dict) and "distribution" in value:
        if mode != "monte_carlo":
            raise ConfigError(
                where, f'a distribution needs mode = "monte_carlo" (mode is {mode!r})'
            )
        name = value["distribution"]
        if name not in DISTRIBUTIONS:
            raise ConfigError(
                f"{where}.distribution",
                f"unknown distribution {name!r}{_suggest(str(name), list(DISTRIBUTIONS))}; "
                f"one of {', '.join(DISTRIBUTIONS)}",
            )
        params = DISTRIBUTIONS[name]
        for k in value:
            if k != "distribution" and k not in params:
                raise ConfigError(
                    f"{where}.{k}",
                    f"unknown key of a {name} distribution (keys: {', '.join(params)})",
                )
        for k in params:
            if k not in value:
                raise ConfigError(
                    f"{where}.{k}", f"missing: a {name} distribution needs {' and '.join(params)}"
                )
            if not _is_number(value[k]) or not math.isfinite(value[k]):
                raise ConfigError(f"{where}.{k}", f"must be a finite number (got {value[k]!r})")
        a, b = float(value[params[0]]), float(value[params[1]])
        if name == "uniform" and not a < b:
            raise ConfigError(f"{where}.high", f"must be greater than low = {a:g} (got {b:g})")
        if name == "normal" and not b > 0:
            raise ConfigError(f"{where}.sd", f"must be > 0 (got {b:g})")
        return Axis(key, distribution=(name, a, b))
    if isinstance(value, dict) and any(k in value for k in RANGE_KEYS):
        if mode == "monte_carlo":
            raise ConfigError(
                where,
                'a range is for grid and zip; in monte_carlo use { distribution = "uniform", low = .., high = .. } or a list',
            )
        for k in value:
            if k not in RANGE_KEYS:
                raise ConfigError(f"{where}.{k}", "unknown key of a range (keys: start, stop, num)")
        for k in RANGE_KEYS:
            if k not in value:
                raise ConfigError(f"{where}.{k}", "missing: a range needs start, stop and num")
            if not _is_number(value[k]) or not math.isfinite(value[k]):
                raise ConfigError(f"{where}.{k}", f"must be a finite number (got {value[k]!r})")
        num = value["num"]
        if not isinstance(num, int) or not 1 <= num <= MAX_CASES:
            raise ConfigError(
                f"{where}.num", f"must be a whole number from 1 to {MAX_CASES} (got {num!r})"
            )
        grid = np.linspace(float(value["start"]), float(value["stop"]), num)
        return Axis(key, values=tuple(float(x) for x in grid))
    if isinstance(value, dict):
        raise ConfigError(
            where,
            "a table must be a range { start, stop, num } or a distribution { distribution = .. }",
        )
    raise ConfigError(
        where,
        f"a single value ({value!r}) is not an axis: give a list or a range, or put it in [set]",
    )


def read_sweep(source: str | Path | Mapping[str, Any]) -> SweepSpec:
    """Parse and check a sweep file (path) or its table (a dict, as TOML would give).

    A relative ``base`` path is looked up beside the sweep file first.  Raises
    :class:`ConfigError` naming the offending key.
    """
    text = ""
    folder = Path.cwd()
    name = "sweep"
    if isinstance(source, Mapping):
        data = dict(source)
    else:
        path = Path(source)
        if not path.exists():
            raise ConfigError("sweep", f"no such file: {path}")
        from .config import read_text_file

        text = read_text_file(path, "sweep", "sweep file (TOML)")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("sweep", f"{path}: invalid TOML: {exc}") from None
        folder = path.resolve().parent
        name = path.stem
    top = ("base", "set", "sweep", "output")
    for key in data:
        if key not in top:
            hint = _suggest(key, top)
            if not hint and key in ("system", "initial", "control", "numerics", "run"):
                hint = f' (scenario keys go in [set], e.g. "{key}.<key>" = value)'
            raise ConfigError(
                key, f"unknown key of the sweep file{hint}; keys are {', '.join(top)}"
            )
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise ConfigError("base", "missing: name a built-in scenario or a scenario file")
    if base.endswith(".toml") and not Path(base).is_absolute() and (folder / base).exists():
        base = str(folder / base)
    overrides = data.get("set", {})
    if not isinstance(overrides, dict):
        raise ConfigError("set", "must be a table of scenario keys")
    overrides = _flatten(overrides, "", lambda v: False)
    for key in overrides:
        if key != "name":
            _check_scenario_key(key, "set.")
    table = data.get("sweep")
    if not isinstance(table, dict):
        raise ConfigError("sweep", "missing: a [sweep] table with mode and [sweep.axes]")
    allowed = ("mode", "samples", "seed", "axes")
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"sweep.{key}",
                f"unknown key{_suggest(key, allowed)}; keys are {', '.join(allowed)}",
            )
    mode = table.get("mode", "grid")
    if mode not in MODES:
        raise ConfigError(
            "sweep.mode",
            f"unknown mode {mode!r}{_suggest(str(mode), MODES)}; one of {', '.join(MODES)}",
        )
    samples = table.get("samples")
    seed = table.get("seed")
    if mode == "monte_carlo":
        if samples is None:
            raise ConfigError("sweep.samples", "missing: monte_carlo needs the number of samples")
        if (
            not isinstance(samples, int)
            or isinstance(samples, bool)
            or not 1 <= samples <= MAX_CASES
        ):
            raise ConfigError(
                "sweep.samples", f"must be a whole number from 1 to {MAX_CASES} (got {samples!r})"
            )
        seed = 0 if seed is None else seed
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ConfigError("sweep.seed", f"must be a whole number >= 0 (got {seed!r})")
    else:
        for key, val in (("samples", samples), ("seed", seed)):
            if val is not None:
                raise ConfigError(
                    f"sweep.{key}", f'only for mode = "monte_carlo" (mode is {mode!r})'
                )
    raw_axes = table.get("axes")
    if raw_axes is None or (isinstance(raw_axes, dict) and not raw_axes):
        raise ConfigError("sweep.axes", "no axes: give at least one scenario key to vary")
    if not isinstance(raw_axes, dict):
        raise ConfigError("sweep.axes", "must be a table of scenario keys")
    axes = tuple(_parse_axis(k, v, mode) for k, v in _flatten(raw_axes, "", _is_axis_table).items())
    if mode == "grid" and math.prod(len(a.values) for a in axes) > MAX_CASES:
        shape = " x ".join(str(len(a.values)) for a in axes)
        raise ConfigError(
            "sweep.axes",
            f"a grid of {shape} cases is more than the {MAX_CASES} a campaign may have",
        )
    if mode == "zip":
        sizes = {a.key: len(a.values) for a in axes}
        if len(set(sizes.values())) > 1:
            listed = ", ".join(f"{k} has {n}" for k, n in sizes.items())
            raise ConfigError("sweep.axes", f"zip needs axes of equal length: {listed}")
    out_table = data.get("output", {})
    if not isinstance(out_table, dict):
        raise ConfigError("output", "must be a table (keep_runs)")
    for key in out_table:
        if key != "keep_runs":
            raise ConfigError(
                f"output.{key}",
                'unknown key of the sweep file\'s [output] (keep_runs); scenario output keys go in [set], e.g. "output.interval" = 10',
            )
    keep = out_table.get("keep_runs", False)
    if not isinstance(keep, bool):
        raise ConfigError("output.keep_runs", f"must be true or false (got {keep!r})")
    return SweepSpec(
        base=base,
        overrides=overrides,
        mode=mode,
        axes=axes,
        samples=samples,
        seed=seed,
        keep_runs=keep,
        name=name,
        text=text,
    )


# ----------------------------------------------------------------------------- cases


@dataclass(frozen=True)
class Case:
    """One run of a campaign."""

    number: int  # position in the campaign, 0-based
    index: tuple[int, ...]  # grid: index along each axis; zip and monte_carlo: (number,)
    values: dict[str, Any]  # axis key -> value (as given or sampled)
    scenario: Scenario
    data: dict[str, Any]  # the scenario as a plain dict (what the task receives)
    key: str  # hash of the full scenario (and the tetherdyn version)

    def describe(self) -> str:
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.values.items())


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else repr(v) if isinstance(v, str) else str(v)


def case_key(scenario: Scenario) -> str:
    """Hash of everything that determines a case's results (the name is left out)."""
    d = scenario.to_dict()
    d.pop("name", None)
    text = json.dumps({"tetherdyn": __version__, "scenario": d}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _axis_rng(seed: int, key: str) -> np.random.Generator:
    import numpy as np

    # one stream per axis, so adding an axis leaves the others' samples unchanged
    return np.random.default_rng(
        np.random.SeedSequence(seed, spawn_key=(zlib.crc32(key.encode()),))
    )


def _samples(axis: Axis, seed: int, n: int) -> list[Any]:
    rng = _axis_rng(seed, axis.key)
    if axis.distribution is not None:
        name, a, b = axis.distribution
        draws = rng.uniform(a, b, n) if name == "uniform" else rng.normal(a, b, n)
        return [float(x) for x in draws]
    picks = rng.integers(0, len(axis.values), n)
    return [axis.values[int(i)] for i in picks]


def case_values(spec: SweepSpec) -> list[tuple[tuple[int, ...], dict[str, Any]]]:
    """``(index, {axis key: value})`` of every case, in campaign order."""
    keys = spec.axis_keys
    if spec.mode == "grid":
        ranges = [range(len(a.values)) for a in spec.axes]
        return [
            (idx, {a.key: a.values[i] for a, i in zip(spec.axes, idx, strict=True)})
            for idx in itertools.product(*ranges)
        ]
    if spec.mode == "zip":
        n = len(spec.axes[0].values)
        return [((i,), {a.key: a.values[i] for a in spec.axes}) for i in range(n)]
    assert spec.samples is not None and spec.seed is not None
    columns = {a.key: _samples(a, spec.seed, spec.samples) for a in spec.axes}
    return [((i,), {k: columns[k][i] for k in keys}) for i in range(spec.samples)]


def build_cases(spec: SweepSpec) -> list[Case]:
    """Every case of the campaign, each built and validated (nothing runs here).

    Raises :class:`ConfigError` for the first refused case, naming the case and the key.
    """
    from .config import apply_overrides, build_scenario, read_toml

    try:
        base = read_toml(spec.base)
    except ConfigError as exc:
        raise ConfigError("base", exc.reason) from None
    try:
        common = apply_overrides(base, spec.overrides)
    except ConfigError as exc:
        raise ConfigError(exc.key, f"{exc.reason} (in [set])") from None
    cases = []
    for number, (index, values) in enumerate(case_values(spec)):
        try:
            scenario = build_scenario(apply_overrides(common, values))
        except ConfigError as exc:
            desc = ", ".join(f"{k}={_fmt(v)}" for k, v in values.items())
            raise ConfigError(exc.key, f"{exc.reason} [case {number}: {desc}]") from None
        cases.append(Case(number, index, values, scenario, scenario.to_dict(), case_key(scenario)))
    return cases


# ----------------------------------------------------------------------------- the task


def run_case(data: dict[str, Any], run_file: str | None = None) -> dict[str, Any]:
    """Run one case: a pure function of its scenario dict -> its metrics (the Dask task).

    Never raises: any failure comes back as ``status = "error"`` with the message, so one
    bad case cannot stop a campaign.  ``run_file``: also save the full results there.
    """
    from .config import build_scenario
    from .simulate import simulate

    t0 = time.perf_counter()
    out: dict[str, Any] = {
        "status": "error",
        "message": "",
        "wall_time_s": math.nan,
        "metrics": {},
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }
    try:
        result = simulate(build_scenario(data))
        out["status"], out["message"] = result.status, result.message
        out["wall_time_s"] = float(result.attrs["wall_time_s"])
        try:
            out["metrics"] = {k: float(v) for k, v in result.summary().items()}
        except Exception as exc:  # a run that stopped at once may have too few samples
            out["message"] = _one_line(f"{result.message}; no metrics: {type(exc).__name__}: {exc}")
        if run_file:
            from .results import save

            save(result, run_file)
            out["run_file"] = run_file
    except Exception as exc:
        out["status"] = "error"
        out["message"] = _one_line(f"{type(exc).__name__}: {exc}")
        if not math.isfinite(out["wall_time_s"]):
            out["wall_time_s"] = time.perf_counter() - t0
    return out


def _one_line(text: str) -> str:
    return " ".join(text.split())


# ----------------------------------------------------------------------------- records


def load_records(path: str | Path) -> dict[str, dict[str, Any]]:
    """The finished cases recorded in ``cases.jsonl``, by case key (last record wins).

    A line cut short by a killed process is skipped.
    """
    path = Path(path)
    out: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return out
    with path.open() as fh:
        for line in fh:
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and "key" in rec:
                out[rec["key"]] = rec
    return out


class _Recorder:
    """Appends one JSON line per finished case, flushed and synced as it comes."""

    def __init__(self, path: Path | None) -> None:
        self.fh: io.TextIOWrapper | None = None
        if path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        cut = path.exists() and path.stat().st_size > 0 and not path.read_bytes().endswith(b"\n")
        self.fh = path.open("a")
        if cut:  # a killed writer left half a line: start a fresh one
            self.fh.write("\n")

    def write(self, record: dict[str, Any]) -> None:
        if self.fh is None:
            return
        self.fh.write(json.dumps(record) + "\n")
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()


# ----------------------------------------------------------------------------- progress


class _Progress:
    """Cases done, failed, rate and time left: a tqdm bar on a terminal, else a line now and then."""

    def __init__(self, total: int, done: int, mode: bool | None, interval: float = 15.0) -> None:
        tty = sys.stderr.isatty()
        self.enabled = tty if mode is None else mode
        self.total, self.done, self.start_done = total, done, done
        self.failed = 0
        self.t0 = self.last = time.monotonic()
        self.interval = interval
        self.bar: Any = None
        if self.enabled and tty:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                initial=done,
                unit="case",
                desc="sweep",
                file=sys.stderr,
                dynamic_ncols=True,
            )
            self.bar.set_postfix(failed=0)

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)
        elif self.enabled and time.monotonic() - self.last >= self.interval:
            self.line()

    def line(self) -> None:
        self.last = now = time.monotonic()
        new = self.done - self.start_done
        rate = new / (now - self.t0) * 60 if now > self.t0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        print(
            f"sweep: {self.done}/{self.total} cases done ({self.failed} failed), "
            f"{rate:.1f} cases/min, about {left:.1f} min left",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled and self.done > self.start_done:
            self.line()


# ----------------------------------------------------------------------------- running


#: Dask settings of the local cluster's workers.  The statistical profiler (every 10 ms),
#: the event-loop tick (20 ms) and the monitors (100 / 500 ms) each take the GIL from the
#: running case; together they slow a case by 10-20 %.  (A cluster of your own, passed as
#: ``client=`` or ``--scheduler``, keeps its own settings: set them in its configuration,
#: e.g. ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False`` for its workers.)
LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


def default_workers() -> int:
    """One worker per available core."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def connect(
    scheduler: str | None = None, workers: int | None = None, client: Client | None = None
) -> Iterator[Client]:
    """A Dask client: ``client`` as given, one of the scheduler at ``scheduler``, or of a
    new ``LocalCluster`` (processes, one thread each, ``workers`` of them; default one per core)."""
    if client is not None:
        yield client
        return
    import logging

    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise ConfigError("--workers", "sizes the local cluster only; not with --scheduler")
        try:
            c = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(
                "--scheduler", f"cannot connect to {scheduler}: {_one_line(str(exc))}"
            ) from None
        with c:
            yield c
        return
    import dask

    n = workers or default_workers()
    if n < 1:
        raise ConfigError("--workers", f"must be >= 1 (got {n})")
    with (
        dask.config.set(LOCAL_WORKER_CONFIG),
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


@dataclass
class Campaign:
    """What one call of :func:`sweep` did (``Dataset.attrs`` carries the totals)."""

    run_id: str
    cases: int = 0
    resumed: int = 0
    computed: int = 0
    failed: int = 0
    pending: int = 0
    wall_time_s: float = 0.0  # the whole call: building, cluster start, computing, writing
    compute_time_s: float = 0.0  # from the first submission to the last result

    @property
    def cases_per_minute(self) -> float:
        """Throughput of the computing phase (cluster start-up left out)."""
        t = self.compute_time_s
        return self.computed / t * 60 if t > 0 else math.nan


def sweep(
    spec: str | Path | Mapping[str, Any] | SweepSpec,
    out: str | Path | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    client: Client | None = None,
    progress: bool | None = None,
    max_cases: int | None = None,
    retry_failed: bool = False,
    retries: int = 2,
    on_case: Callable[[Case, dict[str, Any]], None] | None = None,
) -> xr.Dataset:
    """Run a campaign and return its per-case summary as an :class:`xarray.Dataset`.

    ``spec``: a sweep file, its table (dict) or a :class:`SweepSpec`.  ``out``: folder for
    ``cases.jsonl`` (the record that makes a re-run resume), ``sweep.nc``, ``sweep.csv``
    and, with ``output.keep_runs``, ``runs/``; ``None`` keeps nothing.  ``scheduler``: the
    address of a running Dask scheduler; else a ``LocalCluster`` of ``workers`` processes
    (default one per core), or ``client`` if given.  ``progress``: ``None`` shows a bar on a
    terminal.  ``max_cases``: compute at most this many new cases, then stop (the rest
    stays ``pending``; a re-run continues).  ``retry_failed``: recompute recorded cases
    that did not complete.  ``retries``: passed to ``Client.submit`` (a task whose worker
    dies is rescheduled by the scheduler besides, up to ``distributed.scheduler.allowed-failures``).
    ``on_case(case, record)`` is called as each case finishes.

    Grid campaigns have the axes as dimensions; zip and monte_carlo ones a ``case``
    dimension with the values as coordinates along it.  ``ds.attrs`` has the totals of this
    call (``computed``, ``resumed``, ``run_id``, ``cases_per_minute``, ``compute_time_s``
    and ``call_wall_time_s``, the whole call but writing the files).  Ctrl-C keeps every
    finished case (and writes the table so far).
    """
    t0 = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        spec = read_sweep(spec)
    cases = build_cases(spec)
    folder = Path(out) if out is not None else None
    records: dict[str, dict[str, Any]] = (
        load_records(folder / RECORDS_FILE) if folder is not None else {}
    )
    todo: list[Case] = []
    seen: set[str] = set()
    for case in cases:
        rec = records.get(case.key)
        done = rec is not None and (not retry_failed or rec.get("status") == "completed")
        if not done and case.key not in seen:
            seen.add(case.key)
            todo.append(case)
    campaign = Campaign(run_id=uuid.uuid4().hex, cases=len(cases))
    campaign.resumed = len({c.key for c in cases} - seen)
    if max_cases is not None:
        todo = todo[: max(0, max_cases)]
    if todo:
        try:
            _compute(
                spec,
                todo,
                folder,
                records,
                campaign,
                scheduler,
                workers,
                client,
                progress,
                retries,
                on_case,
            )
        except (KeyboardInterrupt, SweepError):
            if folder is not None and records:  # the table so far (the rest "pending")
                write(dataset(spec, cases, records), folder)
            raise
    campaign.wall_time_s = time.perf_counter() - t0
    ds = dataset(spec, cases, records)
    campaign.failed = int(ds.attrs["failed"])
    campaign.pending = int(ds.attrs["pending"])
    ds.attrs.update(
        run_id=campaign.run_id,
        computed=campaign.computed,
        resumed=campaign.resumed,
        call_wall_time_s=campaign.wall_time_s,
        compute_time_s=campaign.compute_time_s,
        cases_per_minute=campaign.cases_per_minute,
    )
    if folder is not None:
        write(ds, folder)
    return ds


def _compute(
    spec: SweepSpec,
    todo: list[Case],
    folder: Path | None,
    records: dict[str, dict[str, Any]],
    campaign: Campaign,
    scheduler: str | None,
    workers: int | None,
    client: Client | None,
    progress: bool | None,
    retries: int,
    on_case: Callable[[Case, dict[str, Any]], None] | None,
) -> None:
    from distributed import KilledWorker, as_completed

    run_dir = folder / RUNS_DIR if folder is not None and spec.keep_runs else None
    recorder: _Recorder | None = None
    bar: _Progress | None = None
    lost: list[str] = []
    try:
        with connect(scheduler, workers, client) as c:
            if run_dir is not None:
                run_dir.mkdir(parents=True, exist_ok=True)
            recorder = _Recorder(folder / RECORDS_FILE if folder is not None else None)
            bar = _Progress(campaign.resumed + len(todo), campaign.resumed, progress)
            if not c.scheduler_info().get("workers") and bar.enabled:
                print("sweep: the scheduler has no workers yet; waiting", file=sys.stderr)
            by_key = {case.key: case for case in todo}
            t_submit = time.perf_counter()
            futures = []
            for case in todo:
                run_file = (
                    str((run_dir / f"case{case.number:05d}_{case.key[:12]}.nc").resolve())
                    if run_dir is not None
                    else None
                )
                futures.append(
                    c.submit(
                        run_case,
                        case.data,
                        run_file,
                        key=f"tetherdyn-case-{case.key[:16]}-{campaign.run_id[:8]}",
                        retries=retries,
                    )
                )
            key_of = {f.key: case.key for f, case in zip(futures, todo, strict=True)}
            for fut in as_completed(futures):
                case = by_key[key_of[fut.key]]
                try:
                    res = fut.result()
                except KilledWorker as exc:  # the case itself keeps killing workers
                    res = {
                        "status": "error",
                        "message": _one_line(f"worker lost on every try: {exc}"),
                        "wall_time_s": math.nan,
                        "metrics": {},
                    }
                except Exception:  # the scheduler or the connection went away: not recorded
                    lost.append(case.key)
                    continue
                finally:
                    fut.release()
                rec = {
                    "key": case.key,
                    "case": case.number,
                    "values": case.values,
                    **res,
                    "run_id": campaign.run_id,
                    "finished": time.time(),
                }
                recorder.write(rec)
                records[case.key] = rec
                campaign.computed += 1
                bar.update(rec["status"] != "completed")
                campaign.compute_time_s = time.perf_counter() - t_submit
                if on_case is not None:
                    on_case(case, rec)
    finally:
        if bar is not None:
            bar.close()
        if recorder is not None:
            recorder.close()
    if lost:
        raise SweepError(
            f"{len(lost)} case(s) did not finish (the cluster or the connection was lost); "
            "re-run the same command to resume"
        )


# ----------------------------------------------------------------------------- the Dataset

#: The headline metric: the time from which the deployed length stays within 0.2 % of its
#: target to the end of the run (s; NaN: never), the settle time that `tetherdyn run` and
#: the paper report give.  The first metric of the table and the first figure of a plot.
DEFAULT_METRIC = "settle_time_0.2pct_s"

#: Order of the metrics in the Dataset and the table: the settle times (the headline one
#: first, then by tolerance), then the rest as :func:`tetherdyn.metrics.summarize` names them.
METRIC_ORDER = (
    DEFAULT_METRIC,
    "settle_time_1pct_s",
    "settle_time_0.5pct_s",
    "settle_time_0.1pct_s",
    *_METRIC_NAMES,
)


def metric_units(name: str) -> str:
    """Units of a metric, from its name's suffix."""
    for suffix, unit in (("_Nm", "N m"), ("_deg", "deg"), ("_s", "s"), ("_m", "m")):
        if name.endswith(suffix):
            return unit
    return "1"


def _metric_long_name(name: str) -> str:
    if name in _METRIC_NAMES:
        return _METRIC_NAMES[name]
    if name.startswith("settle_time_"):
        tol = name[len("settle_time_") : -len("pct_s")]
        return f"time from which |l - l_m| <= {tol}% of l_m holds to the end (NaN: never)"
    return name


def _field_info(key: str) -> tuple[str, str]:
    """(units, description) of a scenario key."""
    from .config import field_info

    info = field_info(key)
    unit = (info.json_schema_extra or {}).get("unit", "1")  # type: ignore[union-attr]
    return str(unit) if unit else "1", info.description or key


def _lookup(data: dict[str, Any], key: str) -> Any:
    sec, name = key.split(".", 1)
    return data.get(sec, {}).get(name)


def _coordinate(values: list[Any]) -> np.ndarray:
    import numpy as np

    if all(_is_number(v) for v in values):
        return np.asarray(values, dtype=float)
    if all(isinstance(v, str) for v in values):
        return np.asarray(values, dtype=str)
    return np.asarray([json.dumps(v) for v in values], dtype=str)


def dataset(
    spec: SweepSpec, cases: list[Case], records: Mapping[str, Mapping[str, Any]]
) -> xr.Dataset:
    """The per-case table as a Dataset (axes as dimensions for grid, else ``case``)."""
    import numpy as np
    import xarray as xr

    names: list[str] = []
    for case in cases:
        for m in records.get(case.key, {}).get("metrics", {}):
            if m not in names:
                names.append(m)
    order = {m: i for i, m in enumerate(METRIC_ORDER)}
    names.sort(key=lambda m: (order.get(m, len(order)), m))
    if spec.mode == "grid":
        dims: tuple[str, ...] = spec.axis_keys
        shape: tuple[int, ...] = tuple(len(a.values) for a in spec.axes)
    else:
        dims, shape = ("case",), (len(cases),)
    metrics = {m: np.full(shape, np.nan) for m in names}
    wall = np.full(shape, np.nan)
    status = np.full(shape, PENDING, dtype=object)
    message = np.full(shape, "", dtype=object)
    keys = np.full(shape, "", dtype=object)
    number = np.zeros(shape, dtype=np.int64)
    run_file = np.full(shape, "", dtype=object)
    for case in cases:
        at = case.index
        number[at], keys[at] = case.number, case.key
        rec = records.get(case.key)
        if rec is None:
            continue
        status[at], message[at] = rec.get("status", "error"), rec.get("message", "")
        wall[at] = float(rec.get("wall_time_s", math.nan))
        run_file[at] = rec.get("run_file", "") or ""
        for m, v in rec.get("metrics", {}).items():
            metrics[m][at] = float(v)
    data_vars: dict[str, Any] = {}
    for m in names:
        data_vars[m] = (
            dims,
            metrics[m],
            {"units": metric_units(m), "long_name": _metric_long_name(m)},
        )
    data_vars["wall_time_s"] = (
        dims,
        wall,
        {"units": "s", "long_name": _METRIC_NAMES["wall_time_s"]},
    )
    data_vars["status"] = (
        dims,
        status.astype(str),
        {"long_name": "completed, diverged, stopped, error (an exception) or pending"},
    )
    data_vars["message"] = (dims, message.astype(str), {"long_name": "why a case did not complete"})
    data_vars["case_key"] = (dims, keys.astype(str), {"long_name": "hash of the case's scenario"})
    if spec.keep_runs:
        data_vars["run_file"] = (
            dims,
            run_file.astype(str),
            {"long_name": "the case's results file"},
        )
    coords: dict[str, Any] = {}
    for j, axis in enumerate(spec.axes):
        units, desc = _field_info(axis.key)
        coord_attrs = {"units": units, "long_name": desc}
        if spec.mode == "grid":
            firsts: dict[int, Case] = {}
            for case in cases:
                firsts.setdefault(case.index[j], case)
            vals = [_lookup(firsts[i].data, axis.key) for i in range(shape[j])]
            coords[axis.key] = ((axis.key,), _coordinate(vals), coord_attrs)
        else:
            vals = [_lookup(c.data, axis.key) for c in cases]
            coords[axis.key] = (("case",), _coordinate(vals), coord_attrs)
    if spec.mode == "grid":
        data_vars["case"] = (dims, number, {"long_name": "case number (row of sweep.csv)"})
    else:
        coords["case"] = ("case", np.arange(len(cases)), {"long_name": "case number"})
    done = status[status != PENDING]
    attrs: dict[str, Any] = {
        "title": f"tetherdyn sweep: {spec.name}",
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "tetherdyn_version": __version__,
        "mode": spec.mode,
        "base": spec.base,
        "axes": json.dumps(list(spec.axis_keys)),
        "set": json.dumps(spec.overrides),
        "keep_runs": int(spec.keep_runs),
        "cases": len(cases),
        "completed": int((done == "completed").sum()),
        "failed": int((done != "completed").sum()),
        "pending": int((status == PENDING).sum()),
        "sweep_toml": spec.text,
    }
    if spec.mode == "monte_carlo":
        attrs["samples"] = int(spec.samples or 0)
        attrs["seed"] = int(spec.seed or 0)
        attrs["distributions"] = json.dumps({a.key: a.describe() for a in spec.axes})
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def table_rows(ds: xr.Dataset) -> tuple[list[str], list[list[Any]]]:
    """The Dataset as a flat table, one row per case in campaign order."""
    import numpy as np

    axes = json.loads(ds.attrs["axes"])
    per_case = ds if "case" in ds.dims else ds.stack(_cell=axes)
    order = np.argsort(per_case["case"].values, kind="stable")
    skip = {"status", "message", "case_key", "run_file", "wall_time_s", "case"}
    metrics = [str(v) for v in ds.data_vars if v not in skip]
    cols = ["case", *axes, "status", "message", "wall_time_s", *metrics, "case_key"]
    if "run_file" in ds:
        cols.append("run_file")
    columns = {c: np.asarray(per_case[c].values)[order] for c in cols}
    rows = [[_cell(columns[c][i]) for c in cols] for i in range(order.size)]
    return cols, rows


def _cell(v: Any) -> Any:
    import numpy as np

    if isinstance(v, (np.floating, float)):
        return repr(float(v))
    if isinstance(v, np.integer):
        return int(v)
    return str(v)


def write(ds: xr.Dataset, folder: str | Path) -> tuple[Path, Path]:
    """Write ``sweep.nc`` and ``sweep.csv`` into ``folder`` (each atomically)."""
    from .results import atomic_write, write_netcdf

    folder = Path(folder)
    nc = write_netcdf(ds, folder / DATASET_FILE)
    cols, rows = table_rows(ds)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    w.writerows(rows)
    text = buf.getvalue()
    table = atomic_write(folder / TABLE_FILE, lambda tmp: Path(tmp).write_text(text))
    return nc, table


def open_sweep(source: str | Path) -> xr.Dataset:
    """Read a sweep's Dataset from its folder (or its ``sweep.nc``)."""
    import xarray as xr

    path = Path(source)
    if path.is_dir():
        path = path / DATASET_FILE
    if not path.exists():
        raise ConfigError("sweep", f"no sweep results at {path} (run `tetherdyn sweep` first)")
    try:
        ds = xr.load_dataset(path, engine="h5netcdf")
    except Exception as exc:
        raise ConfigError(
            "sweep", f"{path} is not a readable netCDF file ({type(exc).__name__})"
        ) from None
    if ds.attrs.get("format") != FORMAT_NAME:
        raise ConfigError("sweep", f"{path} is not a tetherdyn sweep file")
    return ds
