"""Figures from results files only: plotting never re-runs physics.

Every function here takes an :class:`xarray.Dataset` read from a tetherdyn results
file (:func:`tetherdyn.results.open_results`) and writes PNG files:

* :func:`plot_paper_figure`: the paper's Figs. 4a-4g (deployment) or 5a-5g (retrieval),
  one PNG per panel and one combined page, with the paper's quantities and axes;
* :func:`plot_fig2`: Fig. 2, u at the subsatellite for several time steps;
* :func:`plot_standard_set`: the standard figure set of any run (``tetherdyn plot``);
  with out-of-plane motion (a 3-D run) also :data:`OUT_OF_PLANE_PANELS` and the
  subsatellite's track in the local horizontal plane (:func:`subsatellite_track`);
* :func:`plot_overview`: all of them on one page (``tetherdyn run --plot``);
* :func:`plot_shape`: the tether shape (u, v or, in 3-D, w along the tether) at one time.

A planar results file (and one of an earlier version, without the 3-D series) gets
exactly the planar figures.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .metrics import settle_time

HOUR = 3600.0
#: Resolution of every PNG written here (dots per inch).
DPI = 120
#: Size (in) of a single-panel figure.
PANEL_SIZE = (6.4, 4.0)

__all__ = [
    "OUT_OF_PLANE_PANELS",
    "PAPER_PANELS",
    "STANDARD_PANELS",
    "TRACK_KEY",
    "Panel",
    "fig2_max_difference",
    "has_out_of_plane",
    "phase_of",
    "plot_energy",
    "plot_fig2",
    "plot_overview",
    "plot_paper_figure",
    "plot_paper_panel",
    "plot_shape",
    "plot_standard_set",
    "snapshot_index",
    "subsatellite_track",
]


# --------------------------------------------------------------------------------------
# data access (SI in the file; converted here for display only)
# --------------------------------------------------------------------------------------


def _hours(ds: xr.Dataset) -> np.ndarray:
    return np.asarray(ds["time"].values, dtype=float) / HOUR


def _probe_km(ds: xr.Dataset) -> float:
    return float(ds.attrs.get("param.output.probe_distance", 5000.0)) / 1e3


def _values(ds: xr.Dataset, name: str) -> np.ndarray:
    """A time series as floats; all NaN if the file does not record it (e.g. M of a locked run)."""
    if name not in ds:
        return np.full(ds["time"].size, np.nan)
    return np.asarray(ds[name].values, dtype=float)


def _log_mission_function(ds: xr.Dataset) -> np.ndarray:
    m = _values(ds, "mission_function")
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(m > 0, np.log10(np.where(m > 0, m, 1.0)), np.nan)


def _excess_energy(ds: xr.Dataset) -> np.ndarray:
    """H_hat - H_hat_e(l) (J): the energy of the motion about the equilibrium, Eqs. (9), (11)."""
    return _values(ds, "modified_hamiltonian") - _values(ds, "equilibrium_hamiltonian")


def _var(name: str, scale: float = 1.0) -> Callable[[xr.Dataset], np.ndarray]:
    def get(ds: xr.Dataset) -> np.ndarray:
        return _values(ds, name) * scale

    return get


def phase_of(ds: xr.Dataset) -> str:
    """``"deployment"``, ``"retrieval"`` or ``"stationkeeping"`` from the run's length history."""
    length = np.asarray(ds["length"].values, dtype=float)
    target = ds.attrs.get("param.control.target_length")
    start = float(length[0])
    end = float(target) if target is not None else float(length[-1])
    if end > start * 1.001:
        return "deployment"
    if end < start * 0.999:
        return "retrieval"
    return "stationkeeping"


@dataclass(frozen=True)
class Panel:
    """One plotted quantity: ``values(ds)`` against time in hours.

    ``title`` and ``ylabel`` may contain ``{probe}`` (the probe distance in km).
    """

    key: str
    title: str
    ylabel: str
    values: Callable[[xr.Dataset], np.ndarray]

    def labels(self, ds: xr.Dataset) -> tuple[str, str]:
        """(title, y-axis label) with the probe distance filled in; the title capitalised."""
        probe = f"{_probe_km(ds):g}"
        title = self.title.format(probe=probe)
        return title[:1].upper() + title[1:], self.ylabel.format(probe=probe)


