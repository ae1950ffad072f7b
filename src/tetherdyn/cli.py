"""Command-line interface: parses, calls the API, prints.  No physics here."""

from __future__ import annotations

import atexit
import gc
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from .errors import ConfigError, SimulationError, TetherdynError

#: click's usage error (a missing argument, a value out of an option's range), as the click
#: that typer uses defines it (typer >= 0.26 ships its own copy of click).
_UsageError: type[Exception] = next(
    c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError"
)


class _Commands(TyperGroup):
    """The command group: every refusal is one line on stderr, never a traceback.

    A refused value or file (:class:`ConfigError`, and click's own usage errors: a
    missing argument, an option out of its range) exits with 2; a computation that stops
    on a numerical fault (:class:`SimulationError`) with 3.
    """

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except _UsageError as exc:
            sub = getattr(exc, "ctx", None)
            where = sub.command_path if sub is not None else "tetherdyn"
            message = " ".join(exc.format_message().split()).rstrip(".")  # type: ignore[attr-defined]
            _fail(f"{message} (see {where} --help)")
        except SimulationError as exc:
            _fail(str(exc), 3)
        except TetherdynError as exc:
            _fail(str(exc))


app = typer.Typer(
    cls=_Commands,
    add_completion=False,
    no_args_is_help=True,
    help="tetherdyn: deployment/retrieval of a tethered subsatellite on an elastic tether.",
    pretty_exceptions_enable=False,
)


def _fail(message: str, code: int = 2) -> None:
    """One line on stderr, ``tetherdyn: error: MESSAGE``, and exit with ``code``.

    Control characters of the message (a newline in a value the user typed) are written
    as escapes, so the message stays one line."""
    line = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
    typer.echo(f"tetherdyn: error: {line}", err=True)
    raise typer.Exit(code)


# --- pre-flight checks: every input and output place, before any work ---------------


