"""Figures of a sweep's results (``OUT/sweep.nc``): metric maps, line plots, Monte Carlo
histograms.

Reads the sweep Dataset only: plotting never re-runs a case.  Each figure is one PNG per
metric, named after what it shows (``<metric>`` is the metric's name in the Dataset, e.g.
``settle_time_0.2pct_s``), and, when more than one metric is drawn, one page with all:

- grid, two axes (or more, the rest held at one value): ``map_<metric>.png``, the metric
  over the two axes; ``maps.png``;
- grid with one axis, and zip: ``line_<metric>.png``, the metric against the (first) axis;
  ``lines.png``;
- monte_carlo: ``hist_<metric>.png``, the metric's histogram; ``hists.png``; and
  ``scatter.png``, each metric against each sampled input.

Cases that did not complete (diverged, stopped, error or pending) are crossed out: their
cell in a map, a red cross on the bottom edge of the panel (at the case's abscissa) in a
line or scatter plot; histograms leave them out and say how many.  A metric that is NaN for
a completed case (a settle time not reached within the run) is a grey cell labelled "never"
in a map and an orange triangle on the top edge of a line or scatter plot, with the legend
entry "not reached within the run".  Tick labels that would overlap are turned, then
thinned.
"""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.axis import Axis as MplAxis
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from .errors import ConfigError
from .sweep import DATASET_FILE, DEFAULT_METRIC, open_sweep

#: Metrics drawn by default (those present): the settle time within 0.2 % of the target
#: (as `tetherdyn run` and the paper report give it), peak libration, torque range, peak
#: elastic displacements.
DEFAULT_METRICS = (
    DEFAULT_METRIC,
    "peak_libration_deg",
    "torque_min_Nm",
    "torque_max_Nm",
    "peak_abs_u_subsatellite_m",
    "peak_abs_v_probe_m",
)

#: Legend entry of a completed case whose settle time is NaN.
NOT_REACHED = "not reached within the run"

#: At most this many distinct axis values get a tick each (more: evenly spaced ticks).
MAX_VALUE_TICKS = 12

_DISPLAY: dict[str, tuple[float, bool, str]] = {
    # name: (scale, take |.|, label)
    "settle_time_1pct_s": (1 / 3600, False, "time to within 1% of target [h]"),
    "settle_time_0.5pct_s": (1 / 3600, False, "time to within 0.5% of target [h]"),
    "settle_time_0.2pct_s": (1 / 3600, False, "time to within 0.2% of target [h]"),
    "settle_time_0.1pct_s": (1 / 3600, False, "time to within 0.1% of target [h]"),
    "peak_libration_deg": (1.0, True, "peak |libration| [deg]"),
    "reeling_mean_libration_deg": (1.0, False, "mean libration while reeling [deg]"),
    "torque_min_Nm": (1.0, False, "minimum drum torque [N m]"),
    "torque_max_Nm": (1.0, False, "maximum drum torque [N m]"),
    "torque_steady_Nm": (1.0, False, "steady drum torque [N m]"),
    "peak_abs_u_subsatellite_m": (1.0, False, "peak |u − u_e| at subsatellite [m]"),
    "peak_abs_v_probe_m": (1.0, False, "peak |v| at probe [m]"),
    "final_length_m": (1e-3, False, "final length [km]"),
    "slack": (1.0, False, "slack (1 = yes)"),
    "wall_time_s": (1.0, False, "wall time [s]"),
}


def is_sweep(source: str | Path) -> bool:
    """True for a sweep folder or a sweep's ``sweep.nc``."""
    path = Path(source)
    return (path / DATASET_FILE).exists() if path.is_dir() else path.name == DATASET_FILE


def _label(ds: xr.Dataset, name: str) -> str:
    if name in _DISPLAY:
        return _DISPLAY[name][2]
    units = ds[name].attrs.get("units", "")
    return f"{name} [{units}]" if units and units != "1" else name


def _values(ds: xr.Dataset, name: str) -> np.ndarray:
    scale, absolute, _ = _DISPLAY.get(name, (1.0, False, ""))
    v = np.asarray(ds[name].values, dtype=float) * scale
    return np.abs(v) if absolute else v


def _axis_label(ds: xr.Dataset, key: str) -> str:
    units = ds[key].attrs.get("units", "")
    return f"{key} [{units}]" if units and units != "1" else key


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "—"
    a = abs(v)
    if a >= 1000:
        return f"{v:.0f}"
    if a >= 10:
        return f"{v:.1f}"
    return f"{v:.3g}"