#: The paper's panels a-g of Figs. 4 and 5 (Sec. V), in order.
PAPER_PANELS: tuple[Panel, ...] = (
    Panel("a", "length $l$", "$l$ [km]", _var("length", 1e-3)),
    Panel("b", "libration angle $\\Theta$", "$\\Theta$ [deg]", _var("libration", 180.0 / np.pi)),
    Panel(
        "c",
        "$u-u_e$ at the subsatellite",
        "$u-u_e$ [m]",
        _var("elastic_u_subsatellite"),
    ),
    Panel(
        "d",
        "transverse displacement $v$ at {probe} km from the subsatellite",
        "$v$ [m]",
        _var("v_probe"),
    ),
    Panel("e", "drum torque $T_r$", "$T_r$ [N m]", _var("torque")),
    Panel(
        "f",
        "logarithmic mission function $\\log_{{10}} M$",
        "$\\log_{{10}} M$",
        _log_mission_function,
    ),
    Panel(
        "g",
        "second-order strain term / $\\varepsilon$ at {probe} km",
        "$\\frac{{1}}{{2}}(\\partial v/\\partial x)^2\\,/\\,\\varepsilon$",
        _var("strain_ratio_probe"),
    ),
)

#: The standard figure set of ``tetherdyn plot`` (any run).
STANDARD_PANELS: tuple[Panel, ...] = (
    Panel("length", "deployed length $l$", "$l$ [km]", _var("length", 1e-3)),
    Panel("length_rate", "reel rate $l'$", "$l'$ [m/s]", _var("length_rate")),
    Panel(
        "libration",
        "libration angle $\\Theta$",
        "$\\Theta$ [deg]",
        _var("libration", 180.0 / np.pi),
    ),
    Panel("torque", "drum torque $T_r$", "$T_r$ [N m]", _var("torque")),
    Panel("mission_function", "mission function", "$\\log_{{10}} M$", _log_mission_function),
    Panel(
        "elastic_u_subsatellite",
        "$u-u_e$ at the subsatellite",
        "$u-u_e$ [m]",
        _var("elastic_u_subsatellite"),
    ),
    Panel(
        "v_probe",
        "$v$ at {probe} km from the subsatellite",
        "$v$ [m]",
        _var("v_probe"),
    ),
    Panel(
        "strain_ratio_probe",
        "strain ratio at {probe} km",
        "$\\frac{{1}}{{2}}(\\partial v/\\partial x)^2\\,/\\,\\varepsilon$",
        _var("strain_ratio_probe"),
    ),
    Panel(
        "tension_reelout", "tension at the reel-out point", "tension [N]", _var("tension_reelout")
    ),
    Panel(
        "excess_energy",
        "energy about the equilibrium $\\hat H - \\hat H_e(l)$",
        "$\\hat H - \\hat H_e$ [J]",
        _excess_energy,
    ),
)


#: The out-of-plane panels of a 3-D run (docs/model_3d.md): phi (Eq. 3D.28) and w at the probe.
OUT_OF_PLANE_PANELS: tuple[Panel, ...] = (
    Panel(
        "libration_out_of_plane",
        "out-of-plane libration angle $\\phi$",
        "$\\phi$ [deg]",
        _var("libration_out_of_plane", 180.0 / np.pi),
    ),
    Panel(
        "w_probe",
        "out-of-plane displacement $w$ at {probe} km from the subsatellite",
        "$w$ [m]",
        _var("w_probe"),
    ),
)

#: File stem (and overview slot) of the subsatellite's track in the local horizontal plane.
TRACK_KEY = "subsatellite_track"
_TRACK_TITLE = "subsatellite track in the local horizontal plane"


def has_out_of_plane(ds: xr.Dataset) -> bool:
    """Whether the results hold out-of-plane motion: a non-zero ``libration_out_of_plane``
    or non-zero ``w`` snapshots (a planar run, or a planar state run through the 3-D
    kernels, has none; files of earlier versions lack both variables)."""
    for name in ("libration_out_of_plane", "w"):
        if name in ds:
            values = np.asarray(ds[name].values, dtype=float)
            if np.any(np.isfinite(values) & (values != 0.0)):
                return True
    return False