def _os_reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (``.`` at the latest)."""
    here = path
    while not here.exists():
        if here.parent == here:
            break
        here = here.parent
    return here if str(here) else Path(".")


def _check_place(folder: Path, key: str, probe_prefix: str) -> None:
    """``folder`` is a folder, or can be created, and this process can create files in it.

    Proven, not guessed: a probe file named like the writer's own temporary file
    (``probe_prefix``...) is created and removed in ``folder`` (or, when ``folder`` does
    not exist yet, in its nearest existing ancestor, and the names of the missing folders
    are checked against the file system's limit).  As root, permissions do not stop a
    write, a folder that is a file, /proc or a read-only mount still do.
    """
    try:
        if folder.exists() and not folder.is_dir():
            raise ConfigError(key, f"{folder} is a file, not a folder")
        base = _nearest_existing(folder)
        if not base.is_dir():
            raise ConfigError(key, f"cannot create {folder}: {base} is a file, not a folder")
        limit = os.pathconf(base, "PC_NAME_MAX")
        missing = folder.relative_to(base).parts if base != folder else ()
        for part in missing:
            if len(os.fsencode(part)) > limit:
                raise ConfigError(key, f"cannot create {folder}: the name {part!r} is too long")
        fd, probe = tempfile.mkstemp(prefix=probe_prefix, suffix=".tmp", dir=base)
        os.close(fd)
        os.unlink(probe)
    except ConfigError:
        raise
    except (OSError, ValueError) as exc:
        reason = _os_reason(exc) if isinstance(exc, OSError) else str(exc)
        raise ConfigError(key, f"cannot write in {folder}: {reason}") from None


def _output_file(path: Path, key: str, suffixes: tuple[str, ...], what: str) -> Path:
    """Refuse an output file that could not be written: a wrong suffix, an existing folder
    or other non-regular file at ``path``, a folder that cannot hold it."""
    if path.suffix.lower() not in suffixes:
        allowed = " or ".join(suffixes)
        raise ConfigError(key, f"{path}: {what} must end in {allowed}")
    try:
        if path.is_dir():
            raise ConfigError(key, f"{path} is a folder; give a file name ending in {suffixes[0]}")
        if path.exists() and not path.is_file():
            raise ConfigError(key, f"{path} exists and is not a regular file")
    except OSError as exc:
        raise ConfigError(key, f"cannot write {path}: {_os_reason(exc)}") from None
    _check_place(path.parent, key, f".{path.name}.")
    return path


def _output_folder(folder: Path, key: str) -> Path:
    """Refuse an output folder that is a file or cannot be created or written in."""
    _check_place(folder, key, ".tetherdyn-probe.")
    return folder


def _check_text(items: list[str], key: str) -> None:
    """Command-line text that is stored in a results file must be storable there."""
    for item in items:
        if "\x00" in item or any(0xD800 <= ord(c) <= 0xDFFF for c in item):
            raise ConfigError(key, f"{item!r} is not valid text (a NUL or undecodable bytes)")


def _positive_range(value: float, key: str, low: float, high: float) -> float:
    """``value`` finite and in ``[low, high]``, else refused naming the range."""
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigError(key, f"{value!r} is outside the allowed range [{low:g}, {high:g}]")
    return value


def _memory_bytes() -> float:
    """The machine's physical memory in bytes (inf where the system does not say)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not on Linux
        return math.inf


def _record_bytes(sc: Any) -> tuple[float, int, int, int]:
    """Bytes the records of a run of ``sc`` will hold (the series at every output, the
    u, v snapshots, the state), the outputs, snapshots and nodes; sized as
    :class:`tetherdyn.simulate.Run` sizes them."""
    from .simulate import SERIES

    n_out = max(1, math.ceil(round(sc.run.duration / sc.dt) / sc.steps_per_output)) + 1
    n_snap = n_out // sc.outputs_per_snapshot + 2
    nodes = math.floor(sc.system.tether_length / sc.numerics.dx) + 2
    rows = len(SERIES) + 1
    return 8.0 * (rows * n_out + 2 * n_snap * nodes + 64 * nodes), n_out, n_snap, nodes


def _check_run_size(sc: Any, out: Path) -> None:
    """Refuse a run whose records would not fit in memory; warn when the results file
    might not fit on its disk (the file is compressed, so this is an upper bound)."""
    import shutil

    need, n_out, n_snap, nodes = _record_bytes(sc)
    memory = _memory_bytes()
    if need > 0.5 * memory:
        raise ConfigError(
            "run.duration",
            f"a run of {sc.run.duration:g} s would record {need / 2**30:.3g} GiB ({n_out} outputs "
            f"every {sc.output_interval:.6g} s, {n_snap} snapshots of {nodes} nodes), more than "
            f"half of this machine's memory ({memory / 2**30:.3g} GiB): shorten run.duration "
            "or lengthen output.interval and output.snapshot_interval",
        )
    try:
        free = shutil.disk_usage(_nearest_existing(out.parent)).free
    except OSError:  # pragma: no cover - checked writable just before
        return
    if need > free:
        typer.echo(
            f"warning: the results may need up to {need / 2**20:.3g} MiB and "
            f"{_nearest_existing(out.parent)} has {free / 2**20:.3g} MiB free",
            err=True,
        )


def _length(text: str, key: str) -> float:
    from .units import parse_length

    try:
        value = float(parse_length(text))  # type: ignore[arg-type]
    except ValueError as exc:
        raise ConfigError(key, str(exc)) from None
    return value


@app.command()
def equilibrium(
    length: Annotated[str, typer.Option(help="Deployed length, m or with a km suffix")] = "10km",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON")] = False,
) -> None:
    """Static elongation and equilibrium tension, Eqs. (6)-(7)."""
    from .analysis import equilibrium_summary
    from .parameters import SystemParameters

    params = SystemParameters()
    out = equilibrium_summary(params, _length(length, "--length"))
    if as_json:
        typer.echo(json.dumps(out))
        return
    typer.echo(f"deployed length            {out['length_m']:.1f} m")
    typer.echo(f"elongation at subsatellite {out['elongation_subsatellite_m']:.4f} m")
    typer.echo(f"tension at reel-out point  {out['tension_reelout_N']:.4f} N")
    typer.echo(f"tension at subsatellite    {out['tension_subsatellite_N']:.4f} N")


@app.command()
def modes(
    length: Annotated[str, typer.Option(help="Deployed length, m or km")] = "10km",
    count: Annotated[int, typer.Option(min=1, max=20, help="Number of transverse modes")] = 5,
    dx: Annotated[str, typer.Option(help="Mesh spacing, m")] = "250",
    plane: Annotated[
        str, typer.Option(help="in (the orbital plane, Table 2), out (out of it) or both")
    ] = "in",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON")] = False,
) -> None:
    """Transverse natural frequencies (Table 2 layout), normalised by Omega.

    In the plane (--plane in, the default): simulated (spectrum of a stationkeeping run
    excited with 0.1 m per mode), the paper's uniform-string analysis, and the
    eigenvalues of the linearized model on the mesh and converged to the continuum.  Out
    of the plane (--plane out): the out-of-plane libration (mode 0) and string modes from
    the linearized out-of-plane eigenproblem on the same mesh and converged to the
    continuum, beside the rigid rod and the continuum string, and simulated (a 3-D
    stationkeeping run tilted 0.5 deg out of the plane with 0.1 m of w per mode: the
    spectrum of the out-of-plane angle phi for the libration, of w for the string modes).
    --plane both prints both tables.  JSON: one entry per mode, with its plane.
    """
    from .modal import (
        format_out_of_plane_markdown,
        format_table2_markdown,
        out_of_plane_mode_table,
        transverse_mode_table,
    )
    from .parameters import SystemParameters

    if plane not in ("in", "out", "both"):
        raise ConfigError("--plane", f"must be one of in, out, both, got {plane!r}")
    params = SystemParameters()
    length_m, dx_m = _mode_mesh(params, _length(length, "--length"), _length(dx, "--dx"), count)
    keys = ("mode", "simulated", "uniform_string", "eigenvalue_mesh", "eigenvalue_continuum")
    entries: list[dict[str, Any]] = []
    texts: list[str] = []
    if plane in ("in", "both"):
        table = transverse_mode_table(params, length_m, count, dx_m)
        entries += [{**{k: r[k] for k in keys}, "plane": "in"} for r in table.rows]
        head = "In the orbital plane (Table 2 layout):\n\n" if plane == "both" else ""
        texts.append(head + format_table2_markdown(table))
    if plane in ("out", "both"):
        oop = out_of_plane_mode_table(params, length_m, count, dx_m)
        entries += [{**{k: r[k] for k in keys}, "plane": "out"} for r in oop.rows]
        texts.append(format_out_of_plane_markdown(oop))
    if as_json:
        typer.echo(json.dumps(entries))
    else:
        typer.echo("\n".join(texts))


def _mode_mesh(params: Any, length: float, dx: float, count: int) -> tuple[float, float]:
    """``modes``' length and mesh, checked before the simulated run: a length inside the
    tether, a spacing finite and no finer than a scenario's, and a mesh with more string
    modes than asked (m + 1 deployed nodes have m - 1 string modes; on a mesh with exactly
    ``count`` of them the spectrum of the run misses the highest, by 30 % and more)."""
    from .config import MAX_SEGMENTS

    total = params.tether_length
    if not (0.0 < length < total):
        raise ConfigError(
            "--length", f"{length:g} m is outside (0, tether_length) = (0, {total:g}) m"
        )
    finest = total / MAX_SEGMENTS
    if not (math.isfinite(dx) and finest <= dx):
        raise ConfigError("--dx", f"{dx:g} m must be a finite spacing of at least {finest:g} m")
    segments = math.floor(length / dx + 1e-9) - 1
    if segments < count + 1:
        raise ConfigError(
            "--dx",
            f"{dx:g} m is too coarse for {count} modes on {length:g} m: the mesh needs at least "
            f"{count + 2} spacings (dx <= {length / (count + 2):g} m)",
        )
    return length, dx


@app.command()
def scenarios() -> None:
    """List the built-in scenarios."""
    from .config import builtin_scenarios, load_scenario

    for name in builtin_scenarios():
        sc = load_scenario(name)
        typer.echo(
            f"{name:12s} {sc.control.law:18s} l0 = {sc.initial.length / 1e3:g} km, {sc.run.duration / 3600:g} h"
        )


@app.command()
def show(name: str) -> None:
    """Print a scenario (built-in name or file) as TOML, every key with its unit."""
    from .config import load_scenario, scenario_to_toml

    typer.echo(scenario_to_toml(load_scenario(name)))


@app.command()
def run(
    scenario: Annotated[
        str | None, typer.Argument(help="Built-in scenario name or a TOML file")
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="Override: section.key=value")
    ] = None,
    out: Annotated[Path | None, typer.Option(help="Results file (.nc)")] = None,
    plot: Annotated[
        Path | None,
        typer.Option(help="Also write the overview figure (.png), as in `tetherdyn plot`"),
    ] = None,
    resume: Annotated[
        Path | None, typer.Option(help="Continue the run saved in this checkpoint")
    ] = None,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="No progress (bar or log lines)")
    ] = False,
) -> None:
    """Run a scenario (or resume a checkpoint) and write its results.

    The time step: unset, it follows dx (explicit: the paper's 0.0365 s x dx / 250 m,
    Courant number 0.9974, the stability limit is 1; imex: a whole fraction of
    output.interval at transverse Courant number c_t dt/dx <= 0.5; imex accepts steps up
    to c_t dt/dx = 3, with the paper's headline numbers within 2 % up to about 1, e.g.
    --set numerics.scheme=imex --set numerics.dt=0.5 for the paper's runs).  The
    summary prints dx, dt and the Courant number.  Progress: a bar on a terminal, a line
    per 5 % of the run otherwise.

    Ctrl-C or SIGTERM saves the results so far (status "interrupted") and a checkpoint
    ``<out>.checkpoint`` to resume from, and exits with 130 / 143.  Exit code 3: the
    run stopped on a physical or numerical fault (results saved, status in the file).
    """
    import signal

    from .config import load_scenario
    from .results import save
    from .simulate import Run

    # every input and output place is checked before the run is built (and computes)
    if resume is not None:
        if scenario is not None or set_:
            raise ConfigError("--resume", "a resumed run takes its scenario from the checkpoint")
        job = Run.from_checkpoint(resume)
        sc = job.scenario
        default_out = Path(str(resume).removesuffix(".checkpoint"))
    else:
        if scenario is None:
            raise ConfigError("scenario", "give a scenario name or file, or --resume CHECKPOINT")
        _check_text(set_ or [], "--set")
        sc = load_scenario(scenario, set_ or [])
        default_out = Path(f"{sc.name}.nc")
    if out is None and default_out.suffix.lower() != ".nc":
        raise ConfigError(
            "--out",
            f"the default results file {default_out} (the checkpoint's name without "
            "'.checkpoint') does not end in .nc: give --out FILE.nc",
        )
    path = _output_file(out or default_out, "--out", (".nc",), "a results file")
    ckpt = Path(f"{path}.checkpoint")  # written on Ctrl-C, and every checkpoint_interval
    _check_place(path.parent, "--out", f".{ckpt.name}.")
    if ckpt.is_dir():
        raise ConfigError("--out", f"{ckpt} (the run's checkpoint) is a folder")
    if plot is not None:
        _output_file(plot, "--plot", (".png",), "the overview figure")
    if resume is None:
        _check_run_size(sc, path)
        job = Run(sc)
    for advice in sc.step_warnings():
        typer.echo(f"warning: {advice}", err=True)
    if sc.output_time_note():
        typer.echo(f"note: {sc.output_time_note()}", err=True)
    received: list[int] = []

    def _on_signal(signum: int, _frame: object) -> None:
        received.append(signum)

    previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    bar = _progress(sc.run.duration, quiet)
    try:
        result = job.run(
            progress=bar.update if bar else None,
            should_stop=lambda: bool(received),
            checkpoint=str(ckpt) if sc.numerics.checkpoint_interval else None,
        )
    finally:
        if bar:
            bar.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if set_:
        result.attrs["overrides"] = "--set " + " --set ".join(set_)
    try:
        save(result, path)
    except OSError as exc:  # the place was checked; the disk filled up or went away since
        _fail(f"cannot write {path}: {_os_reason(exc)} (an existing file there is unchanged)", 1)
    if result.status == "interrupted":
        job.save_checkpoint(ckpt)
        typer.echo(f"interrupted at t = {job.state.time * job.pb.scaling.time:.1f} s", err=True)
        typer.echo(f"partial results: {path}", err=True)
        typer.echo(
            f"checkpoint:      {ckpt}  (continue with: tetherdyn run --resume {ckpt})", err=True
        )
        raise typer.Exit(128 + (received[0] if received else signal.SIGINT))
    if ckpt.exists() and result.status == "completed":
        ckpt.unlink()
    _summary(result, path)
    if plot is not None:
        from .plotting import plot_overview
        from .results import open_results

        plot_overview(open_results(path), plot)
        typer.echo(f"figure:  {plot}")
    if "first_slack_time_s" in result.attrs:
        typer.echo(
            f"warning: tether slack (strain <= 0) first at t = {result.attrs['first_slack_time_s']:.1f} s, "
            f"{result.attrs['first_slack_distance_m'] / 1e3:.2f} km from the subsatellite",
            err=True,
        )
    if result.attrs.get("torque_saturated_steps", 0):
        c = sc.control
        limits = [
            f"control.{key} = {value:g} {unit}"
            for key, value, unit in (
                ("torque_limit", c.torque_limit, "N m"),
                ("rate_limit", c.rate_limit, "m/s"),
                ("power_limit", c.power_limit, "W"),
            )
            if value is not None
        ]
        typer.echo(
            f"warning: drum torque held at the limit {', '.join(limits)} "
            f"during {result.attrs['torque_saturated_steps']} steps",
            err=True,
        )
    if result.status != "completed":
        _fail(f"run {result.status}: {result.message} (results so far saved in {path})", 3)


