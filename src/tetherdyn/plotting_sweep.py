"""Figures of a sweep's results (``OUT/sweep.nc``): metric maps and Monte Carlo histograms.

Reads the sweep Dataset only: plotting never re-runs a case.

- grid, two axes (or more, the rest held at one value): a map per metric over the two axes;
- grid with one axis, and zip: each metric against the (first) axis;
- monte_carlo: a histogram per metric, and each metric against each sampled input.

Cases that did not complete are crossed out (maps) or left out (histograms, with the
count in the title); a metric that is NaN for a completed case (a deployment that never
settles within the run) shows as a grey, labelled cell.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from .errors import ConfigError
from .sweep import DATASET_FILE, open_sweep

#: Metrics drawn by default (those present), with a display scale and label.
DEFAULT_METRICS = (
    "settle_time_1pct_s",
    "peak_libration_deg",
    "torque_min_Nm",
    "torque_max_Nm",
    "peak_abs_u_subsatellite_m",
    "peak_abs_v_probe_m",
)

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


def _grid(n: int) -> tuple[int, int]:
    cols = min(3, n)
    return math.ceil(n / cols), cols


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
    (default: settle time, peak libration, torque range, peak elastic displacements).
    ``axes``: the one or two grid axes of the maps (default: the first two); any other grid
    axis is held at ``select[key]`` (default: its first value).  Returns the files written.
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
        return [
            _histograms(ds, names, folder / "hist.png"),
            _scatter(ds, names, keys, folder / "scatter.png"),
        ]
    if mode == "zip":
        return [_lines(ds, names, keys[0], folder / "map.png", note=_zip_note(keys))]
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
        return [_lines(ds, names, axes[0], folder / "map.png", note=note)]
    return [_maps(ds, names, axes[0], axes[1], folder / "map.png", note=note)]


def _zip_note(keys: list[str]) -> str:
    return f"; together with {', '.join(keys[1:])}" if len(keys) > 1 else ""


def _log_axis(v: np.ndarray) -> bool:
    v = v[np.isfinite(v)]
    return v.size > 2 and bool(np.all(v > 0)) and v.max() / v.min() >= 20


def _maps(ds: xr.Dataset, names: list[str], xkey: str, ykey: str, path: Path, note: str) -> Path:
    sub = ds.transpose(ykey, xkey)
    xs, ys = sub[xkey].values, sub[ykey].values
    ok = sub["status"].values == "completed"
    rows, cols = _grid(len(names))
    fig, axs = plt.subplots(
        rows, cols, figsize=(4.6 * cols, 3.9 * rows), squeeze=False, constrained_layout=True
    )
    annotate = xs.size * ys.size <= 100
    for ax, name in zip(axs.flat, names, strict=False):
        v = _values(sub, name)
        shown = np.where(ok, v, np.nan)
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
        ax.set_xticks(np.arange(xs.size), [_tick(x) for x in xs], rotation=45 if xs.size > 6 else 0)
        ax.set_yticks(np.arange(ys.size), [_tick(y) for y in ys])
        ax.set_xlabel(_axis_label(ds, xkey))
        ax.set_ylabel(_axis_label(ds, ykey))
        ax.set_title(_label(ds, name), fontsize=10)
    for ax in list(axs.flat)[len(names) :]:
        ax.set_visible(False)
    if (~ok).any():
        note += "\n✗: the case did not complete (diverged or stopped: see status and message)"
    fig.suptitle(_title(ds, note), fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _lines(ds: xr.Dataset, names: list[str], xkey: str, path: Path, note: str) -> Path:
    x = ds[xkey].values
    ok = ds["status"].values == "completed"
    numeric = x.dtype.kind in "fiu"
    rows, cols = _grid(len(names))
    fig, axs = plt.subplots(
        rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False, constrained_layout=True
    )
    pos = x if numeric else np.arange(x.size)
    order = np.argsort(pos, kind="stable")
    for ax, name in zip(axs.flat, names, strict=False):
        v = np.where(ok, _values(ds, name), np.nan)
        ax.plot(pos[order], v[order], "o-", ms=4, lw=1)
        if (~ok).any():
            ax.plot(pos[~ok], np.zeros((~ok).sum()), "x", color="crimson", label="did not complete")
            ax.legend(fontsize=8)
        if numeric and _log_axis(np.asarray(pos, dtype=float)):
            ax.set_xscale("log")
        if not numeric:
            ax.set_xticks(pos, [str(s) for s in x])
        ax.set_xlabel(_axis_label(ds, xkey))
        ax.set_ylabel(_label(ds, name))
        ax.grid(alpha=0.3)
    for ax in list(axs.flat)[len(names) :]:
        ax.set_visible(False)
    fig.suptitle(_title(ds, note), fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _histograms(ds: xr.Dataset, names: list[str], path: Path) -> Path:
    ok = ds["status"].values == "completed"
    rows, cols = _grid(len(names))
    fig, axs = plt.subplots(
        rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False, constrained_layout=True
    )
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
            stats += f"; {missing} NaN (never)"
        ax.set_xlabel(_label(ds, name))
        ax.set_ylabel("cases")
        ax.set_title(stats, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axs.flat)[len(names) :]:
        ax.set_visible(False)
    dist = ds.attrs.get("distributions", "")
    extra = ""
    if dist:
        extra = "\n" + ", ".join(f"{k} ~ {d}" for k, d in json.loads(dist).items())
    fig.suptitle(_title(ds, extra), fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _scatter(ds: xr.Dataset, names: list[str], keys: list[str], path: Path) -> Path:
    ok = ds["status"].values == "completed"
    keys = [k for k in keys if ds[k].dtype.kind in "fiu"][:4]
    if not keys:
        keys = ["case"]
    fig, axs = plt.subplots(
        len(names),
        len(keys),
        figsize=(3.6 * len(keys), 2.6 * len(names)),
        squeeze=False,
        constrained_layout=True,
    )
    for i, name in enumerate(names):
        v = _values(ds, name)
        for j, key in enumerate(keys):
            ax = axs[i, j]
            x = np.asarray(ds[key].values, dtype=float)
            ax.plot(x[ok], v[ok], ".", ms=4)
            if (~ok).any():
                ax.plot(
                    x[~ok],
                    np.full((~ok).sum(), np.nanmin(v[ok]) if ok.any() else 0),
                    "x",
                    color="crimson",
                )
            if i == len(names) - 1:
                ax.set_xlabel(_axis_label(ds, key))
            if j == 0:
                ax.set_ylabel(_label(ds, name), fontsize=8)
            ax.grid(alpha=0.3)
    fig.suptitle(_title(ds), fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