def subsatellite_track(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """(Y, Z) in m of the subsatellite relative to the reel-out point O, at every output.

    From the recorded series only: the chord |OS| = l + u_subsatellite, the in-plane angle
    Theta and the out-of-plane angle phi (Eqs. 3D.5, 3D.28) give
    ``Y = |OS| cos(phi) sin(Theta)`` (along-track, the flight direction) and
    ``Z = |OS| sin(phi)`` (along the orbit normal); Z is 0 for a planar file.
    """
    reach = _values(ds, "length") + _values(ds, "u_subsatellite")
    theta = _values(ds, "libration")
    phi = (
        _values(ds, "libration_out_of_plane")
        if "libration_out_of_plane" in ds
        else np.zeros_like(theta)
    )
    return reach * np.cos(phi) * np.sin(theta), reach * np.sin(phi)


def _draw_track(ax: Axes, ds: xr.Dataset, title: str) -> None:
    """The subsatellite's track in the local horizontal plane (along-track Y, orbit-normal Z)."""
    y, z = subsatellite_track(ds)
    ax.set_title(title, fontsize=10)
    ax.plot(y, z, lw=0.7, color="C0", label="subsatellite")
    if y.size:
        ax.plot([y[0]], [z[0]], "o", color="C2", ms=5, label=f"start ({_hours(ds)[0]:g} h)")
        ax.plot([y[-1]], [z[-1]], "s", color="C3", ms=5, label=f"end ({_hours(ds)[-1]:.3g} h)")
    ax.plot([0.0], [0.0], "+", color="0.3", ms=9, label="above O (local vertical)")
    ax.set_xlabel("along-track $Y$ (flight direction) [m]")
    ax.set_ylabel("orbit-normal $Z$ [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 5), useMathText=True)
    ax.legend(loc="best", fontsize=7)


# --------------------------------------------------------------------------------------
# drawing helpers
# --------------------------------------------------------------------------------------


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _slack_spans(ds: xr.Dataset) -> list[tuple[float, float]]:
    """(start, end) in hours of the intervals in which the results record slack."""
    if "slack" not in ds:
        return []
    slack = np.asarray(ds["slack"].values) > 0
    if not slack.any():
        return []
    t = _hours(ds)
    edges = np.diff(np.concatenate(([0], slack.astype(int), [0])))
    starts = [int(i) for i in np.nonzero(edges == 1)[0]]
    ends = [int(i) - 1 for i in np.nonzero(edges == -1)[0]]
    return [
        (float(t[a]), float(t[min(b + 1, t.size - 1)])) for a, b in zip(starts, ends, strict=True)
    ]


def _draw(ax: Axes, ds: xr.Dataset, panel: Panel, title: str, slack: bool = True) -> None:
    t = _hours(ds)
    y = panel.values(ds)
    _, ylabel = panel.labels(ds)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("time [h]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if t.size:
        ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    if not np.isfinite(y).any():
        ax.text(
            0.5,
            0.5,
            "not recorded for this run",
            transform=ax.transAxes,
            ha="center",
            va="center",
            color="0.4",
        )
        return
    ax.plot(t, y, lw=0.7, color="C0")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 5), useMathText=True)
    if panel.key in ("a", "length"):
        target = ds.attrs.get("param.control.target_length")
        if target is not None:
            target = float(target)
            ax.axhline(
                target / 1e3, color="0.5", ls="--", lw=0.8, label=f"target {target / 1e3:g} km"
            )
            length = np.asarray(ds["length"].values, dtype=float)
            ts = settle_time(np.asarray(ds["time"].values), length, target, 0.002)
            if np.isfinite(ts):
                ax.axvline(
                    ts / HOUR,
                    color="C3",
                    ls=":",
                    lw=1.0,
                    label=f"within 0.2 % from {ts / HOUR:.2f} h",
                )
            ax.legend(loc="best", fontsize=8)
    if panel.key in ("e", "torque"):
        ax.axhline(0.0, color="0.5", lw=0.6)
    if panel.key in ("g", "strain_ratio_probe"):
        finite = y[np.isfinite(y)]
        if finite.size and finite.max() > 1.0:
            ax.axhline(
                1.0, color="C3", ls="--", lw=0.8, label="above 1: $\\partial u/\\partial x < 0$"
            )
            ax.legend(loc="best", fontsize=8)
    if slack:
        spans = _slack_spans(ds)
        for a, b in spans:
            ax.axvspan(a, b, color="C3", alpha=0.25, lw=0)
        if spans:  # said in the axis label, so no legend box covers the curve
            ax.set_xlabel("time [h]   (red bands: slack, strain ≤ 0 somewhere)")


def _run_label(ds: xr.Dataset) -> str:
    name = str(ds.attrs.get("title", "tetherdyn run")).removeprefix("tetherdyn run: ")
    dx = ds.attrs.get("dx_m")
    dt = ds.attrs.get("dt_s")
    grid = (
        f", dx = {float(dx):g} m, dt = {float(dt):.4g} s"
        if dx is not None and dt is not None
        else ""
    )
    return f"{name}{grid}"


# --------------------------------------------------------------------------------------
# the paper's Figs. 4 and 5
# --------------------------------------------------------------------------------------


def plot_paper_panel(
    ds: xr.Dataset, figure: int, letter: str, path: str | Path, phase: str | None = None
) -> Path:
    """One panel (``letter`` in ``"abcdefg"``) of the paper's Fig. ``figure`` as a PNG."""
    panels = {p.key: p for p in PAPER_PANELS}
    if letter not in panels:
        raise ValueError(f"panel must be one of {', '.join(panels)}, got {letter!r}")
    panel = panels[letter]
    title, _ = panel.labels(ds)
    fig, ax = plt.subplots(figsize=PANEL_SIZE, constrained_layout=True)
    _draw(ax, ds, panel, f"Fig. {figure}{letter}  {title} during {phase or phase_of(ds)}")
    return _save(fig, path)


def plot_paper_figure(
    ds: xr.Dataset, figure: int, out_dir: str | Path, phase: str | None = None
) -> list[Path]:
    """Figs. ``figure``a-g of the paper from one run: seven panel PNGs and the combined page.

    Writes ``fig{figure}a.png`` ... ``fig{figure}g.png`` and ``fig{figure}.png`` into
    ``out_dir`` and returns their paths (panels first).  ``phase`` ("deployment",
    "retrieval") goes into the titles; by default it is read from the run.
    """
    out = Path(out_dir)
    phase = phase or phase_of(ds)
    paths = [
        plot_paper_panel(ds, figure, panel.key, out / f"fig{figure}{panel.key}.png", phase)
        for panel in PAPER_PANELS
    ]
    fig, axes = plt.subplots(4, 2, figsize=(11, 13), constrained_layout=True)
    for ax, panel in zip(axes.flat, PAPER_PANELS, strict=False):
        title, _ = panel.labels(ds)
        _draw(ax, ds, panel, f"Fig. {figure}{panel.key}  {title}")
    info = axes.flat[-1]
    info.axis("off")
    info.text(0.0, 1.0, _caption(ds), va="top", ha="left", fontsize=9, family="monospace")
    fig.suptitle(f"Fig. {figure}  {phase.capitalize()} ({_run_label(ds)})", fontsize=13)
    paths.append(_save(fig, out / f"fig{figure}.png"))
    return paths


def _caption(ds: xr.Dataset) -> str:
    a = ds.attrs
    lines = [f"run: {_run_label(ds)}"]
    if "param.control.law" in a:
        lines.append(f"{'control law':18s} {a['param.control.law']}")
    gains = {
        "a1, a2, a3": ("a1", "a2", "a3"),
        "p, k": ("p", "k"),
    }
    for label, names in gains.items():
        values = [a.get(f"param.control.{k}") for k in names]
        if all(v is not None for v in values):
            lines.append(f"{label:18s} {', '.join(f'{float(str(v)):g}' for v in values)}")
    keys = [
        ("initial length", "param.initial.length", "{:g} m"),
        ("initial rate", "param.initial.length_rate", "{:g} m/s"),
        ("initial libration", "param.initial.libration_deg", "{:g} deg"),
        ("target length", "param.control.target_length", "{:g} m"),
        ("duration", "param.run.duration", "{:g} s"),
        ("strain model", "param.numerics.strain", "{}"),
        ("Courant number", "courant", "{:.4f}"),
        ("wall time", "wall_time_s", "{:.1f} s"),
        ("tetherdyn", "tetherdyn_version", "{}"),
    ]
    for label, key, fmt in keys:
        if key in a:
            lines.append(f"{label:18s} {fmt.format(a[key])}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------
# Fig. 2
# --------------------------------------------------------------------------------------


def fig2_max_difference(datasets: Sequence[xr.Dataset], scale: float | None = None) -> float:
    """Largest pairwise difference of u at the subsatellite relative to max |u|, in %.

    The runs must share their output times (time steps that divide the output interval).
    ``scale`` (m) replaces max |u| over the runs as the reference.
    """
    us = [np.asarray(ds["u_subsatellite"].values, dtype=float) for ds in datasets]
    n = min(u.size for u in us)
    us = [u[:n] for u in us]
    if scale is None:
        scale = max(float(np.max(np.abs(u))) for u in us)
    worst = max(float(np.max(np.abs(a - b))) for a, b in itertools.combinations(us, 2))
    return 100.0 * worst / scale


def plot_fig2(datasets: Sequence[xr.Dataset], path: str | Path, zoom_s: float = 60.0) -> Path:
    """Fig. 2: u at the subsatellite in stationkeeping for several time steps.

    Top: the whole run; middle: the first ``zoom_s`` seconds (the three curves lie on
    top of each other); bottom: each run's difference from the one with the smallest
    time step, relative to max |u|, in %.
    """
    if len(datasets) < 2:
        raise ValueError("Fig. 2 needs at least two runs")
    order = sorted(range(len(datasets)), key=lambda i: -float(datasets[i].attrs["dt_s"]))
    runs = [datasets[i] for i in order]
    n = min(ds["time"].size for ds in runs)
    styles = ["-", "--", ":"]
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 9.5), constrained_layout=True)
    ref = np.asarray(runs[-1]["u_subsatellite"].values[:n], dtype=float)
    scale = max(float(np.max(np.abs(ds["u_subsatellite"].values[:n]))) for ds in runs)
    for i, ds in enumerate(runs):
        t = np.asarray(ds["time"].values[:n], dtype=float)
        u = np.asarray(ds["u_subsatellite"].values[:n], dtype=float)
        label = f"dt = {float(ds.attrs['dt_s']):.4g} s (dt/dx = {float(ds.attrs['courant']):.4f})"
        axes[0].plot(t / HOUR, u, lw=0.3, ls=styles[i % 3], label=label, color=f"C{i}")
        zoom = t <= t[0] + zoom_s
        axes[1].plot(t[zoom], u[zoom], lw=1.2, ls=styles[i % 3], label=label, color=f"C{i}")
        if i < len(runs) - 1:
            axes[2].plot(
                t / HOUR,
                100.0 * (u - ref) / scale,
                lw=0.5,
                label=f"dt = {float(ds.attrs['dt_s']):.4g} s minus dt = {float(runs[-1].attrs['dt_s']):.4g} s",
                color=f"C{i}",
            )
    worst = fig2_max_difference(runs)
    length = float(runs[0].attrs.get("param.initial.length", 10e3))
    axes[0].set_title(
        f"Fig. 2  Longitudinal elastic displacement u at the subsatellite, stationkeeping at {length / 1e3:g} km",
        fontsize=10,
    )
    axes[0].set_xlabel("time [h]")
    axes[0].set_ylabel("$u$ at the subsatellite [m]")
    axes[1].set_title(
        f"Fig. 2 (detail)  the first {zoom_s:g} s: the three curves coincide", fontsize=10
    )
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("$u$ at the subsatellite [m]")
    axes[2].axhline(0.02, color="C3", ls="--", lw=0.8, label="paper: at most 0.02 %")
    axes[2].axhline(-0.02, color="C3", ls="--", lw=0.8)
    axes[2].set_title(
        f"Fig. 2 (difference)  largest pairwise difference {worst:.4f} % of max |u|", fontsize=10
    )
    axes[2].set_xlabel("time [h]")
    axes[2].set_ylabel("difference / max |u| [%]")
    for ax in axes:
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.45 * (hi - lo))  # room for the legend above the curves
        ax.legend(fontsize=7.5, loc="upper center", ncol=2 if ax is axes[2] else 1, framealpha=0.9)
    for ax in axes:
        ax.grid(alpha=0.3)
    return _save(fig, path)