class _Bar:
    """tqdm bar in simulated hours: done, simulated-to-wall rate, time left (after 2 s only)."""

    def __init__(self, total: float) -> None:
        import time

        from tqdm import tqdm

        self._time = time.perf_counter
        self.t0 = self._time()
        self.bar = tqdm(
            total=round(total / 3600, 3),
            unit="h",
            desc="simulated",
            file=sys.stderr,
            dynamic_ncols=True,
            delay=2.0,
            bar_format="{desc} {n:.2f}/{total:.2f} h |{bar}|{postfix} [{elapsed}<{remaining}]",
        )
        self.last = 0.0

    def update(self, t: float, total: float) -> None:
        h = round(t / 3600, 3)
        wall = self._time() - self.t0
        if wall > 0:
            self.bar.set_postfix_str(f"{t / wall:,.0f}x real time", refresh=False)
        self.bar.update(h - self.last)
        self.last = h

    def close(self) -> None:
        self.bar.close()


class _Lines:
    """Progress for a log (stderr not a terminal): one line per ``step`` of the run
    (5 % by default): simulated hours, percentage, speed, elapsed and remaining wall time."""

    def __init__(self, total: float, step: float = 0.05) -> None:
        import time

        self._time = time.perf_counter
        self.t0 = self._time()
        self.total = total
        self.step = step
        self.next = step

    def update(self, t: float, total: float) -> None:
        done = t / total if total > 0 else 1.0
        if done + 1e-12 < self.next:
            return
        while self.next <= done + 1e-12:
            self.next += self.step
        wall = self._time() - self.t0
        speed = f", {t / wall:,.0f}x real time" if wall > 0 else ""
        left = wall * max(1.0 - done, 0.0) / done if done > 0 else 0.0
        sys.stderr.write(
            f"simulated {t / 3600:.2f}/{total / 3600:.2f} h ({100 * done:.0f} %){speed}, "
            f"{wall:.0f} s elapsed, about {left:.0f} s left\n"
        )
        sys.stderr.flush()

    def close(self) -> None:
        pass


