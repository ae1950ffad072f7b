"""Animation of a run in the orbital frame, from a results file (``tetherdyn animate``).

One frame per u, v snapshot.  The frame is the orbital (Hill) frame of ``docs/model.md``:
X along the local vertical (radially outwards), Y along the local horizontal (the flight
direction), the reel-out point O at the origin.  Node j, at unstretched distance
``node_distance_j`` from the subsatellite, sits at

    R_j = (x_j + u_j) e_x + k v_j e_y,   x_j = l - node_distance_j,
    e_x = (cos Theta, sin Theta),  e_y = (-sin Theta, cos Theta)

(X, Y components) with l and Theta interpolated from the time series to the snapshot
time.  The transverse deflection v is exaggerated by the factor k (stated in every
frame); u is drawn to scale.  GIF frames are written with Pillow, MP4 with the ffmpeg
binary shipped in the imageio-ffmpeg wheel.  Reads the file only; never re-runs physics.

A results file with out-of-plane motion (``plotting.has_out_of_plane``) is drawn in 3-D
(:func:`tether_positions_3d`): Z along the orbit normal, the tether frame of
docs/model_3d.md (Eqs. 3D.5-3D.6) at Theta and the out-of-plane angle phi,

    R_j = (x_j + u_j) e_x + k (v_j e_y + w_j e_z),
    e_x = (cos phi cos Theta, cos phi sin Theta, sin phi),  e_y = (-sin Theta, cos Theta, 0),
    e_z = (-sin phi cos Theta, -sin phi sin Theta, cos phi),

in two projections side by side, Y-X (in the orbit plane, as for a planar run) and Z-X
(seen along the flight direction), the factor k on v and w stated in the title.  The
angles Theta and phi are drawn to scale.  A planar file gets the planar animation.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .errors import ConfigError
from .plotting import has_out_of_plane

HOUR = 3600.0
#: Frame size in pixels (width, height): multiples of 16 for the H.264 encoder.
FRAME_SIZE = (800, 640)
FORMATS = (".gif", ".mp4")

__all__ = ["FORMATS", "animate", "default_exaggeration", "tether_positions", "tether_positions_3d"]


def tether_positions(
    ds: xr.Dataset, k: int, exaggeration: float = 1.0
) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """(X, Y) in m of the deployed nodes of snapshot ``k`` (subsatellite first, then
    towards O, ending at O itself), and the snapshot's time (s), length l (m) and
    libration Theta (rad)."""
    t = float(ds["snapshot_time"].values[k])
    time = np.asarray(ds["time"].values, dtype=float)
    length = float(np.interp(t, time, np.asarray(ds["length"].values, dtype=float)))
    theta = float(np.interp(t, time, np.asarray(ds["libration"].values, dtype=float)))
    u = np.asarray(ds["u"].values[k], dtype=float)
    v = np.asarray(ds["v"].values[k], dtype=float)
    s = np.asarray(ds["node_distance"].values, dtype=float)
    ok = np.isfinite(u) & np.isfinite(v) & (s <= length + 1e-9)
    along = (length - s[ok]) + u[ok]
    across = exaggeration * v[ok]
    c, sn = math.cos(theta), math.sin(theta)
    X = np.append(along * c - across * sn, 0.0)
    Y = np.append(along * sn + across * c, 0.0)
    return X, Y, t, length, theta


def tether_positions_3d(
    ds: xr.Dataset, k: int, exaggeration: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float, float]:
    """(X, Y, Z) in m of the deployed nodes of snapshot ``k`` of a 3-D run (subsatellite
    first, ending at O), v and w times ``exaggeration``, and the snapshot's time (s),
    length l (m), libration Theta and out-of-plane angle phi (rad), the angles
    interpolated from the series ``libration`` and ``libration_out_of_plane``."""
    t = float(ds["snapshot_time"].values[k])
    time = np.asarray(ds["time"].values, dtype=float)
    length = float(np.interp(t, time, np.asarray(ds["length"].values, dtype=float)))
    theta = float(np.interp(t, time, np.asarray(ds["libration"].values, dtype=float)))
    phi = float(np.interp(t, time, np.asarray(ds["libration_out_of_plane"].values, dtype=float)))
    u = np.asarray(ds["u"].values[k], dtype=float)
    v = np.asarray(ds["v"].values[k], dtype=float)
    w = np.asarray(ds["w"].values[k], dtype=float)
    s = np.asarray(ds["node_distance"].values, dtype=float)
    ok = np.isfinite(u) & np.isfinite(v) & np.isfinite(w) & (s <= length + 1e-9)
    along = (length - s[ok]) + u[ok]
    across, normal = exaggeration * v[ok], exaggeration * w[ok]
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(phi), math.sin(phi)
    X = np.append(along * cp * ct - across * st - normal * sp * ct, 0.0)
    Y = np.append(along * cp * st + across * ct - normal * sp * st, 0.0)
    Z = np.append(along * sp + normal * cp, 0.0)
    return X, Y, Z, t, length, theta, phi


def default_exaggeration(ds: xr.Dataset) -> float:
    """A 1-2-5 factor that draws the largest |v| (and |w|, in 3-D) of the run at about 5 %
    of the largest length."""
    v = np.asarray(ds["v"].values, dtype=float)
    if "w" in ds:
        v = np.concatenate((v.ravel(), np.asarray(ds["w"].values, dtype=float).ravel()))
    vmax = float(np.nanmax(np.abs(v))) if np.isfinite(v).any() else 0.0
    lmax = float(np.nanmax(ds["length"].values))
    if vmax <= 0.0:
        return 1.0
    target = 0.05 * lmax / vmax
    if target <= 1.0:
        return 1.0
    exponent = math.floor(math.log10(target))
    for mantissa in (5, 2, 1):
        value = mantissa * 10.0**exponent
        if value <= target:
            return float(value)
    return 1.0  # pragma: no cover


def _frames(ds: xr.Dataset, max_frames: int) -> np.ndarray:
    ts = np.asarray(ds["snapshot_time"].values, dtype=float)
    idx = np.nonzero(np.isfinite(ts))[0]
    if idx.size == 0:
        raise ConfigError("results", "the results file has no u, v snapshots to animate")
    if idx.size > max_frames:
        idx = idx[np.unique(np.linspace(0, idx.size - 1, max_frames).round().astype(int))]
    return idx


def animate(
    ds: xr.Dataset,
    path: str | Path,
    exaggeration: float | None = None,
    fps: float = 8.0,
    max_frames: int = 600,
    progress: bool | None = None,
) -> Path:
    """Write the animation of ``ds`` to ``path`` (``.gif`` or ``.mp4``) and return the path.

    ``exaggeration``: factor on the transverse deflection v (default
    :func:`default_exaggeration`); ``progress``: a tqdm bar on stderr (default: only when
    stderr is a terminal).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ConfigError("--out", f"{path.name}: the animation must end in .gif or .mp4")
    if not (fps > 0 and math.isfinite(fps)):
        raise ConfigError("--fps", f"{fps!r} must be a positive number")
    factor = default_exaggeration(ds) if exaggeration is None else float(exaggeration)
    if not (factor > 0 and math.isfinite(factor)):
        raise ConfigError("--exaggeration", f"{exaggeration!r} must be a positive number")
    frames = _frames(ds, max_frames)
    name = str(ds.attrs.get("title", "tetherdyn run")).removeprefix("tetherdyn run: ")
    if has_out_of_plane(ds) and "w" in ds:
        return _animate_3d(ds, path, name, frames, factor, fps, progress)

    # fixed limits for the whole run (km)
    xs, ys = [], []
    for k in frames:
        X, Y, *_ = tether_positions(ds, int(k), factor)
        xs.append(X)
        ys.append(Y)
    xmax = max(float(np.max(x)) for x in xs) / 1e3
    ymax = max(float(np.max(np.abs(y))) for y in ys) / 1e3
    half = max(ymax * 1.15, 0.35 * xmax)
    w, h = FRAME_SIZE
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0.09, 0.09, 0.56, 0.84))
    side = fig.add_axes((0.68, 0.09, 0.30, 0.84))
    side.axis("off")
    ax.set_xlim(-half, half)
    ax.set_ylim(-0.06 * xmax, 1.12 * xmax)
    ax.set_aspect("equal", adjustable="box")  # true geometry (v exaggerated), limits kept
    ax.axhline(0.0, color="0.6", lw=0.8, ls="--")
    ax.axvline(0.0, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("local horizontal Y, flight direction [km]")
    ax.set_ylabel("local vertical X, radially outwards [km]")
    fig.suptitle(f"{name}: the tether in the orbital frame", fontsize=12)
    ax.grid(alpha=0.2)
    (origin,) = ax.plot([0.0], [0.0], "s", color="0.2", ms=7, label="reel-out point O")
    (trail,) = ax.plot([], [], color="C1", lw=0.8, alpha=0.6, label="subsatellite path")
    (line,) = ax.plot([], [], color="C0", lw=1.4, label=f"tether (v × {factor:g})")
    (sat,) = ax.plot([], [], "o", color="C3", ms=8, label="subsatellite")
    side.legend(handles=[line, sat, trail, origin], loc="upper left", fontsize=9, frameon=False)
    clock = side.text(
        0.0, 0.70, "", transform=side.transAxes, va="top", fontsize=14, family="monospace"
    )
    state = side.text(
        0.0, 0.60, "", transform=side.transAxes, va="top", fontsize=10, family="monospace"
    )
    side.text(
        0.0,
        0.0,
        f"transverse deflection v\nexaggerated × {factor:g};\nu drawn to scale.\n\n"
        "X: local vertical (outwards)\nY: local horizontal\n    (flight direction)\n"
        "Θ: from X towards Y",
        transform=side.transAxes,
        va="bottom",
        fontsize=9,
        color="0.25",
    )
    # the subsatellite's path from the time series (every output): (l + u_L) e_x
    time = np.asarray(ds["time"].values, dtype=float)
    reach = np.asarray(ds["length"].values, dtype=float) + np.asarray(
        ds["u_subsatellite"].values, dtype=float
    )
    lib = np.asarray(ds["libration"].values, dtype=float)
    path_x, path_y = reach * np.cos(lib) / 1e3, reach * np.sin(lib) / 1e3

    def draw(i: int) -> None:
        X, Y, k = xs[i], ys[i], frames[i]
        _, _, t, length, theta = tether_positions(ds, int(k), factor)
        line.set_data(Y / 1e3, X / 1e3)
        sat.set_data([Y[0] / 1e3], [X[0] / 1e3])
        upto = time <= t + 1e-9
        trail.set_data(path_y[upto], path_x[upto])
        clock.set_text(f"t = {t / HOUR:6.2f} h")
        state.set_text(f"l = {length / 1e3:7.2f} km\nΘ = {math.degrees(theta):+7.2f} deg")

    return _encode(fig, path, len(frames), draw, fps, progress)


def _encode(
    fig: Figure,
    path: Path,
    n_frames: int,
    draw: Callable[[int], None],
    fps: float,
    progress: bool | None,
) -> Path:
    """Draw frame i with ``draw(i)`` for i < ``n_frames`` and write the frames of ``fig``
    (FRAME_SIZE pixels) to ``path``: GIF by Pillow, MP4 by ffmpeg; closes ``fig``."""
    from tqdm import tqdm

    w, h = FRAME_SIZE
    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=n_frames, unit="frame", file=sys.stderr, disable=not show)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    images = []
    try:
        if path.suffix.lower() == ".mp4":
            import imageio_ffmpeg

            writer = imageio_ffmpeg.write_frames(
                str(path), FRAME_SIZE, fps=fps, macro_block_size=16, ffmpeg_log_level="error"
            )
            writer.send(None)
        for i in range(n_frames):
            draw(i)
            fig.canvas.draw()
            rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
            frame = np.ascontiguousarray(rgba[..., :3])
            if frame.shape[:2] != (h, w):
                raise RuntimeError(f"unexpected frame size {frame.shape}")  # pragma: no cover
            if writer is not None:
                writer.send(frame)
            else:
                from PIL import Image

                images.append(
                    Image.fromarray(frame).quantize(
                        colors=96, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
                    )
                )
            bar.update(1)
    finally:
        bar.close()
        plt.close(fig)
        if writer is not None:
            writer.close()
    if images:
        images[0].save(
            path,
            save_all=True,
            append_images=images[1:],
            duration=round(1000.0 / fps),
            loop=0,
            optimize=False,
        )
    return path


