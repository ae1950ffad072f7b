"""Command-line interface: parses, calls the API, prints.  No physics here."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from .errors import ConfigError, TetherdynError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="tetherdyn: deployment/retrieval of a tethered subsatellite on an elastic tether.",
    pretty_exceptions_enable=False,
)


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"tetherdyn: error: {message}", err=True)
    raise typer.Exit(code)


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
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON")] = False,
) -> None:
    """Transverse natural frequencies (Table 2 layout), normalised by Omega.

    Simulated (spectrum of a stationkeeping run excited with 0.1 m per mode), the
    paper's uniform-string analysis, and the eigenvalues of the linearized model on the
    mesh and converged to the continuum.
    """
    from .modal import format_table2_markdown, transverse_mode_table
    from .parameters import SystemParameters

    params = SystemParameters()
    table = transverse_mode_table(params, _length(length, "--length"), count, _length(dx, "--dx"))
    if as_json:
        keys = ("mode", "simulated", "uniform_string", "eigenvalue_mesh", "eigenvalue_continuum")
        typer.echo(json.dumps([{k: r[k] for k in keys} for r in table.rows]))
    else:
        typer.echo(format_table2_markdown(table))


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
    plot: Annotated[Path | None, typer.Option(help="Also write the summary figure (.png)")] = None,
    resume: Annotated[
        Path | None, typer.Option(help="Continue the run saved in this checkpoint")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar")] = False,
) -> None:
    """Run a scenario (or resume a checkpoint) and write its results.

    Ctrl-C or SIGTERM saves the results so far (status "interrupted") and a checkpoint
    ``<out>.checkpoint`` to resume from, and exits with 130 / 143.  Exit code 3: the
    run stopped on a physical or numerical fault (results saved, status in the file).
    """
    import signal

    from .config import load_scenario
    from .results import save
    from .simulate import Run

    if resume is not None:
        if scenario is not None or set_:
            raise ConfigError("--resume", "a resumed run takes its scenario from the checkpoint")
        job = Run.from_checkpoint(resume)
        default_out = Path(str(resume).removesuffix(".checkpoint"))
    else:
        if scenario is None:
            raise ConfigError("scenario", "give a scenario name or file, or --resume CHECKPOINT")
        job = Run(load_scenario(scenario, set_ or []))
        default_out = Path(f"{job.scenario.name}.nc")
    sc = job.scenario
    for advice in sc.step_warnings():
        typer.echo(f"warning: {advice}", err=True)
    path = out or default_out
    ckpt = Path(f"{path}.checkpoint")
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
    save(result, path)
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
        from .plotting import plot_summary
        from .results import open_results

        plot_summary(open_results(path), plot)
        typer.echo(f"figure:  {plot}")
    if "first_slack_time_s" in result.attrs:
        typer.echo(
            f"warning: tether slack (strain <= 0) first at t = {result.attrs['first_slack_time_s']:.1f} s, "
            f"{result.attrs['first_slack_distance_m'] / 1e3:.2f} km from the subsatellite",
            err=True,
        )
    if result.attrs.get("torque_saturated_steps", 0):
        typer.echo(
            f"warning: drum torque held at the limit control.torque_limit = "
            f"{sc.control.torque_limit:g} N m during {result.attrs['torque_saturated_steps']} steps",
            err=True,
        )
    if result.status != "completed":
        _fail(f"run {result.status}: {result.message} (results so far saved in {path})", 3)


class _Bar:
    def __init__(self, total: float) -> None:
        from tqdm import tqdm

        self.bar = tqdm(
            total=round(total / 3600, 3), unit="h sim", file=sys.stderr, dynamic_ncols=True
        )
        self.last = 0.0

    def update(self, t: float, total: float) -> None:
        h = round(t / 3600, 3)
        self.bar.update(h - self.last)
        self.last = h

    def close(self) -> None:
        self.bar.close()


def _progress(total: float, quiet: bool) -> _Bar | None:
    if quiet or not sys.stderr.isatty():
        return None
    return _Bar(total)


def _summary(result: Any, path: Path) -> None:
    m = result.summary()
    typer.echo(
        f"results: {path}  ({result.status}{': ' + result.message if result.message else ''})"
    )
    typer.echo(f"final length                 {m['final_length_m'] / 1e3:.3f} km")
    if "settle_time_0.2pct_s" in m:
        times = ", ".join(
            f"{tol}%: {m[f'settle_time_{tol}pct_s'] / 3600:.2f} h"
            for tol in ("1", "0.5", "0.2", "0.1")
        )
        typer.echo(f"time to settle near target   {times}")
    lib = m["peak_libration_deg"]
    typer.echo(f"peak |libration|             {abs(lib):.2f} deg (sign {'+' if lib >= 0 else '-'})")
    typer.echo(
        f"torque range                 {m['torque_min_Nm']:.1f} .. {m['torque_max_Nm']:.1f} N m"
    )
    typer.echo(f"peak |u - u_e| subsatellite  {m['peak_abs_u_subsatellite_m']:.3f} m")
    typer.echo(f"peak |v| at probe            {m['peak_abs_v_probe_m']:.3f} m")
    typer.echo(f"slack                        {'yes' if m['slack'] else 'no'}")
    typer.echo(f"wall time                    {result.attrs['wall_time_s']:.2f} s")


def main() -> None:
    """Entry point: bad input is one line on stderr and exit code 2, never a traceback."""
    try:
        app()
    except TetherdynError as exc:
        typer.echo(f"tetherdyn: error: {exc}", err=True)
        raise SystemExit(2) from None


if __name__ == "__main__":  # pragma: no cover
    main()