def _progress(total: float, quiet: bool) -> _Bar | _Lines | None:
    """A tqdm bar on a terminal, a line per 5 % in a log, nothing with --quiet."""
    if quiet:
        return None
    return _Bar(total) if sys.stderr.isatty() else _Lines(total)


def _hours(seconds: float) -> str:
    return "not reached" if seconds != seconds else f"{seconds / 3600:.2f} h"


def _summary(result: Any, path: Path) -> None:
    """The run summary: grid and step, settle times, peaks of the response, initial values."""
    m = result.summary()
    sc = result.scenario
    typer.echo(
        f"results: {path}  ({result.status}{': ' + result.message if result.message else ''})"
    )
    typer.echo(
        f"grid and step                dx = {sc.numerics.dx:g} m, dt = {sc.dt:.4g} s "
        f"({sc.dt_origin}), Courant c dt/dx = {sc.courant:.4f}, {sc.numerics.scheme}"
    )
    typer.echo(f"final length                 {m['final_length_m'] / 1e3:.3f} km")
    if "settle_time_0.2pct_s" in m:
        times = ", ".join(
            f"{tol}%: {_hours(m[f'settle_time_{tol}pct_s'])}" for tol in ("1", "0.5", "0.2", "0.1")
        )
        typer.echo(f"time to settle near target   {times}")
    lib = m["peak_libration_deg"]
    typer.echo(
        f"peak |libration|             {abs(lib):.2f} deg (sign {'+' if lib >= 0 else '-'}, "
        f"at {m['peak_libration_time_s'] / 3600:.2f} h; initial {m['initial_libration_deg']:.2f} deg)"
    )
    typer.echo(
        f"torque range                 {m['torque_min_Nm']:.1f} .. {m['torque_max_Nm']:.1f} N m "
        f"(initial {m['initial_torque_Nm']:.1f} N m)"
    )
    typer.echo(
        f"peak |u - u_e| subsatellite  {m['peak_abs_u_subsatellite_m']:.3f} m "
        f"(initial {m['initial_abs_u_subsatellite_m']:.3f} m)"
    )
    probe = sc.output.probe_distance
    label = f"peak |v| at probe ({probe / 1e3:g} km)"
    typer.echo(
        f"{label:<29}{m['peak_abs_v_probe_m']:.3f} m (initial {m['initial_abs_v_probe_m']:.3f} m)"
    )
    typer.echo(f"slack                        {'yes' if m['slack'] else 'no'}")
    from .metrics import BALANCE_WARNING

    err = m["energy_balance_error"]
    if math.isfinite(err):
        typer.echo(f"energy balance               closes to {err:.2g} of the motion's energy")
    typer.echo(f"wall time                    {result.attrs['wall_time_s']:.2f} s")
    if err > BALANCE_WARNING:
        typer.echo(
            f"warning: the energy balance closes only to {err:.2g} of the motion's energy "
            f"(accepted runs: below {BALANCE_WARNING:g}): dt = {sc.dt:.4g} s may be too "
            "large for this motion; compare a run with a smaller numerics.dt",
            err=True,
        )