def _metrics(ds: xr.Dataset, metrics: Sequence[str] | None) -> list[str]:
    if metrics is not None:
        for m in metrics:
            if m not in ds:
                raise ConfigError(
                    "metric",
                    f"{m!r} is not in the sweep (has: {', '.join(str(v) for v in ds.data_vars)})",
                )
        return list(metrics)
    chosen = [m for m in DEFAULT_METRICS if m in ds]
    return chosen or [str(v) for v in ds.data_vars if ds[v].dtype.kind == "f"][:6]


def _tick(v: Any) -> str:
    return f"{v:g}" if isinstance(v, (float, np.floating)) else str(v)


def _title(ds: xr.Dataset, extra: str = "") -> str:
    a = ds.attrs
    done = f"{a.get('completed', '?')} of {a.get('cases', '?')} cases completed"
    if int(a.get("failed", 0)):
        done += f", {a['failed']} failed"
    if int(a.get("pending", 0)):
        done += f", {a['pending']} pending"
    return f"{a.get('title', 'tetherdyn sweep')} ({done}){extra}"


def _suptitle(fig: Figure, text: str, fontsize: float) -> None:
    """The figure's title, each line wrapped to the figure's width."""
    width = int(fig.get_figwidth() * 72 / (0.55 * fontsize))
    lines = [w for line in text.split("\n") for w in textwrap.wrap(line, max(width, 20))]
    fig.suptitle("\n".join(lines), fontsize=fontsize)


def _grid(n: int) -> tuple[int, int]:
    cols = min(3, n)
    return math.ceil(n / cols), cols


def _subplots(n: int, width: float, height: float) -> tuple[Figure, np.ndarray]:
    rows, cols = _grid(n)
    fig, axs = plt.subplots(
        rows, cols, figsize=(width * cols, height * rows), squeeze=False, constrained_layout=True
    )
    for ax in list(axs.flat)[n:]:
        ax.set_visible(False)
    return fig, axs


def plot_sweep(
    source: str | Path | xr.Dataset,
    out_dir: str | Path | None = None,
    *,
    metrics: Sequence[str] | None = None,
    axes: Sequence[str] | None = None,
    select: Mapping[str, Any] | None = None,
) -> list[Path]:
    """Draw the figures of a sweep (a folder, its ``sweep.nc`` or the Dataset); PNG files.

    ``out_dir``: where the PNGs go (default: the sweep folder).  ``metrics``: which to draw
    (default :data:`DEFAULT_METRICS`: the settle time within 0.2 % of the target, peak
    libration, torque range, peak elastic displacements).  ``axes``: the one or two grid
    axes (default: the first two); any other grid axis is held at ``select[key]`` (default:
    its first value).  Returns the files written: ``map_<metric>.png`` (two axes),
    ``line_<metric>.png`` (one axis, zip) or ``hist_<metric>.png`` (monte_carlo) for each
    metric, then ``maps.png`` / ``lines.png`` / ``hists.png`` with all of them when there
    is more than one, and ``scatter.png`` (monte_carlo).
    """
    if isinstance(source, xr.Dataset):
        ds = source
        folder = Path(out_dir) if out_dir is not None else Path.cwd()
    else:
        ds = open_sweep(source)
        src = Path(source)
        folder = Path(out_dir) if out_dir is not None else (src if src.is_dir() else src.parent)
    folder.mkdir(parents=True, exist_ok=True)
    names = _metrics(ds, metrics)
    mode = ds.attrs.get("mode", "grid")
    keys = json.loads(ds.attrs.get("axes", "[]"))
    if mode == "monte_carlo":
        paths = _each(lambda ms: figure_histograms(ds, ms), names, folder, "hist")
        paths.append(_save(figure_scatter(ds, names, keys), folder / "scatter.png", dpi=100))
        return paths
    if mode == "zip":
        note = _zip_note(keys)
        return _each(lambda ms: figure_lines(ds, ms, keys[0], note=note), names, folder, "line")
    axes = list(axes) if axes is not None else keys[:2]
    for k in axes:
        if k not in keys:
            raise ConfigError(
                "axes", f"{k!r} is not an axis of the sweep (axes: {', '.join(keys)})"
            )
    if not 1 <= len(axes) <= 2:
        raise ConfigError("axes", "give one or two axes")
    held = {k: (select or {}).get(k, ds[k].values[0]) for k in keys if k not in axes}
    note = ""
    if held:
        try:
            ds = ds.sel(held)
        except KeyError as exc:
            raise ConfigError("select", f"no such value in the sweep: {exc}") from None
        note = "; " + ", ".join(f"{k} = {_tick(v)}" for k, v in held.items())
    if len(axes) == 1:
        return _each(lambda ms: figure_lines(ds, ms, axes[0], note=note), names, folder, "line")
    return _each(lambda ms: figure_maps(ds, ms, axes[0], axes[1], note=note), names, folder, "map")