def _animate_3d(
    ds: xr.Dataset,
    path: Path,
    name: str,
    frames: np.ndarray,
    factor: float,
    fps: float,
    progress: bool | None,
) -> Path:
    """The 3-D animation: Y-X (orbit plane) and Z-X (seen along the flight direction)."""
    pos = [tether_positions_3d(ds, int(k), factor) for k in frames]
    xmax = max(float(np.max(p[0])) for p in pos) / 1e3
    ymax = max(float(np.max(np.abs(p[1]))) for p in pos) / 1e3
    zmax = max(float(np.max(np.abs(p[2]))) for p in pos) / 1e3
    half = max(ymax * 1.15, zmax * 1.15, 0.25 * xmax)  # one scale for both projections
    w, h = FRAME_SIZE
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0.08, 0.09, 0.34, 0.80))
    az = fig.add_axes((0.45, 0.09, 0.34, 0.80), sharey=ax)
    side = fig.add_axes((0.81, 0.09, 0.18, 0.80))
    side.axis("off")
    fig.suptitle(
        f"{name}: the tether in the orbital frame (v, w × {factor:g}; u, Θ, φ to scale)",
        fontsize=11,
    )
    lines, sats, trails = [], [], []
    for a, horizontal in ((ax, "local horizontal Y, flight direction"), (az, "orbit normal Z")):
        a.set_xlim(-half, half)
        a.set_ylim(-0.06 * xmax, 1.12 * xmax)
        a.set_aspect("equal", adjustable="box")
        a.axhline(0.0, color="0.6", lw=0.8, ls="--")
        a.axvline(0.0, color="0.6", lw=0.8, ls="--")
        a.set_xlabel(f"{horizontal} [km]")
        a.grid(alpha=0.2)
        (origin,) = a.plot([0.0], [0.0], "s", color="0.2", ms=6, label="reel-out point O")
        (trail,) = a.plot([], [], color="C1", lw=0.8, alpha=0.6, label="subsatellite path")
        (line,) = a.plot([], [], color="C0", lw=1.4, label=f"tether (v, w × {factor:g})")
        (sat,) = a.plot([], [], "o", color="C3", ms=7, label="subsatellite")
        lines.append(line)
        sats.append(sat)
        trails.append(trail)
    ax.set_ylabel("local vertical X, radially outwards [km]")
    ax.set_title("in the orbit plane (Y-X)", fontsize=9)
    az.set_title("out of the plane (Z-X)", fontsize=9)
    az.tick_params(labelleft=False)
    side.legend(
        handles=[lines[0], sats[0], trails[0], origin],
        loc="upper left",
        fontsize=7,
        frameon=False,
    )
    clock = side.text(
        0.0, 0.66, "", transform=side.transAxes, va="top", fontsize=11, family="monospace"
    )
    state = side.text(
        0.0, 0.58, "", transform=side.transAxes, va="top", fontsize=8, family="monospace"
    )
    side.text(
        0.0,
        0.0,
        f"v and w\nexaggerated × {factor:g};\nu drawn to scale.\n\n"
        "X: local vertical\nY: flight direction\nZ: orbit normal\n"
        "Θ: from X towards Y\nφ: out of the\n    orbit plane",
        transform=side.transAxes,
        va="bottom",
        fontsize=8,
        color="0.25",
    )
    # the subsatellite's path from the series (every output): |OS| e_x of (Theta, phi)
    time = np.asarray(ds["time"].values, dtype=float)
    reach = np.asarray(ds["length"].values, dtype=float) + np.asarray(
        ds["u_subsatellite"].values, dtype=float
    )
    lib = np.asarray(ds["libration"].values, dtype=float)
    phi = np.asarray(ds["libration_out_of_plane"].values, dtype=float)
    path_x = reach * np.cos(phi) * np.cos(lib) / 1e3
    path_y = reach * np.cos(phi) * np.sin(lib) / 1e3
    path_z = reach * np.sin(phi) / 1e3

    def draw(i: int) -> None:
        X, Y, Z, t, length, theta, ph = pos[i]
        upto = time <= t + 1e-9
        for horizontal, trail_h, line, sat, trail in zip(
            (Y, Z), (path_y, path_z), lines, sats, trails, strict=True
        ):
            line.set_data(horizontal / 1e3, X / 1e3)
            sat.set_data([horizontal[0] / 1e3], [X[0] / 1e3])
            trail.set_data(trail_h[upto], path_x[upto])
        clock.set_text(f"t = {t / HOUR:6.2f} h")
        state.set_text(
            f"l = {length / 1e3:7.2f} km\nΘ = {math.degrees(theta):+6.2f} deg\n"
            f"φ = {math.degrees(ph):+6.2f} deg"
        )

    return _encode(fig, path, len(frames), draw, fps, progress)