# --------------------------------------------------------------------------------------
# any run: the standard set, the tether shape, the summary page
# --------------------------------------------------------------------------------------


def _panels(ds: xr.Dataset) -> tuple[Panel, ...]:
    """The time-series panels of ``ds``: the standard ones, then the out-of-plane ones for
    results with out-of-plane motion (:func:`has_out_of_plane`)."""
    return STANDARD_PANELS + (OUT_OF_PLANE_PANELS if has_out_of_plane(ds) else ())


def plot_standard_set(ds: xr.Dataset, out_dir: str | Path) -> list[Path]:
    """The standard figures of a run: one PNG per :data:`STANDARD_PANELS` entry,
    ``energy.png`` and ``overview.png`` (all of them on one page), slack intervals shaded
    red.  With out-of-plane motion (:func:`has_out_of_plane`) also one PNG per
    :data:`OUT_OF_PLANE_PANELS` entry (phi in deg, w at the probe in m) and
    ``subsatellite_track.png``, the subsatellite's track in the local horizontal plane
    (:func:`subsatellite_track`, m), before ``energy.png``."""
    out = Path(out_dir)
    name = _run_label(ds).split(",")[0]
    paths = []
    for panel in _panels(ds):
        title, _ = panel.labels(ds)
        fig, ax = plt.subplots(figsize=PANEL_SIZE, constrained_layout=True)
        _draw(ax, ds, panel, f"{name}: {title}")
        paths.append(_save(fig, out / f"{panel.key}.png"))
    if has_out_of_plane(ds):
        fig, ax = plt.subplots(figsize=PANEL_SIZE, constrained_layout=True)
        _draw_track(ax, ds, f"{name}: {_TRACK_TITLE}")
        paths.append(_save(fig, out / f"{TRACK_KEY}.png"))
    paths.append(plot_energy(ds, out / "energy.png"))
    paths.append(plot_overview(ds, out / "overview.png"))
    return paths