def _each(
    draw: Callable[[list[str]], Figure], names: list[str], folder: Path, kind: str
) -> list[Path]:
    """``<kind>_<metric>.png`` for each metric, then ``<kind>s.png`` with all of them."""
    paths = [_save(draw([m]), folder / f"{kind}_{m}.png") for m in names]
    if len(names) > 1:
        paths.append(_save(draw(names), folder / f"{kind}s.png"))
    return paths


def _save(fig: Figure, path: Path, dpi: int = 110) -> Path:
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _zip_note(keys: list[str]) -> str:
    return f"; together with {', '.join(keys[1:])}" if len(keys) > 1 else ""


def _log_axis(v: np.ndarray) -> bool:
    """A log axis for positive values spanning a factor of 20 or more, or of 4 or more
    when they are spaced more evenly in log than in value (0.001, 0.002, 0.004, ...)."""
    v = np.unique(v[np.isfinite(v)])
    if v.size < 3 or not bool(np.all(v > 0)):
        return False
    span = v.max() / v.min()
    if span >= 20:
        return True

    def unevenness(d: np.ndarray) -> float:
        return float(np.std(d) / np.mean(d))

    return span >= 4 and unevenness(np.diff(np.log(v))) < unevenness(np.diff(v))


# ----------------------------------------------------------------------------- tick labels


def _value_ticks(axis: MplAxis, values: np.ndarray, log: bool) -> None:
    """Ticks at the swept values themselves (up to :data:`MAX_VALUE_TICKS` of them), else
    evenly spaced ones; labels in plain ``%g`` (no offset, no minor labels on a log axis)."""
    distinct = np.unique(values[np.isfinite(values)])
    if log:
        axis.set_minor_formatter(NullFormatter())
    if 0 < distinct.size <= MAX_VALUE_TICKS:
        axis.set_ticks(distinct, [_tick(float(v)) for v in distinct])
        return
    axis.set_major_locator(LogLocator() if log else MaxNLocator(nbins=6))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: _tick(float(v))))


def _shown_labels(axis: MplAxis, renderer: Any) -> list[Any]:
    """Window extents of the major tick labels drawn (non-empty, within the view)."""
    lo, hi = sorted(axis.get_view_interval())
    tol = 1e-9 * max(abs(lo), abs(hi), 1e-300)
    return [
        t.label1.get_window_extent(renderer)
        for t in axis.get_major_ticks()
        if t.label1.get_visible() and t.label1.get_text() and lo - tol <= t.get_loc() <= hi + tol
    ]


def _overlap(axis: MplAxis, renderer: Any, gap: float = 2.0) -> bool:
    boxes = sorted(_shown_labels(axis, renderer), key=lambda b: (b.x0, b.y0))
    return any(
        a.x0 - gap < b.x1 and b.x0 - gap < a.x1 and a.y0 - gap < b.y1 and b.y0 - gap < a.y1
        for i, a in enumerate(boxes)
        for b in boxes[i + 1 :]
    )


def _declutter(fig: Figure) -> None:
    """Turn x tick labels that overlap by 45 degrees; then keep every k-th label (x and y)
    until none overlap (the other ticks stay, unlabelled)."""
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    turned = False
    for ax in axes:
        if _overlap(ax.xaxis, renderer):
            ax.tick_params(axis="x", labelrotation=45)
            for t in ax.get_xticklabels():
                t.set_horizontalalignment("right")
                t.set_rotation_mode("anchor")
            turned = True
    if turned:
        fig.canvas.draw()
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            if not _overlap(axis, renderer):
                continue
            ticks = [t for t in axis.get_major_ticks() if t.label1.get_text()]
            locs = [t.get_loc() for t in ticks]
            labels = [t.label1.get_text() for t in ticks]
            for k in range(2, len(locs) + 1):
                axis.set_ticks(locs[::k], labels[::k])
                axis.set_ticks(locs, minor=True)
                axis.set_minor_formatter(NullFormatter())
                fig.canvas.draw()
                if not _overlap(axis, renderer):
                    break