@app.command("sweep")
def sweep_command(
    file: Annotated[
        Path,
        typer.Argument(
            help="Sweep file (TOML): base (a built-in scenario or a scenario file) and the "
            "tables set (scenario keys for every case), sweep (mode; sweep.axes: the keys to "
            "vary) and output (keep_runs); see docs/sweeps.md",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default: the sweep file's name)")
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Address of a running Dask scheduler, e.g. tcp://host:8786"),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(min=1, help="Workers of the local cluster (default: one per core)"),
    ] = None,
    max_cases: Annotated[
        int | None, typer.Option(min=0, help="Compute at most this many new cases, then stop")
    ] = None,
    retry_failed: Annotated[
        bool, typer.Option("--retry-failed", help="Recompute recorded cases that did not complete")
    ] = False,
    plot: Annotated[
        bool,
        typer.Option(
            "--plot", help="Also draw the figures: map_, line_ or hist_<metric>.png in OUT"
        ),
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress")] = False,
) -> None:
    """Run a parameter sweep or Monte Carlo campaign on Dask (resumable).

    Every case is validated before any runs.  Finished cases are recorded in
    OUT/cases.jsonl as they finish: re-running the same command skips them.  Writes
    OUT/sweep.nc (xarray Dataset) and OUT/sweep.csv.  Ctrl-C / SIGTERM stops (exit
    130 / 143) with the finished cases kept.
    """
    import signal

    from .sweep import RECORDS_FILE, SweepError, load_records, read_sweep
    from .sweep import sweep as run_sweep

    spec = read_sweep(file)
    folder = _output_folder(out or Path(file.stem), "--out")
    if workers is not None:
        from .sweep import default_workers

        most = 4 * default_workers()
        if workers > most:
            raise ConfigError(
                "--workers", f"{workers} is more than 4 per core (at most {most} on this machine)"
            )

    received: list[int] = []

    def _on_term(signum: int, _frame: object) -> None:
        received.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _on_term)
    try:
        ds = run_sweep(
            spec,
            folder,
            scheduler=scheduler,
            workers=workers,
            progress=not quiet,
            max_cases=max_cases,
            retry_failed=retry_failed,
        )
    except KeyboardInterrupt:
        code = 128 + (received[0] if received else signal.SIGINT)
        n = len(load_records(folder / RECORDS_FILE))
        typer.echo(
            f"tetherdyn: sweep interrupted: {n} finished case(s) recorded in "
            f"{folder / RECORDS_FILE}; re-run the same command to resume",
            err=True,
        )
        raise typer.Exit(code) from None
    except SweepError as exc:
        _fail(str(exc), 3)
    finally:
        signal.signal(signal.SIGTERM, previous)
    a = ds.attrs
    typer.echo(
        f"sweep: {a['cases']} cases ({a['computed']} computed, {a['resumed']} already recorded), "
        f"{a['failed']} failed, {a['pending']} pending"
    )
    if a["computed"]:
        typer.echo(
            f"rate:  {a['cases_per_minute']:.1f} cases/min ({a['compute_time_s']:.1f} s computing, "
            f"{a['call_wall_time_s']:.1f} s in all)"
        )
    typer.echo(f"results: {folder / 'sweep.nc'}, {folder / 'sweep.csv'}")
    if a["failed"]:
        _report_failed(ds)
    if plot:
        from .plotting_sweep import plot_sweep

        for path in plot_sweep(folder):
            typer.echo(f"figure:  {path}")


def _report_failed(ds: Any, limit: int = 5) -> None:
    from .sweep import table_rows

    cols, rows = table_rows(ds)
    i_status, i_msg = cols.index("status"), cols.index("message")
    bad = [r for r in rows if r[i_status] not in ("completed", "pending")]
    for r in bad[:limit]:
        typer.echo(f"warning: case {r[0]}: {r[i_status]}: {r[i_msg]}", err=True)
    if len(bad) > limit:
        typer.echo(f"warning: ... and {len(bad) - limit} more (see the status column)", err=True)


@app.command("plot-sweep")
def plot_sweep_command(
    folder: Annotated[Path, typer.Argument(help="A sweep's output folder (or its sweep.nc)")],
    out: Annotated[
        Path | None, typer.Option(help="Folder for the PNG files (default: the sweep folder)")
    ] = None,
    metric: Annotated[
        list[str] | None,
        typer.Option(
            "--metric",
            help="Metric to draw (repeatable; default: settle_time_0.2pct_s, peak libration, "
            "torque range, peak elastic displacements)",
        ),
    ] = None,
    axis: Annotated[
        list[str] | None, typer.Option("--axis", help="Grid axis of the maps (one or two)")
    ] = None,
) -> None:
    """Draw a sweep's figures, one PNG per metric and one page of all.

    map_<metric>.png (two grid axes), line_<metric>.png (one grid axis, zip) or
    hist_<metric>.png and scatter.png (monte_carlo); maps.png, lines.png or hists.png.
    """
    from .plotting_sweep import plot_sweep

    if out is not None:
        _output_folder(out, "--out")
    for name in {a for a in axis or [] if (axis or []).count(a) > 1}:
        raise ConfigError("--axis", f"{name!r} is given twice (give one or two different axes)")
    for path in plot_sweep(folder, out, metrics=metric or None, axes=axis or None):
        typer.echo(f"figure:  {path}")


@app.command("compare")
def compare_command(
    source: Annotated[
        str,
        typer.Argument(
            help="A comparison file (TOML: scenario, set, window, [[run]] label and set), "
            "or with --law a built-in scenario name or scenario file",
            show_default=False,
        ),
    ],
    law: Annotated[
        list[str] | None,
        typer.Option("--law", help="A law to run on the scenario (repeat; one run each)"),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override shared by every run: section.key=value"),
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default: the source's name)")
    ] = None,
    window: Annotated[
        str | None,
        typer.Option(help="Window of the residual |v| at the probe, e.g. 5h (default 5 h)"),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Address of a running Dask scheduler, e.g. tcp://host:8786"),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(min=1, help="Run on a local Dask cluster of this many workers"),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines")] = False,
) -> None:
    """Run several control laws (or settings) on one scenario and compare them.

    Writes OUT/runs/<label>.nc (a results file per run), OUT/comparison.md and
    OUT/comparison.csv (time to target, peak libration, residual |v| at the probe, peak
    torque and power, motor energy, minimum tension and slack, with units) and the
    overlaid figures OUT/compare_*.png and OUT/comparison.png.  Runs one after another
    in this process, or on Dask with --workers / --scheduler as `tetherdyn sweep` does.
    Every run is validated before any runs.
    """
    import dataclasses

    from .compare import compare, print_progress, read_compare, spec_from_laws
    from .units import parse_time

    w = None
    if window is not None:
        try:
            w = float(parse_time(window))  # type: ignore[arg-type]
        except ValueError as exc:
            raise ConfigError("--window", str(exc)) from None
        if not w > 0:
            raise ConfigError("--window", f"must be > 0 (got {window!r})")
    if law:
        spec = spec_from_laws(source, law, set_ or [], w)
    else:
        if not source.endswith(".toml") and not Path(source).is_file():
            raise ConfigError(
                "--law",
                f"{source!r} is not a comparison file; to compare laws on a scenario, "
                "give --law NAME (repeated)",
            )
        spec = read_compare(source)
        # --set joins the file's shared overrides (after them), --window replaces its window
        spec = dataclasses.replace(
            spec,
            overrides=(*spec.overrides, *(set_ or [])),
            window=spec.window if w is None else w,
        )
    folder = out or Path(Path(source).stem if source.endswith(".toml") else f"compare_{source}")
    result = compare(
        spec,
        folder,
        scheduler=scheduler,
        workers=workers,
        progress=None if quiet else print_progress,
    )
    failed = [o for o in result.runs if o.record.get("status") != "completed"]
    typer.echo(f"compare: {len(result.runs)} runs, {len(failed)} did not complete")
    for o in result.runs:
        typer.echo(f"results: {o.path}")
    typer.echo(f"table:   {result.table_md}, {result.table_csv}")
    for path in result.figures:
        typer.echo(f"figure:  {path}")
    for o in failed:
        typer.echo(
            f"warning: {o.label}: {o.record.get('status')}: {o.record.get('message')}", err=True
        )


@app.command("paper")
def paper_command(
    out: Annotated[Path, typer.Option(help="Output folder")] = Path("out/paper"),
    quick: Annotated[
        bool,
        typer.Option("--quick", help="Coarse grid (dx = 1000 m), about 10 s; marked QUICK"),
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines")] = False,
) -> None:
    """Reproduce the paper: Fig. 2, Figs. 4a-4g and 5a-5g, Table 2, report.md and report.html."""
    from .paper import run_paper

    _output_folder(out, "--out")
    report = run_paper(out, quick=quick, log=None if quiet else typer.echo)
    for c in report.missed:
        typer.echo(f"miss: {c.id} {c.quantity}: ours {c.ours}, band {c.band}")
    typer.echo(
        f"{report.passed}/{len(report.checks)} paper numbers within their bands"
        f"{' (QUICK)' if quick else ''}; report: {out / 'report.html'}"
    )


def _open_results(path: Path) -> Any:
    from .results import open_results

    return open_results(path)


@app.command("plot")
def plot_command(
    results: Annotated[
        Path, typer.Argument(help="A tetherdyn results file (.nc), or a sweep folder")
    ],
    out: Annotated[
        Path | None, typer.Option(help="Folder for the PNG files (default: <results>_plots)")
    ] = None,
    field: Annotated[
        str | None,
        typer.Option(help="Tether shape instead: u, v or (a 3-D run) w along the tether"),
    ] = None,
    time: Annotated[
        str | None, typer.Option(help="Time of the shape (s, min, h; default: the end)")
    ] = None,
) -> None:
    """The standard figures of a run, or (--field/--time) the tether shape at one time.

    A run with out-of-plane motion adds the out-of-plane angle phi, w at the probe and the
    subsatellite's track in the local horizontal plane (along-track Y, orbit-normal Z).

    Given a sweep folder (tetherdyn sweep --out DIR): its figures (maps, line plots or
    histograms: map_, line_ or hist_<metric>.png), in DIR.
    """
    from .plotting import plot_shape, plot_standard_set, snapshot_index
    from .plotting_sweep import is_sweep
    from .units import parse_time

    if is_sweep(results):
        if field is not None or time is not None:
            raise ConfigError("--field", "--field and --time are for a run's results file")
        from .plotting_sweep import plot_sweep

        if out is not None:
            _output_folder(out, "--out")
        for path in plot_sweep(results, out):
            typer.echo(f"figure:  {path}")
        return
    ds = _open_results(results)
    folder = _output_folder(out or results.with_name(f"{results.stem}_plots"), "--out")
    if field is None and time is None:
        for path in plot_standard_set(ds, folder):
            typer.echo(f"figure:  {path}")
        return
    field = field or "v"
    if field not in ("u", "v", "w"):
        raise ConfigError("--field", f"{field!r} is not a tether field (use u, v or w)")
    if field not in ds:
        raise ConfigError(
            "--field", f"{results} holds no {field} snapshots (w: only a 3-D run records it)"
        )
    snapshots = ds["snapshot_time"].values
    if snapshots.size == 0:
        raise ConfigError("results", f"{results} holds no u, v snapshots")
    if time is None:
        t = float(snapshots[-1])
    else:
        try:
            t = float(parse_time(time))  # type: ignore[arg-type]
        except ValueError as exc:
            raise ConfigError("--time", str(exc)) from None
        end = float(ds["time"].values[-1])
        if not 0.0 <= t <= end:
            raise ConfigError(
                "--time", f"{time} is outside the run: the results cover 0 to {end:.6g} s"
            )
    shown = float(snapshots[snapshot_index(ds, t)])
    if time is not None and shown != t:
        typer.echo(
            f"shape at t = {shown:.6g} s ({shown / 3600:.4g} h), the snapshot nearest "
            f"{t:.6g} s (snapshots every {_snapshot_step(ds):.6g} s)"
        )
    path = plot_shape(ds, field, shown, folder / f"{field}_at_{shown / 3600:.2f}h.png")
    typer.echo(f"figure:  {path}")


def _snapshot_step(ds: Any) -> float:
    ts = ds["snapshot_time"].values
    return float(ts[1] - ts[0]) if ts.size > 1 else float("nan")


#: Frame rates an animation accepts: GIF stores a frame's duration in hundredths of a second.
FPS_RANGE = (0.01, 100.0)
#: Factors on v an animation accepts (the automatic one draws the largest |v| at 5 % of l).
EXAGGERATION_RANGE = (1e-6, 1e9)


@app.command("animate")
def animate_command(
    results: Annotated[Path, typer.Argument(help="A tetherdyn results file (.nc)")],
    out: Annotated[Path, typer.Option(help="Animation file: .gif (Pillow) or .mp4 (ffmpeg)")],
    exaggeration: Annotated[
        float | None,
        typer.Option(help="Factor on the transverse deflections v, w (default: automatic)"),
    ] = None,
    fps: Annotated[float, typer.Option(help="Frames per second")] = 8.0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar")] = False,
) -> None:
    """Animate a run: the tether in the orbital frame, one frame per u, v snapshot.

    A run with out-of-plane motion is drawn in two projections side by side: in the orbit
    plane (Y-X) and seen along the flight direction (Z-X).
    """
    from .animate import FORMATS, animate

    _output_file(out, "--out", FORMATS, "the animation")
    _positive_range(fps, "--fps", *FPS_RANGE)
    if exaggeration is not None:
        _positive_range(exaggeration, "--exaggeration", *EXAGGERATION_RANGE)
    ds = _open_results(results)
    path = animate(ds, out, exaggeration=exaggeration, fps=fps, progress=False if quiet else None)
    typer.echo(f"animation: {path}")


@app.command("tune")
def tune_command(
    file: Annotated[
        Path,
        typer.Argument(
            help="Tuning file (TOML): scenario, law, set, gains (low, high, scale), objective "
            "(metric = { weight, scale }), constraints, optimizer; see docs/control.md",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default: the tuning file's name)")
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Address of a running Dask scheduler, e.g. tcp://host:8786"),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(min=1, help="Workers of the local Dask cluster (default: one per core)"),
    ] = None,
    local: Annotated[
        bool, typer.Option("--local", help="Evaluate in this process, one after another (no Dask)")
    ] = False,
    stop_after: Annotated[
        int | None,
        typer.Option(
            min=0, help="Compute at most this many new evaluations, then stop (resumable)"
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines")] = False,
) -> None:
    """Optimize a law's gains on a scenario (differential evolution on Dask, resumable).

    Every evaluation is recorded in OUT/evaluations.json (and .csv) after each batch:
    re-running the same command looks the recorded ones up and continues.  Writes
    OUT/best.toml (the scenario with the best gains: `tetherdyn run OUT/best.toml`),
    OUT/summary.md and OUT/convergence.png.
    """
    from .tune import read_tune, tune

    spec = read_tune(file)
    if local and (scheduler is not None or workers is not None):
        raise ConfigError("--local", "runs in this process; not with --scheduler or --workers")
    import signal

    folder = out or Path(file.stem)
    say = (lambda _line: None) if quiet else (lambda line: typer.echo(line, err=True))
    received: list[int] = []

    def _on_term(signum: int, _frame: object) -> None:
        received.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _on_term)
    try:
        result = tune(
            spec,
            folder,
            scheduler=scheduler,
            workers=workers,
            local=local,
            stop_after=stop_after,
            progress=say,
        )
    except KeyboardInterrupt:
        typer.echo(
            f"tetherdyn: tune interrupted; the finished batches are in {folder}; "
            "re-run the same command to resume",
            err=True,
        )
        raise typer.Exit(128 + (received[0] if received else signal.SIGINT)) from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    best = result.best
    state = "complete" if result.complete else "stopped early (re-run to resume)"
    typer.echo(
        f"tune: {len(result.evaluations)} evaluations ({result.computed} computed, "
        f"{result.reused} recorded), {state}"
    )
    if best is not None:
        gains = ", ".join(f"{k} = {v:.6g}" for k, v in best["gains"].items())
        typer.echo(
            f"best:  {gains} (evaluation {best['evaluation']}, value {best['value']:.6g}, "
            f"{'feasible' if best['feasible'] else 'violates a constraint'})"
        )
    for name, path in result.files.items():
        typer.echo(f"{name + ':':<12s} {path}")


@app.command("stability")
def stability_command(
    law: Annotated[
        str | None, typer.Option("--law", help="Control law (default: the scenario's)")
    ] = None,
    scenario: Annotated[
        str, typer.Option(help="Built-in scenario or scenario file")
    ] = "stationkeep",
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="Override: section.key=value")
    ] = None,
    length: Annotated[
        str | None,
        typer.Option(help="Length to linearize about, e.g. 10km (default: the law's target)"),
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON")] = False,
    model: Annotated[
        str,
        typer.Option(
            help="rigid (rod + tip mass), mesh (the discretized elastic model, linearized "
            "numerically) or auto (mesh for boundary_damper, else rigid)"
        ),
    ] = "auto",
) -> None:
    """Closed-loop characteristic roots of the linearized stationkeeping system.

    In-plane libration and length (rigid tether with tip mass, or the discretized elastic
    tether, the law linearized about its equilibrium) and out-of-plane libration;
    frequency, damping ratio, time constant.
    """
    from .config import load_scenario
    from .control.laws import LAWS
    from .stability import format_table, stability

    overrides = list(set_ or [])
    if law is not None:
        if law not in LAWS:
            raise ConfigError("--law", f"unknown law {law!r}; laws: {', '.join(LAWS)}")
        overrides.insert(0, f'control.law="{law}"')
    l_e = None if length is None else _length(length, "--length")
    base = load_scenario(scenario)
    if law is not None and law != base.control.law:
        # a law switched to needs its required keys (about --length, else the initial length)
        fields = LAWS[law].Settings.model_fields
        given = {o.split("=", 1)[0].strip() for o in overrides}
        at = l_e if l_e is not None else base.initial.length
        for key, value in (("target_length", at), ("start_length", at), ("duration", 1.0)):
            if key in fields and fields[key].is_required() and f"control.{key}" not in given:
                overrides.append(f"control.{key}={value}")
    st = stability(load_scenario(scenario, overrides), l_e, model)
    if json_out:
        typer.echo(json.dumps(st.to_dict(), indent=2))
    else:
        typer.echo(format_table(st))


_EXIT_FREEZE: list[bool] = []


def _freeze_at_exit() -> None:
    """At exit, freeze the surviving objects (``gc.freeze``) before the interpreter's last
    garbage collections.

    A command's start-up (numba's typing registries, numpy, pydantic) creates some 10^5
    objects that live until the process exits, and each of the interpreter's collections at
    exit traverses all of them: about a fifth of the CPU of a short run
    (benchmarks/startup.py).  Registered as the command starts, this handler runs after the
    exit handlers of the libraries the command loads (h5py's, numba's, ...); reference
    cycles still alive then are left to the operating system (Python does not promise to
    finalize objects alive at exit).
    """
    if not _EXIT_FREEZE:
        _EXIT_FREEZE.append(True)
        atexit.register(gc.freeze)


def main() -> None:
    """Entry point: bad input is one line on stderr and exit code 2, never a traceback."""
    _freeze_at_exit()
    try:
        app()
    except TetherdynError as exc:  # pragma: no cover - the command group reports them
        typer.echo(f"tetherdyn: error: {exc}", err=True)
        raise SystemExit(3 if isinstance(exc, SimulationError) else 2) from None


if __name__ == "__main__":  # pragma: no cover
    main()