def plot_overview(ds: xr.Dataset, path: str | Path) -> Path:
    """Every :data:`STANDARD_PANELS` entry on one page (``tetherdyn plot``'s
    ``overview.png`` and ``tetherdyn run --plot``), slack intervals shaded red; the title
    names the run, its grid and step, the overrides it was run with and its phase.  With
    out-of-plane motion the :data:`OUT_OF_PLANE_PANELS` and the subsatellite's track
    follow."""
    panels = _panels(ds)
    track = has_out_of_plane(ds)
    n = len(panels) + int(track)
    rows = math.ceil(n / 2)
    fig, axes = plt.subplots(rows, 2, figsize=(11, 3.2 * rows + 0.4), constrained_layout=True)
    for ax, panel in zip(axes.flat, panels, strict=False):
        title, _ = panel.labels(ds)
        _draw(ax, ds, panel, title)
    if track:
        _draw_track(axes.flat[len(panels)], ds, _TRACK_TITLE[:1].upper() + _TRACK_TITLE[1:])
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    spans = _slack_spans(ds)
    slack = f"; slack in {len(spans)} interval(s), shaded" if spans else "; no slack"
    title = f"{_run_label(ds)} ({phase_of(ds)}{slack})"
    overrides = str(ds.attrs.get("overrides", ""))
    if overrides:
        title += f"\n{overrides}"
    fig.suptitle(title, fontsize=12)
    return _save(fig, path)