# ----------------------------------------------------------------------------- figures


def figure_maps(
    ds: xr.Dataset, names: Sequence[str], xkey: str, ykey: str, note: str = ""
) -> Figure:
    """A map per metric over two grid axes; each cell labelled with its value (up to 100
    cells), a case that did not complete crossed out, a NaN value "never"/"n/a"."""
    sub = ds.transpose(ykey, xkey)
    xs, ys = sub[xkey].values, sub[ykey].values
    ok = sub["status"].values == "completed"
    fig, axs = _subplots(len(names), 4.6, 3.9)
    annotate = xs.size * ys.size <= 100
    grey = False
    for ax, name in zip(axs.flat, names, strict=False):
        v = _values(sub, name)
        shown = np.where(ok, v, np.nan)
        grey |= bool((ok & ~np.isfinite(v)).any())
        nan_text = "never" if name.startswith("settle_time") else "n/a"
        finite = shown[np.isfinite(shown)]
        ax.set_facecolor("0.85")
        if finite.size:
            lo, hi = float(finite.min()), float(finite.max())
            if lo == hi:
                lo, hi = lo - 0.5, hi + 0.5
            im = ax.pcolormesh(
                np.arange(xs.size + 1) - 0.5,
                np.arange(ys.size + 1) - 0.5,
                np.ma.masked_invalid(shown),
                cmap="viridis",
                vmin=lo,
                vmax=hi,
                shading="flat",
            )
            fig.colorbar(im, ax=ax, shrink=0.9)
        for i in range(ys.size):
            for j in range(xs.size):
                if not ok[i, j]:
                    ax.text(j, i, "✗", ha="center", va="center", color="crimson", fontsize=14)
                elif annotate:
                    val = shown[i, j]
                    if math.isfinite(val) and finite.size:
                        dark = (val - finite.min()) < 0.6 * (finite.max() - finite.min() + 1e-300)
                        color = "white" if dark else "black"
                    else:
                        color = "0.3"
                    text = _fmt(val) if math.isfinite(val) else nan_text
                    ax.text(j, i, text, ha="center", va="center", color=color, fontsize=8)
        ax.set_xlim(-0.5, xs.size - 0.5)
        ax.set_ylim(-0.5, ys.size - 0.5)
        ax.set_xticks(np.arange(xs.size), [_tick(x) for x in xs])
        ax.set_yticks(np.arange(ys.size), [_tick(y) for y in ys])
        ax.set_xlabel(_axis_label(ds, xkey))
        ax.set_ylabel(_axis_label(ds, ykey))
        ax.set_title(_label(ds, name), fontsize=10)
    if (~ok).any():
        note += "\n✗: the case did not complete (diverged or stopped: see status and message)"
    if grey:
        note += "\ngrey: no value (a settle time: not reached within the run)"
    _suptitle(fig, _title(ds, note), 11)
    _declutter(fig)
    return fig


def _mark_missing(
    ax: Any, x: np.ndarray, v: np.ndarray, status: np.ndarray, name: str, legend: bool = True
) -> dict[str, np.ndarray]:
    """Mark the cases a line or scatter plot cannot place, at their abscissa on the panel's
    edges: a completed case with a NaN value (orange triangle, top; a settle time: "not
    reached within the run") and a case that did not complete (red cross, bottom).
    Returns the abscissae marked, by legend entry."""
    ok = status == "completed"
    marked: dict[str, np.ndarray] = {}
    edge = ax.get_xaxis_transform()  # x in data, y in axes fraction
    never = ok & ~np.isfinite(v)
    if never.any():
        label = NOT_REACHED if name.startswith("settle_time") else "no value (NaN)"
        ax.plot(
            x[never],
            np.full(int(never.sum()), 0.96),
            "^",
            ls="none",
            color="darkorange",
            ms=7,
            mec="0.2",
            transform=edge,
            clip_on=False,
            label=label,
            zorder=5,
        )
        marked[label] = x[never]
    if (~ok).any():
        label = f"did not complete ({', '.join(sorted({str(s) for s in status[~ok]}))})"
        ax.plot(
            x[~ok],
            np.full(int((~ok).sum()), 0.04),
            "x",
            ls="none",
            color="crimson",
            ms=8,
            mew=2,
            transform=edge,
            clip_on=False,
            label=label,
            zorder=5,
        )
        marked[label] = x[~ok]
    if marked:
        ax.margins(y=0.15)  # room on the edges for the marks
        if legend:
            ax.legend(fontsize=7, loc="best")
    return marked


