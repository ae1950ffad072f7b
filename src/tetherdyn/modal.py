"""Transverse frequencies at stationkeeping: simulation beside the linear analysis (Table 2).

SI at the boundary (lengths in m, times in s); frequencies are normalised by the
orbital rate Omega, as in Table 2 of the paper (Sec. IV, "Formulation Verification").

* :func:`simulated_transverse_frequencies`: run the explicit scheme with the reel
  locked from the discrete equilibrium plus ``v = sum_n A sin(n pi x / l)`` and read
  the frequencies off the spectrum of v at a few probe nodes.
* :func:`transverse_mode_table`: that beside the fixed-fixed uniform string (the
  paper's "analysis"), the eigenvalues of the linearised discrete model on the same
  mesh, and their mesh-converged (continuum) limit.
* :func:`format_table2_markdown`: the table as Markdown, with the paper's columns.
* :func:`out_of_plane_mode_table`, :func:`format_out_of_plane_markdown`: the same out of
  the orbital plane (docs/model_3d.md, Sec. 3D.7): the out-of-plane libration and string
  modes from the linearised eigenproblem on the mesh and in the continuum, beside the
  rigid rod (Eq. 3D.50) and the continuum string (Eq. 3D.45), and the simulated column:
  :func:`out_of_plane_spectrum` runs the 3-D kernels with the reel locked from the
  discrete equilibrium plus an out-of-plane angle phi and ``w = sum_n B sin(n pi x / l)``,
  and reads the string modes off the spectrum of w at the probe nodes and the libration
  off the spectrum of phi (the series ``libration_out_of_plane`` of a results file).
* :func:`displacement_spectrum` is the spectrum routine of both; :func:`snapshot_spectrum`
  and :func:`libration_spectrum` apply it to a results file (snapshots of v or w, the
  series of Theta or phi).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError, SimulationError
from .numerics.explicit import advance_locked
from .numerics.mesh import initial_state, last_deployed_node
from .parameters import SystemParameters
from .physics.libration import rigid_rod_libration
from .physics.modes import (
    continuum_modes,
    continuum_string_frequencies,
    linearized_modes,
    uniform_string_frequencies,
)
from .physics.tether import displacements, displacements_nd
from .physics.vector import NDIM, ZERO3
from .simulate import kernel_parameters

__all__ = [
    "PAPER_TABLE2_ANALYSIS",
    "PAPER_TABLE2_NUMERICAL",
    "ModeTable",
    "OutOfPlaneModeTable",
    "OutOfPlaneSpectrum",
    "TransverseSpectrum",
    "displacement_spectrum",
    "format_out_of_plane_markdown",
    "format_table2_markdown",
    "kernel_parameters",
    "libration_spectrum",
    "out_of_plane_mode_table",
    "out_of_plane_spectrum",
    "probe_nodes",
    "simulated_transverse_frequencies",
    "snapshot_spectrum",
    "transverse_mode_table",
    "transverse_spectrum",
]

#: Table 2 of the paper (10 km, stationkeeping), frequencies / Omega.
PAPER_TABLE2_NUMERICAL = (18.231, 41.621, 54.203, 72.097, 89.907)
PAPER_TABLE2_ANALYSIS = (18.047, 36.092, 54.137, 72.183, 90.229)

#: Courant number c dt / dx of the Table 2 runs: the paper's (config.PAPER_COURANT, 0.99737)
#: rounded to 0.9974, as these runs have always used (dt = 0.036501 s at dx = 250 m).
TABLE2_COURANT = 0.9974


def probe_nodes(m: int, length: float, dx: float, count: int, n_probes: int = 4) -> np.ndarray:
    """Mesh nodes where no mode n <= count has a node (dimensionless ``length``, ``dx``).

    Node j sits at ``x = l - j dx`` from the reel-out point.  Each interior node is scored
    by ``min_{n <= count} |sin(n pi x / l)|`` (the smallest modal amplitude of the
    fixed-fixed string there); the best ones are taken greedily at least ``l / 10``
    apart.  The midpoint is a node of every even mode, so it is never chosen for
    ``count >= 2``.
    """
    j = np.arange(1, m)
    x = length - j * dx
    n = np.arange(1, count + 1)[:, None]
    score = np.min(np.abs(np.sin(n * math.pi * x[None, :] / length)), axis=0)
    chosen: list[int] = []
    for k in np.argsort(-score, kind="stable"):
        if all(abs(x[k] - x[c]) >= 0.1 * length for c in chosen):
            chosen.append(int(k))
        if len(chosen) == n_probes:
            break
    return np.sort(j[chosen])


def _peak(freq: np.ndarray, logp: np.ndarray, lo: float, hi: float) -> float:
    """Peak of ``logp`` in ``[lo, hi]``, refined by a parabola through three bins."""
    idx = np.nonzero((freq >= lo) & (freq <= hi))[0]
    k = int(idx[np.argmax(logp[idx])])
    if k == 0 or k == freq.size - 1:
        return float(freq[k])
    a, b, c = logp[k - 1], logp[k], logp[k + 1]
    den = a - 2.0 * b + c
    delta = 0.5 * (a - c) / den if den != 0.0 else 0.0
    return float(freq[k] + delta * (freq[1] - freq[0]))


@dataclass(frozen=True)
class TransverseSpectrum:
    """Result of :func:`transverse_spectrum` (frequencies normalised by Omega).

    ``frequencies``: the estimate from the summed (per-probe normalised) power spectra;
    ``per_probe``: (probes x count) estimates from each probe alone; ``probe_x_m``:
    probe distances from the reel-out point (m); ``bin_width``: the FFT bin
    ``2 pi / duration`` (before zero padding) in units of Omega; ``times_s``,
    ``v_m``: the recorded series (s, m; samples x probes); ``dt_s``, ``courant``: the
    time step.
    """

    frequencies: np.ndarray
    per_probe: np.ndarray
    probe_x_m: np.ndarray
    bin_width: float
    times_s: np.ndarray
    v_m: np.ndarray
    dt_s: float
    courant: float


def transverse_spectrum(
    params: SystemParameters,
    length_m: float,
    count: int = 5,
    dx_m: float = 250.0,
    dt_s: float | None = None,
    duration_s: float = 12 * 3600.0,
    amplitude_m: float = 0.1,
    sample_s: float = 2.0,
    probes_x_m: Sequence[float] | None = None,
    zero_pad: int = 8,
) -> TransverseSpectrum:
    """Simulate stationkeeping and estimate the first ``count`` transverse frequencies.

    Start: the discrete equilibrium on the mesh ``dx_m`` (Eqs. 4-5 discretised) with
    ``v = sum_{n=1..count} amplitude_m sin(n pi x / l)`` and zero velocity (Eqs. 20-21
    with l' = 0).  The reel is locked (``numerics.explicit.advance_locked``); ``dt_s`` defaults to the paper's Courant number
    0.9974 (dt = 0.0365 s for dx = 250 m; docs/model.md, correction E9).  v (the displacement along e_y,
    :func:`tether.displacements`) is recorded every ``sample_s`` at the probe nodes
    (:func:`probe_nodes`, or the nodes nearest ``probes_x_m``, distances from the reel-out
    point in m).  Spectrum: mean removed, Hann window, zero padding by ``zero_pad``,
    and the peak of the log power in ``[n - 1/2, n + 1/2]`` times the uniform-string
    fundamental, refined by a parabola through three bins.

    A small amplitude (0.1 m) keeps the nonlinear strain of Eq. (1) from shifting the
    frequencies (docs/model.md, pitfall P7).
    """
    if not (0.0 < length_m < params.tether_length):
        raise ConfigError("length_m", f"{length_m:g} m is outside (0, {params.tether_length:g})")
    sys = params.dimensionless()
    s = params.scaling
    length = length_m / s.length
    dx = dx_m / s.length
    dt = TABLE2_COURANT * dx if dt_s is None else dt_s / s.time  # wave speed 1
    if not (0.0 < dt < dx):
        raise ConfigError("dt_s", f"the Courant number must be in (0, 1), got {dt / dx:g}")
    m = last_deployed_node(length, dx)
    if probes_x_m is None:
        probes = probe_nodes(m, length, dx, count)
    else:
        xs = np.asarray(probes_x_m, dtype=float) / s.length
        probes = np.clip(np.rint((length - xs) / dx).astype(int), 1, m)
    state = initial_state(sys, dx, length, v_modes=(amplitude_m / s.length,) * count)
    prm = kernel_parameters(sys, dx)
    n_nodes = state.pos.shape[0]
    force, eps, acc = np.zeros((n_nodes, NDIM)), np.zeros(n_nodes), np.zeros((n_nodes, NDIM))
    every = max(1, round(sample_s / s.time / dt))
    n_samples = int(duration_s / s.time / (every * dt)) + 1
    u = np.zeros(m + 1)
    v = np.zeros(m + 1)
    record = np.zeros((n_samples, probes.size))
    for k in range(n_samples):
        if k > 0 and not advance_locked(
            state.pos, state.vel, state.scalars, state.integers, prm, dt, every, force, eps, acc
        ):
            raise SimulationError(f"non-finite state at t = {state.time * s.time:.1f} s")
        displacements(state.pos, m, length, dx, u, v)
        record[k] = v[probes]
    sample = every * dt
    spacing = float(uniform_string_frequencies(length, 1, sys)[0])
    windows = [((n - 0.5) * spacing, (n + 0.5) * spacing) for n in range(1, count + 1)]
    combined, per_probe = displacement_spectrum(record, sample, sys.omega, windows, zero_pad)
    return TransverseSpectrum(
        frequencies=combined,
        per_probe=per_probe,
        probe_x_m=(length - probes * dx) * s.length,
        bin_width=2.0 * math.pi / (n_samples * sample) / sys.omega,
        times_s=np.arange(n_samples) * sample * s.time,
        v_m=record * s.length,
        dt_s=dt * s.time,
        courant=dt / dx,
    )


def displacement_spectrum(
    record: np.ndarray,
    sample: float,
    omega_unit: float,
    windows: Sequence[tuple[float, float]],
    zero_pad: int = 8,
) -> tuple[np.ndarray, np.ndarray]:
    """Mode frequencies from a record of transverse displacements at probe nodes.

    ``record``: samples x probes of v (or w: the routine does not care which), taken every
    ``sample`` (time in any unit); frequencies are returned in units of ``omega_unit``
    (rad per that time unit: the orbital rate, for frequencies / Omega).  ``windows``:
    one ``(lo, hi)`` per mode, in the same units, where its peak is searched.  Mean removed, Hann window, zero padding by ``zero_pad``, each probe's
    power spectrum normalised to unit sum, and the peak of the log power refined by a
    parabola through three bins.  Returns the estimate from the summed spectra and the
    (probes x modes) estimates of each probe alone.
    """
    n_samples, n_probes = record.shape
    signal = record - record.mean(axis=0)
    window = np.hanning(n_samples)
    nfft = 1 << math.ceil(math.log2(zero_pad * n_samples))
    spec = np.abs(np.fft.rfft(signal * window[:, None], n=nfft, axis=0)) ** 2
    spec /= spec.sum(axis=0)  # each probe weighs the same
    omega = 2.0 * math.pi * np.fft.rfftfreq(nfft, d=sample) / omega_unit
    tiny = np.finfo(float).tiny

    def estimate(power: np.ndarray) -> np.ndarray:
        logp = np.log(power + tiny)
        return np.array([_peak(omega, logp, lo, hi) for lo, hi in windows])

    combined = estimate(spec.sum(axis=1))
    per_probe = np.array([estimate(spec[:, p]) for p in range(n_probes)])
    return combined, per_probe


def snapshot_spectrum(
    ds: Any,
    field: str = "v",
    count: int = 5,
    n_probes: int = 4,
    zero_pad: int = 8,
) -> TransverseSpectrum:
    """Transverse frequencies / Omega from the snapshots of a results file (xarray Dataset).

    The spectrum of ``field`` (``"v"``, or ``"w"``, the out-of-plane displacement, which
    a 3-D run records: the same routine) at ``n_probes`` nodes where no mode
    n <= count has a node of the fixed-fixed string (:func:`probe_nodes`), by
    :func:`displacement_spectrum` with the windows of :func:`transverse_spectrum`
    (``+-1/2`` the uniform-string spacing around ``n`` times it; out of the plane the
    string modes sit higher by about ``Omega^2 / (2 omega_n)``, well inside).  The run
    must be at a fixed length (a locked reel) and record snapshots often enough for the
    highest mode (``output.snapshot_interval`` below half its period; 2 s is what the
    Table 2 runs use).  ``v_m`` of the result holds the record of ``field`` (m).
    Refused with :class:`ConfigError` otherwise, and for a file without ``field`` (``"w"``
    of a planar run).
    """
    import tomllib

    from .config import build_scenario

    if field not in ds.data_vars:
        need = (
            " (w is recorded only by 3-D runs: an out-of-plane initial key or "
            'numerics.dimensions = "3")'
            if field == "w"
            else ""
        )
        raise ConfigError(field, f"the results file holds no {field} snapshots{need}")
    if ds[field].dims != ("snapshot_time", "node"):
        raise ConfigError(field, f"{field} is not a snapshot field (snapshot_time, node)")
    scenario = build_scenario(tomllib.loads(ds.attrs["scenario_toml"]))
    params = scenario.system
    length_series = np.asarray(ds["length"].values, dtype=float)
    length_m = float(length_series[0])
    if np.ptp(length_series) > 1e-9 * length_m:
        raise ConfigError("length", "the spectrum needs a run at a fixed length (a locked reel)")
    times = np.asarray(ds["snapshot_time"].values, dtype=float)
    steps = np.diff(times)
    # the last snapshot is the run's end, generally closer to the one before: use the even run
    keep = times.size
    if steps.size:
        uneven = np.nonzero(np.abs(steps - steps[0]) > 1e-6 * steps[0])[0]
        keep = times.size if uneven.size == 0 else int(uneven[0]) + 1
    if keep < 16:
        raise ConfigError("snapshot_time", "the spectrum needs at least 16 evenly spaced snapshots")
    times = times[:keep]
    sys = params.dimensionless()
    sc = params.scaling
    length, dx = length_m / sc.length, scenario.numerics.dx / sc.length
    m = last_deployed_node(length, dx)
    probes = probe_nodes(m, length, dx, count, n_probes)
    record = np.asarray(ds[field].values, dtype=float)[:keep, probes]
    sample = float(steps[0]) / sc.time
    spacing = float(uniform_string_frequencies(length, 1, sys)[0])
    if math.pi / sample / sys.omega < (count + 0.5) * spacing:
        raise ConfigError(
            "output.snapshot_interval",
            f"{steps[0]:g} s is too coarse for {count} modes (Nyquist below the highest window)",
        )
    windows = [((n - 0.5) * spacing, (n + 0.5) * spacing) for n in range(1, count + 1)]
    combined, per_probe = displacement_spectrum(record, sample, sys.omega, windows, zero_pad)
    return TransverseSpectrum(
        frequencies=combined,
        per_probe=per_probe,
        probe_x_m=(length - probes * dx) * sc.length,
        bin_width=2.0 * math.pi / (times.size * sample) / sys.omega,
        times_s=times,
        v_m=record,
        dt_s=float(ds.attrs.get("dt_s", math.nan)),
        courant=float(ds.attrs.get("courant", math.nan)),
    )


def libration_spectrum(ds: Any, field: str = "libration_out_of_plane") -> float:
    """Libration frequency / Omega from a series of a results file (xarray Dataset).

    ``field``: ``"libration_out_of_plane"`` (phi of a 3-D run, about 2 Omega, Eq. 3D.50) or
    ``"libration"`` (Theta, about sqrt(3) Omega).  The run must be at a fixed length; the
    record (``output.interval`` apart, the last, uneven record dropped) goes through
    :func:`displacement_spectrum` with the window ``[omega_rod - 1/2, omega_rod + 1/2]``
    around the rigid rod's frequency (Eq. 3D.50).  It needs a few libration periods (one
    is 2662 s out of the plane); refused with :class:`ConfigError` for a file without the
    series, a planar file for phi (all zeros), a moving reel, fewer than two periods or an
    output interval too coarse for the window.
    """
    import tomllib

    from .config import build_scenario

    if field not in ("libration_out_of_plane", "libration"):
        raise ConfigError("field", f"must be libration_out_of_plane or libration, got {field!r}")
    if field not in ds.data_vars:
        raise ConfigError(field, f"the results file holds no {field} series (a planar run)")
    series = np.asarray(ds[field].values, dtype=float)
    if not np.any(series != 0.0):
        raise ConfigError(field, f"{field} is zero throughout: no libration to analyse")
    length_series = np.asarray(ds["length"].values, dtype=float)
    length_m = float(length_series[0])
    if np.ptp(length_series) > 1e-9 * length_m:
        raise ConfigError("length", "the spectrum needs a run at a fixed length (a locked reel)")
    times = np.asarray(ds["time"].values, dtype=float)
    steps = np.diff(times)
    keep = times.size
    if steps.size:
        uneven = np.nonzero(np.abs(steps - steps[0]) > 1e-6 * steps[0])[0]
        keep = times.size if uneven.size == 0 else int(uneven[0]) + 1
    scenario = build_scenario(tomllib.loads(ds.attrs["scenario_toml"]))
    params = scenario.system
    sys = params.dimensionless()
    sc = params.scaling
    rod = rigid_rod_libration(length_m / sc.length, sys)
    target = rod[1] if field == "libration_out_of_plane" else rod[0]
    if keep < 16 or times[keep - 1] - times[0] < 2 * 2 * math.pi / (target * params.orbit_rate):
        raise ConfigError("run.duration", "the spectrum needs at least two libration periods")
    sample = float(steps[0]) / sc.time
    if math.pi / sample / sys.omega < target + 0.5:
        raise ConfigError(
            "output.interval", f"{steps[0]:g} s is too coarse (Nyquist below the libration window)"
        )
    combined, _ = displacement_spectrum(
        series[:keep, None], sample, sys.omega, [(target - 0.5, target + 0.5)]
    )
    return float(combined[0])


def _mode_windows(modes: Any) -> list[tuple[float, float]]:
    """Search windows of the string modes (/ Omega): from the midpoint to the mode below
    (the libration below mode 1) to the midpoint to the mode above (the last one: half the
    gap below it, mirrored)."""
    f = np.concatenate(([modes.libration], np.asarray(modes.transverse, dtype=float)))
    mid = 0.5 * (f[1:] + f[:-1])
    top = f[-1] + 0.5 * (f[-1] - f[-2])
    edges = np.concatenate((mid, [top]))
    return [(float(edges[n]), float(edges[n + 1])) for n in range(f.size - 1)]


@dataclass(frozen=True)
class OutOfPlaneSpectrum:
    """Result of :func:`out_of_plane_spectrum` (frequencies normalised by Omega).

    ``frequencies``: the string modes 1..count from the summed spectra of w at the probes;
    ``per_probe``: (probes x count) estimates from each probe alone; ``libration``: the
    out-of-plane libration from the spectrum of phi; ``probe_x_m``: probe distances from
    the reel-out point (m); ``bin_width``: the FFT bin ``2 pi / duration`` in units of
    Omega; ``times_s``, ``w_m``, ``phi_rad``: the recorded series (s; m, samples x probes;
    rad); ``dt_s``, ``courant``: the time step.
    """

    frequencies: np.ndarray
    per_probe: np.ndarray
    libration: float
    probe_x_m: np.ndarray
    bin_width: float
    times_s: np.ndarray
    w_m: np.ndarray
    phi_rad: np.ndarray
    dt_s: float
    courant: float


def out_of_plane_spectrum(
    params: SystemParameters,
    length_m: float,
    count: int = 5,
    dx_m: float = 250.0,
    dt_s: float | None = None,
    duration_s: float = 12 * 3600.0,
    amplitude_m: float = 0.1,
    out_of_plane_deg: float = 0.5,
    sample_s: float = 2.0,
    zero_pad: int = 8,
) -> OutOfPlaneSpectrum:
    """Simulated out-of-plane frequencies: the spectrum of w and of phi at stationkeeping.

    The out-of-plane counterpart of :func:`transverse_spectrum`.  Start: the discrete
    equilibrium on the mesh ``dx_m`` tilted out of the orbit plane by the angle
    phi = ``out_of_plane_deg`` (the out-of-plane libration, Eq. 3D.28), with
    ``w = sum_{n=1..count} amplitude_m sin(n pi x / l)`` along e_z (Eqs. 3D.5-3D.6), v = 0
    and zero velocity.  The 3-D kernels run with the reel locked
    (``numerics.explicit.advance_locked`` on the (n, 3) state); ``dt_s`` defaults to the
    Courant number of Table 2 (0.9974).  Every ``sample_s`` w is recorded at the probe
    nodes of :func:`probe_nodes` (w = pos . e_z, :func:`tether.displacements_nd`) and phi
    of the subsatellite as ``atan2(Z_0, (X_0^2 + Y_0^2)^(1/2))`` (what a results file
    records as ``libration_out_of_plane``).  Spectra by :func:`displacement_spectrum`: each
    string mode searched between the midpoints to its neighbours among the out-of-plane
    eigenvalues of the same mesh (:func:`_mode_windows`; on a coarse mesh the dispersion
    moves the high modes out of the uniform-string windows of Table 2), the libration in
    ``[omega_rod - 1/2, omega_rod + 1/2]`` around the rigid rod (Eq. 3D.50, about 2).

    The small defaults (0.1 m, 0.5 deg) keep the nonlinear terms from shifting the
    frequencies: the libration softens by (9/52) phi_0^2 (Eq. 3D.58), 1.3e-5 at 0.5 deg.
    SI inputs (m, s, deg).
    """
    if not (0.0 < length_m < params.tether_length):
        raise ConfigError("length_m", f"{length_m:g} m is outside (0, {params.tether_length:g})")
    if not (-90.0 < out_of_plane_deg < 90.0):
        raise ConfigError("out_of_plane_deg", f"{out_of_plane_deg:g} is outside (-90, 90) deg")
    sys = params.dimensionless()
    s = params.scaling
    length = length_m / s.length
    dx = dx_m / s.length
    dt = TABLE2_COURANT * dx if dt_s is None else dt_s / s.time  # wave speed 1
    if not (0.0 < dt < dx):
        raise ConfigError("dt_s", f"the Courant number must be in (0, 1), got {dt / dx:g}")
    m = last_deployed_node(length, dx)
    probes = probe_nodes(m, length, dx, count)
    state = initial_state(
        sys,
        dx,
        length,
        out_of_plane=math.radians(out_of_plane_deg),
        w_modes=(amplitude_m / s.length,) * count,
        ndim=3,
    )
    prm = kernel_parameters(sys, dx)
    n_nodes = state.pos.shape[0]
    force, eps, acc = np.zeros((n_nodes, 3)), np.zeros(n_nodes), np.zeros((n_nodes, 3))
    every = max(1, round(sample_s / s.time / dt))
    n_samples = int(duration_s / s.time / (every * dt)) + 1
    u, v, w = np.zeros(m + 1), np.zeros(m + 1), np.zeros(m + 1)
    record = np.zeros((n_samples, probes.size))
    phi = np.zeros(n_samples)
    for k in range(n_samples):
        if k > 0 and not advance_locked(
            state.pos, state.vel, state.scalars, state.integers, prm, dt, every, force, eps, acc
        ):
            raise SimulationError(f"non-finite state at t = {state.time * s.time:.1f} s")
        displacements_nd(ZERO3, state.pos, m, length, dx, u, v, w)
        record[k] = w[probes]
        x0, y0, z0 = state.pos[0]
        phi[k] = math.atan2(z0, math.hypot(x0, y0))
    sample = every * dt
    windows = _mode_windows(linearized_modes(length, dx, sys, count, plane="out"))
    combined, per_probe = displacement_spectrum(record, sample, sys.omega, windows, zero_pad)
    rod = rigid_rod_libration(length, sys)[1]
    lib, _ = displacement_spectrum(phi[:, None], sample, sys.omega, [(rod - 0.5, rod + 0.5)])
    return OutOfPlaneSpectrum(
        frequencies=combined,
        per_probe=per_probe,
        libration=float(lib[0]),
        probe_x_m=(length - probes * dx) * s.length,
        bin_width=2.0 * math.pi / (n_samples * sample) / sys.omega,
        times_s=np.arange(n_samples) * sample * s.time,
        w_m=record * s.length,
        phi_rad=phi,
        dt_s=dt * s.time,
        courant=dt / dx,
    )


def simulated_transverse_frequencies(
    params: SystemParameters,
    length_m: float,
    count: int = 5,
    dx_m: float = 250.0,
    dt_s: float | None = None,
    duration_s: float = 12 * 3600.0,
    amplitude_m: float = 0.1,
) -> np.ndarray:
    """First ``count`` transverse frequencies / Omega from a simulated stationkeeping run.

    See :func:`transverse_spectrum` (this returns its ``frequencies``).  The default 12 h
    (about 150 periods of mode 1) puts the FFT bin at 0.12 Omega; the interpolated peak
    is far finer than that (the frequencies are resolved to ~1e-5 relative).
    """
    return transverse_spectrum(
        params, length_m, count, dx_m, dt_s, duration_s, amplitude_m
    ).frequencies


@dataclass(frozen=True)
class ModeTable:
    """Table 2 reproduced (frequencies normalised by Omega).

    ``rows``: one dict per mode with keys ``mode``, ``simulated``, ``uniform_string``,
    ``eigenvalue_mesh``, ``eigenvalue_continuum``, ``continuum_error``;
    ``libration_mesh``/``libration_continuum``: the libration eigenfrequency (about
    sqrt(3)); ``spectrum``: the simulated run; ``length_m``, ``dx_m``.
    """

    rows: list[dict[str, float]]
    libration_mesh: float
    libration_continuum: float
    length_m: float
    dx_m: float
    spectrum: TransverseSpectrum


def transverse_mode_table(
    params: SystemParameters,
    length_m: float = 10e3,
    count: int = 5,
    dx_m: float = 250.0,
    duration_s: float = 12 * 3600.0,
    levels: int = 4,
) -> ModeTable:
    """Simulated, uniform-string, mesh-eigenvalue and continuum frequencies side by side.

    ``eigenvalue_mesh``: :func:`physics.modes.linearized_modes` on the simulation mesh;
    ``eigenvalue_continuum``: :func:`physics.modes.continuum_modes` on ``levels``
    meshes ``dx_m / 2^k`` with Richardson extrapolation; ``uniform_string``: the
    paper's analysis (docs/model.md, correction E10).
    """
    sys = params.dimensionless()
    s = params.scaling
    length = length_m / s.length
    dx = dx_m / s.length
    spectrum = transverse_spectrum(params, length_m, count, dx_m, duration_s=duration_s)
    string = uniform_string_frequencies(length, count, sys)
    mesh = linearized_modes(length, dx, sys, count)
    cont = continuum_modes(length, sys, count, dx, levels=levels)
    rows = [
        {
            "mode": n + 1,
            "simulated": float(spectrum.frequencies[n]),
            "uniform_string": float(string[n]),
            "eigenvalue_mesh": float(mesh.transverse[n]),
            "eigenvalue_continuum": float(cont.transverse[n]),
            "continuum_error": float(cont.error[n]),
        }
        for n in range(count)
    ]
    return ModeTable(rows, mesh.libration, cont.libration, length_m, dx_m, spectrum)


def format_table2_markdown(table: ModeTable) -> str:
    """Markdown table: the paper's Table 2 columns beside ours (all / Omega).

    Relative differences in %: ``sim/mesh`` (simulation against the eigenvalue on the
    same mesh), ``disp.`` (mesh dispersion, eigenvalue_mesh / continuum - 1) and
    ``free end`` (continuum / uniform string - 1).
    """
    head = (
        "| Mode | Paper numerical | Paper analysis | Paper error % | Simulated | Uniform string "
        "| Eigen (mesh) | Eigen (continuum) | sim/mesh % | disp. % | free end % |\n"
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    )
    lines = []
    for r in table.rows:
        n = int(r["mode"])
        if n <= len(PAPER_TABLE2_NUMERICAL):
            pn, pa = PAPER_TABLE2_NUMERICAL[n - 1], PAPER_TABLE2_ANALYSIS[n - 1]
            paper = f"{pn:.3f} | {pa:.3f} | {100.0 * abs(pn / pa - 1.0):.3f}"
        else:
            paper = " | | "
        lines.append(
            f"| {n} | {paper} | {r['simulated']:.3f} | {r['uniform_string']:.3f} "
            f"| {r['eigenvalue_mesh']:.3f} | {r['eigenvalue_continuum']:.3f} "
            f"| {100.0 * (r['simulated'] / r['eigenvalue_mesh'] - 1.0):+.3f} "
            f"| {100.0 * (r['eigenvalue_mesh'] / r['eigenvalue_continuum'] - 1.0):+.3f} "
            f"| {100.0 * (r['eigenvalue_continuum'] / r['uniform_string'] - 1.0):+.3f} |"
        )
    lib = (
        f"\nLibration (lowest transverse mode): {table.libration_mesh:.5f} (mesh), "
        f"{table.libration_continuum:.5f} (continuum); sqrt(3) = {math.sqrt(3.0):.5f}.\n"
    )
    return head + "\n".join(lines) + "\n" + lib


@dataclass(frozen=True)
class OutOfPlaneModeTable:
    """Out-of-plane frequencies at stationkeeping (normalised by Omega).

    ``rows``: one dict per mode, mode 0 the out-of-plane libration and 1..count the
    string modes, with keys ``mode``, ``simulated`` (the spectrum of phi for the libration,
    of w for the string modes, :func:`out_of_plane_spectrum`), ``uniform_string`` (Eq. 3D.47 with both ends fixed; None for the libration),
    ``eigenvalue_mesh``, ``eigenvalue_continuum``, ``continuum_error``, ``analytic``
    (the rigid rod, Eq. 3D.50, for the libration; the continuum string by shooting,
    Eq. 3D.45, for the string modes) and ``observed_order`` (from the three coarsest
    meshes; None for the libration, which hardly depends on the mesh);
    ``omega_rad_s``: the orbital rate Omega (rad/s); ``length_m``, ``dx_m``,
    ``levels_dx_m``: the meshes of the continuum limit (m); ``spectrum``: the simulated run.
    """

    rows: list[dict[str, float | None]]
    omega_rad_s: float
    length_m: float
    dx_m: float
    levels_dx_m: np.ndarray
    spectrum: OutOfPlaneSpectrum


def out_of_plane_mode_table(
    params: SystemParameters,
    length_m: float = 10e3,
    count: int = 5,
    dx_m: float = 250.0,
    levels: int = 4,
    duration_s: float = 12 * 3600.0,
) -> OutOfPlaneModeTable:
    """The out-of-plane libration and string modes: simulated, mesh, continuum and analytic.

    ``eigenvalue_mesh``: :func:`physics.modes.out_of_plane_modes` on the mesh ``dx_m``
    (the linearised out-of-plane equations, stiffness ``K_YY + Omega^2 M``, Eq. 3D.43);
    ``eigenvalue_continuum``: :func:`physics.modes.continuum_modes` out of the plane on
    ``levels`` meshes ``dx_m / 2^k`` with Richardson extrapolation (order 2);
    ``analytic``: Eq. (3D.50) for the libration, :func:`physics.modes.continuum_string_frequencies`
    for the string modes; ``simulated``: :func:`out_of_plane_spectrum` on the same mesh,
    ``duration_s`` of stationkeeping (12 h: about 16 libration periods).  SI inputs (m, s).
    """
    if not (0.0 < length_m < params.tether_length):
        raise ConfigError("length_m", f"{length_m:g} m is outside (0, {params.tether_length:g})")
    sys = params.dimensionless()
    s = params.scaling
    length = length_m / s.length
    dx = dx_m / s.length
    mesh = linearized_modes(length, dx, sys, count, plane="out")
    cont = continuum_modes(length, sys, count, dx, levels=levels, plane="out")
    string = uniform_string_frequencies(length, count, sys, plane="out")
    shooting = continuum_string_frequencies(length, sys, count, plane="out")
    spectrum = out_of_plane_spectrum(params, length_m, count, dx_m, duration_s=duration_s)
    f = cont.level_transverse
    with np.errstate(divide="ignore", invalid="ignore"):
        order = np.log2((f[0] - f[1]) / (f[1] - f[2]))
    rows: list[dict[str, float | None]] = [
        {
            "mode": 0,
            "simulated": spectrum.libration,
            "uniform_string": None,
            "eigenvalue_mesh": mesh.libration,
            "eigenvalue_continuum": cont.libration,
            "continuum_error": cont.libration_error,
            "analytic": rigid_rod_libration(length, sys)[1],
            "observed_order": None,
        }
    ]
    rows += [
        {
            "mode": n + 1,
            "simulated": float(spectrum.frequencies[n]),
            "uniform_string": float(string[n]),
            "eigenvalue_mesh": float(mesh.transverse[n]),
            "eigenvalue_continuum": float(cont.transverse[n]),
            "continuum_error": float(cont.error[n]),
            "analytic": float(shooting[n]),
            "observed_order": float(order[n]),
        }
        for n in range(count)
    ]
    return OutOfPlaneModeTable(
        rows, params.orbit_rate, length_m, dx_m, cont.levels_dx * s.length, spectrum
    )


def format_out_of_plane_markdown(table: OutOfPlaneModeTable) -> str:
    """Markdown table of :func:`out_of_plane_mode_table`, with units.

    Frequencies in multiples of Omega, the mesh eigenvalue also in rad/s and as a period
    (s); ``analytic``: the rigid rod (Eq. 3D.50) for the libration, the continuum
    string (Eq. 3D.45) for the string modes; the simulated column (phi for the libration,
    w for the string modes) with ``sim/mesh`` its relative difference from the mesh
    eigenvalue in %.
    """
    om = table.omega_rad_s
    levels = ", ".join(f"{d:g}" for d in table.levels_dx_m)
    head = (
        f"Out of the plane, {table.length_m / 1e3:g} km, mesh dx = {table.dx_m:g} m "
        f"(continuum: dx = {levels} m, Richardson order 2); Omega = {om:g} rad/s.\n\n"
        "| Mode | Eigen (mesh) / Omega | rad/s | period (s) | Eigen (continuum) / Omega "
        "| Analytic / Omega | Uniform string / Omega | disp. % | order | Simulated / Omega "
        "| sim/mesh % |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    )

    def num(value: float | None, fmt: str) -> str:
        return "" if value is None else format(value, fmt)

    lines = []
    for r in table.rows:
        mesh, cont = float(r["eigenvalue_mesh"] or 0.0), float(r["eigenvalue_continuum"] or 0.0)
        name = "libration" if r["mode"] == 0 else str(r["mode"])
        lines.append(
            f"| {name} | {mesh:.5f} | {mesh * om:.5g} | {2.0 * math.pi / (mesh * om):.5g} "
            f"| {cont:.6f} | {num(r['analytic'], '.6f')} | {num(r['uniform_string'], '.4f')} "
            f"| {100.0 * (mesh / cont - 1.0):+.4f} | {num(r['observed_order'], '.3f')} "
            f"| {num(r['simulated'], '.5f')} "
            f"| {100.0 * (float(r['simulated'] or math.nan) / mesh - 1.0):+.4f} |"
        )
    note = (
        "\nAnalytic: the rigid rod sqrt(4 + 3 kappa) (Eq. 3D.50) for the libration, the "
        "continuum string (Eq. 3D.45, shooting) for the string modes. Uniform string: both "
        "ends fixed, midpoint tension, sqrt((n pi c_t / l)^2 + Omega^2) (Eq. 3D.47). disp.: "
        "mesh / continuum - 1. order: observed order of the mesh convergence (dx, dx/2, dx/4). "
        f"Simulated: {table.spectrum.times_s[-1] / 3600.0:.3g} h of stationkeeping on the mesh "
        f"(dt = {table.spectrum.dt_s:.4g} s), the spectrum of phi (libration) and of w at "
        f"{table.spectrum.probe_x_m.size} probes (string modes); sim/mesh: simulated / mesh - 1.\n"
    )
    return head + "\n".join(lines) + "\n" + note