def plot_energy(ds: xr.Dataset, path: str | Path) -> Path:
    """The energy of a run (J): the Hamiltonian H (Eq. 8), the modified Hamiltonian H_hat
    (Eq. 9) and H_hat_e(l) of the discrete equilibrium (Eq. 11); and the energy balance
    at the moving boundary, H_hat(t) - H_hat(0) against the work -W_reel + E_in that
    crosses the reel-out point (``reel_work``, ``energy_inflow``), with their difference."""
    t = _hours(ds)
    h = _values(ds, "hamiltonian")
    hat = _values(ds, "modified_hamiltonian")
    h_e = _values(ds, "equilibrium_hamiltonian")
    work = _values(ds, "energy_inflow") - _values(ds, "reel_work")
    fig, (top, mid, low) = plt.subplots(
        3, 1, figsize=(8.5, 9.5), sharex=True, constrained_layout=True
    )
    top.plot(t, h - h[0], lw=0.8, label="$H(t) - H(0)$, Eq. (8)")
    top.plot(t, hat - hat[0], lw=0.8, label="$\\hat H(t) - \\hat H(0)$, Eq. (9)")
    top.plot(t, h_e - h_e[0], lw=0.8, ls="--", label="$\\hat H_e(l) - \\hat H_e(l_0)$, Eq. (11)")
    top.set_ylabel("energy change [J]")
    top.set_title(f"{_run_label(ds)}: energy", fontsize=10)
    mid.plot(t, hat - hat[0], lw=0.8, label="$\\hat H(t) - \\hat H(0)$")
    mid.plot(t, work, lw=0.8, ls="--", label="$-W_{reel} + E_{in}$ (work across O)")
    mid.set_ylabel("energy balance [J]")
    low.plot(t, (hat - hat[0]) - work, lw=0.8, color="C3")
    low.set_ylabel("balance residual [J]")
    low.set_xlabel("time [h]")
    for ax in (top, mid, low):
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 5), useMathText=True)
    top.legend(fontsize=8, loc="best")
    mid.legend(fontsize=8, loc="best")
    return _save(fig, path)