def figure_lines(ds: xr.Dataset, names: Sequence[str], xkey: str, note: str = "") -> Figure:
    """Each metric against one axis (a one-axis grid, or zip), ticks at the swept values.

    A case the line cannot show is marked at its axis value on the panel's edge, named in
    the legend: a completed case whose value is NaN on the top edge (a settle time:
    :data:`NOT_REACHED`), a case that did not complete on the bottom edge."""
    x = ds[xkey].values
    status = np.asarray(ds["status"].values).astype(str)
    ok = status == "completed"
    numeric = x.dtype.kind in "fiu"
    pos = np.asarray(x, dtype=float) if numeric else np.arange(x.size, dtype=float)
    order = np.argsort(pos, kind="stable")
    log = numeric and _log_axis(pos)
    fig, axs = _subplots(len(names), 4.6, 3.4)
    for ax, name in zip(axs.flat, names, strict=False):
        v = np.where(ok, _values(ds, name), np.nan)
        ax.plot(pos[order], v[order], "o-", ms=4, lw=1, color="tab:blue")
        _mark_missing(ax, pos, v, status, name)
        if log:
            ax.set_xscale("log")
        if numeric:
            _value_ticks(ax.xaxis, pos, log)
        else:
            ax.set_xticks(pos, [str(s) for s in x])
        ax.set_xlabel(_axis_label(ds, xkey))
        ax.set_ylabel(_label(ds, name))
        ax.grid(alpha=0.3)
    _suptitle(fig, _title(ds, note), 11)
    _declutter(fig)
    return fig


def figure_histograms(ds: xr.Dataset, names: Sequence[str]) -> Figure:
    """A histogram per metric over the completed cases, with its median and 5-95 % range."""
    ok = ds["status"].values == "completed"
    fig, axs = _subplots(len(names), 4.6, 3.4)
    for ax, name in zip(axs.flat, names, strict=False):
        v = _values(ds, name)[ok]
        finite = v[np.isfinite(v)]
        bins = max(5, min(40, int(math.sqrt(max(finite.size, 1))) * 2))
        if finite.size:
            ax.hist(finite, bins=bins, color="tab:blue", alpha=0.85)
            q = np.percentile(finite, [5, 50, 95])
            for val, style in zip(q, (":", "-", ":"), strict=True):
                ax.axvline(val, color="k", ls=style, lw=1)
            stats = f"median {_fmt(q[1])}, 5–95%: {_fmt(q[0])} .. {_fmt(q[2])}"
        else:
            stats = "no finite values"
        missing = v.size - finite.size
        if missing:
            never = "not reached" if name.startswith("settle_time") else "NaN"
            stats += f"; {missing} {never}"
        ax.set_xlabel(_label(ds, name))
        ax.set_ylabel("cases")
        ax.set_title(stats, fontsize=8)
        ax.grid(alpha=0.3)
    dist = ds.attrs.get("distributions", "")
    extra = ""
    if dist:
        extra = "\n" + ", ".join(f"{k} ~ {d}" for k, d in json.loads(dist).items())
    _suptitle(fig, _title(ds, extra), 10)
    _declutter(fig)
    return fig


def figure_scatter(ds: xr.Dataset, names: Sequence[str], keys: Sequence[str]) -> Figure:
    """Each metric (rows) against each sampled numeric input (columns, up to four); cases
    without a value marked on the edges as in :func:`figure_lines`."""
    status = np.asarray(ds["status"].values).astype(str)
    ok = status == "completed"
    keys = [k for k in keys if ds[k].dtype.kind in "fiu"][:4] or ["case"]
    fig, axs = plt.subplots(
        len(names),
        len(keys),
        figsize=(3.6 * len(keys), 2.6 * len(names)),
        squeeze=False,
        constrained_layout=True,
    )
    for i, name in enumerate(names):
        v = np.where(ok, _values(ds, name), np.nan)
        for j, key in enumerate(keys):
            ax = axs[i, j]
            x = np.asarray(ds[key].values, dtype=float)
            ax.plot(x[ok], v[ok], ".", ms=4)
            _mark_missing(ax, x, v, status, name, legend=j == 0)
            if i == len(names) - 1:
                ax.set_xlabel(_axis_label(ds, key))
            if j == 0:
                ax.set_ylabel(_label(ds, name), fontsize=8)
            ax.grid(alpha=0.3)
    _suptitle(fig, _title(ds), 10)
    _declutter(fig)
    return fig