def snapshot_index(ds: xr.Dataset, time_s: float) -> int:
    """Index of the u, v snapshot nearest ``time_s`` (s)."""
    ts = np.asarray(ds["snapshot_time"].values, dtype=float)
    if ts.size == 0:
        raise ValueError("the results file has no snapshots")
    return int(np.nanargmin(np.abs(ts - time_s)))


def plot_shape(ds: xr.Dataset, field: str, time_s: float, path: str | Path) -> Path:
    """The tether shape: ``field`` ("u", "v" or, for a 3-D run, "w") against the distance
    from the subsatellite, at the snapshot nearest ``time_s`` (s)."""
    if field not in ("u", "v", "w"):
        raise ValueError(f"field must be 'u', 'v' or 'w', got {field!r}")
    if field not in ds:
        raise ValueError(f"the results file holds no {field} snapshots (w: only a 3-D run)")
    k = snapshot_index(ds, time_s)
    t = float(ds["snapshot_time"].values[k])
    y = np.asarray(ds[field].values[k], dtype=float)
    s = np.asarray(ds["node_distance"].values, dtype=float) / 1e3
    ok = np.isfinite(y)
    length = float(np.interp(t, ds["time"].values, ds["length"].values))
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    # the curve ends at the reel-out point, where u = v = w = 0 (boundary condition 3a)
    xs = np.append(s[ok], length / 1e3)
    ys = np.append(y[ok], 0.0)
    ax.plot(
        xs, ys, lw=1.0, marker="." if ok.sum() <= 60 else None, ms=3, label="tether (mesh nodes)"
    )
    ax.plot([0.0], [y[0]] if ok[0] else [0.0], "o", color="C3", label="subsatellite")
    ax.plot(
        [length / 1e3],
        [0.0],
        "s",
        color="0.2",
        label=f"reel-out point O (l = {length / 1e3:.2f} km)",
    )
    what = {
        "u": "longitudinal displacement u",
        "v": "transverse displacement v",
        "w": "out-of-plane displacement w",
    }[field]
    ax.set_title(
        f"{_run_label(ds).split(',')[0]}: {what} along the tether at t = {t / HOUR:.2f} h",
        fontsize=10,
    )
    ax.set_xlabel("unstretched distance from the subsatellite [km]")
    ax.set_ylabel(f"${field}$ [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return _save(fig, path)
