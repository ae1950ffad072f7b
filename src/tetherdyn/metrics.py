"""Headline numbers of a run (the CLI summary, the paper comparison, sweeps).

Computed from the recorded time series only (SI), so they work the same on a
:class:`~tetherdyn.simulate.Result` and on a results file read back.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

#: Tolerances (fractions of the target length) for "settled" times.
SETTLE_TOLERANCES = (0.01, 0.005, 0.002, 0.001)
#: The series of the energy balance of docs/model.md sections 4.14-4.17.
BALANCE_SERIES = (
    "modified_hamiltonian",
    "equilibrium_hamiltonian",
    "reel_work",
    "energy_inflow",
    "force_work",
    "frame_work",
)
#: Round-off floor of the energy scale, as a fraction of max |H_hat_e|: a run that starts
#: at rest in its equilibrium has no motion to measure the residual against.
BALANCE_SCALE_FLOOR = 1e-10
#: Above this error the CLI warns that the step may be too large for the motion: the
#: accepted runs close far below it (paper deployment and retrieval 4.0e-6 and 1.1e-5,
#: explicit and IMEX; stationkeeping at 10 km 1.3e-4 at IMEX's 1.67 s;
#: docs/validation_equilibrium_energy.md).
BALANCE_WARNING = 1e-3


def energy_balance(series: Mapping[str, np.ndarray]) -> tuple[np.ndarray, float] | None:
    """The energy balance's residual (J, per output) and the energy scale of the motion (J).

    The residual is H_hat(t) - H_hat(0) + reel_work - energy_inflow - force_work -
    frame_work (docs/model.md sections 4.14-4.17: the modified Hamiltonian, Eq. (9),
    changes by the works of the reel, the non-conservative forces and the frame's time
    dependence, and by the energy the reel lets in with the tether).  The scale is the
    largest of max |H_hat - H_hat_e| (the motion's energy about the equilibrium, Eq. 9)
    and the largest |work|, floored at :data:`BALANCE_SCALE_FLOOR` max |H_hat_e|.  None
    for results without the balance's series (files of an older version).
    """
    if not all(k in series for k in BALANCE_SERIES):
        return None
    s = {k: np.asarray(series[k], dtype=float) for k in BALANCE_SERIES}
    h = s["modified_hamiltonian"]
    residual = (h - h[0]) + s["reel_work"] - s["energy_inflow"] - s["force_work"] - s["frame_work"]
    scale = max(
        float(np.nanmax(np.abs(h - s["equilibrium_hamiltonian"]))),
        *(float(np.nanmax(np.abs(s[k]))) for k in ("reel_work", "force_work", "frame_work")),
        BALANCE_SCALE_FLOOR * float(np.nanmax(np.abs(s["equilibrium_hamiltonian"]))),
    )
    return residual, scale


def energy_balance_error(series: Mapping[str, np.ndarray]) -> float:
    """max |residual| / scale of :func:`energy_balance` (NaN without its series): how well
    the run closes its own energy balance, the time integration's energy error (O(dt^2))
    plus the moving boundary's (O(dx)), relative to the energy of the motion."""
    balance = energy_balance(series)
    if balance is None:
        return float("nan")
    residual, scale = balance
    return float(np.nanmax(np.abs(residual)) / scale) if scale > 0.0 else 0.0


def settle_time(time: np.ndarray, length: np.ndarray, target: float, tolerance: float) -> float:
    """First time (s) from which |l - target| <= tolerance * target holds to the end; NaN if never."""
    outside = np.abs(length - target) > tolerance * target
    if not outside.any():
        return float(time[0])
    last = int(np.nonzero(outside)[0][-1])
    return float(time[last + 1]) if last + 1 < time.size else float("nan")


def last_exceedance(time: np.ndarray, values: np.ndarray, bound: float) -> float:
    """Time (s) after which |values| <= bound to the end (the first sample past the last excess)."""
    over = np.abs(values) > bound
    if not over.any():
        return float(time[0])
    last = int(np.nonzero(over)[0][-1])
    return float(time[last + 1]) if last + 1 < time.size else float("nan")


def interval_motor_power(
    time: np.ndarray, length: np.ndarray, torque_mean: np.ndarray, drum_radius: float
) -> np.ndarray:
    """Motor power (W) over each output interval: -(mean Tr) (Delta l / Delta t) / r_D.

    P = -Tr omega_D with the drum's angular rate omega_D = l'/r_D (> 0 paying out) and the
    torque Tr > 0 opposing the tether tension (Eq. 2a): the motor does work on the system
    at the rate -Tr l'/r_D = dH/dt (docs/model.md, Sec. 2.5), P > 0 while it drives the
    reel against the tension (retrieval), P < 0 while it brakes a deployment.

    ``torque_mean[i]`` is the exact mean torque over the interval ending at ``time[i]``
    (the series ``torque_mean``) and Delta l / Delta t the exact mean reel rate, so the sum
    of these times Delta t is the motor work up to the covariance of torque and rate within
    an interval, however fast the torque varies (the torque sampled at the output times
    alone aliases a torque that oscillates faster than the interval).  Returns one value
    per interval, ``len(time) - 1`` of them; power that changes sign within an interval
    nets out.
    """
    t = np.asarray(time, dtype=float)
    mean_rate = np.diff(np.asarray(length, dtype=float)) / np.diff(t)
    return -np.asarray(torque_mean, dtype=float)[1:] * mean_rate / drum_radius


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Centered moving average over ``window`` samples (valid part only)."""
    window = max(1, int(window))
    if values.size < window:
        return np.array([np.mean(values)])
    kernel = np.ones(window) / window
    return np.convolve(values, kernel, mode="valid")


def response_start(values: np.ndarray) -> int:
    """Index of the sample where the response to the initial state begins.

    A run starts from a prescribed state (an initial libration, an initial torque
    computed from the initial rate, an initial transverse shape), and a series that
    starts large first relaxes from it.  The response begins at the first sample after
    which ``|values|`` grows again (the first local minimum of ``|values|``); a series
    that grows from its first sample (a deployment's libration from 0) is response from
    the start (index 0).  Peaks of the response are taken from this index on, so an
    initial value is never reported as the run's peak (it is reported on its own).
    """
    a = np.abs(np.asarray(values, dtype=float))
    grows = np.nonzero(np.diff(a) > 0)[0]
    return int(grows[0]) if grows.size else max(a.size - 1, 0)


def _response_peak(t: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """(value, time) of the largest |values| of the response (:func:`response_start`)."""
    i0 = response_start(values)
    i = i0 + int(np.nanargmax(np.abs(values[i0:])))
    return float(values[i]), float(t[i])


def _reeling_mean(lib: np.ndarray, rate: np.ndarray) -> float:
    moving = np.abs(rate) > 0.1
    return float(np.mean(lib[moving])) if moving.any() else float("nan")


def summarize(
    time: np.ndarray,
    series: Mapping[str, np.ndarray],
    target_length: float | None = None,
    late_fraction: float = 0.25,
) -> dict[str, float]:
    """The headline metrics of a run (SI units, angles in degrees, times in s).

    Peaks (``peak_*``, ``torque_max_Nm``) are peaks of the response: taken from the
    first local minimum of the magnitude on (:func:`response_start`), so that a run
    started at 15 deg of libration, or at a large initial torque, does not report its
    initial state as its peak; the initial values are given as ``initial_*``.  The
    torque minimum is over the whole run (a negative torque at any time counts).
    ``late`` values are taken over the last ``late_fraction`` of the run; the steady
    torque is the mean torque over that window; the minimum of the torque's 60-s
    moving average is reported beside the raw minimum (the raw one carries acoustic
    noise).

    A 3-D run (the series ``libration_out_of_plane``) adds the out-of-plane libration
    phi: ``initial_libration_out_of_plane_deg`` |phi(0)|, ``peak_libration_out_of_plane_deg``
    max |phi| over the whole run (the start included: the swing is the initial one, which
    a deployment only shrinks and a retrieval amplifies) and
    ``late_libration_out_of_plane_deg`` max |phi| over the late window, the amplitude left
    at the end.
    """
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        # all-NaN windows (a run that stopped early) give NaN metrics, not warnings
        warnings.simplefilter("ignore", RuntimeWarning)
        return _summarize(time, series, target_length, late_fraction)


def _summarize(
    time: np.ndarray,
    series: Mapping[str, np.ndarray],
    target_length: float | None,
    late_fraction: float,
) -> dict[str, float]:
    t = np.asarray(time)
    s = {k: np.asarray(v) for k, v in series.items()}
    lib = np.degrees(s["libration"])
    peak_lib, t_lib = _response_peak(t, lib)
    late = t >= t[0] + (1.0 - late_fraction) * (t[-1] - t[0])
    du = np.abs(s["elastic_u_subsatellite"])
    v = np.abs(s["v_probe"])
    torque = s["torque"]
    torque_mean = s.get("torque_mean", torque)
    dt_out = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    out: dict[str, float] = {
        "final_length_m": float(s["length"][-1]),
        "initial_libration_deg": float(lib[0]),
        "peak_libration_deg": peak_lib,
        "peak_libration_time_s": t_lib,
        "initial_abs_u_subsatellite_m": float(du[0]),
        "peak_abs_u_subsatellite_m": abs(_response_peak(t, du)[0]),
        "late_abs_u_subsatellite_m": float(np.nanmax(du[late])),
        "initial_abs_v_probe_m": float(v[0]),
        "peak_abs_v_probe_m": abs(_response_peak(t, v)[0]),
        "late_abs_v_probe_m": float(np.nanmax(v[late])),
        "initial_torque_Nm": float(torque[0]),
        "torque_min_Nm": float(np.nanmin(torque)),
        "torque_max_Nm": float(np.nanmax(torque[response_start(torque) :])),
        "torque_steady_Nm": float(np.nanmean(torque[late])),
        # interval means are exact averages, so their moving average is a true 60-s mean
        "torque_min_60s_mean_Nm": float(
            np.nanmin(moving_average(torque_mean[1:], round(60.0 / dt_out)))
            if torque_mean.size > 1
            else torque_mean[0]
        ),
        "slack": float(np.nanmax(s["slack"]) > 0),
        # mean libration while the reel moves (|l'| > 0.1 m/s): the Coriolis deflection
        "reeling_mean_libration_deg": _reeling_mean(lib, s["length_rate"]),
        "strain_ratio_probe_max": float(np.nanmax(s["strain_ratio_probe"])),
        "energy_balance_error": energy_balance_error(s),
    }
    if "libration_out_of_plane" in s:  # a 3-D run
        phi = np.degrees(np.abs(s["libration_out_of_plane"]))
        out["initial_libration_out_of_plane_deg"] = float(phi[0])
        # the swing's largest excursion, the start included (a deployment only shrinks it)
        out["peak_libration_out_of_plane_deg"] = float(np.nanmax(phi))
        out["late_libration_out_of_plane_deg"] = float(np.nanmax(phi[late]))
    if target_length is not None:
        for tol in SETTLE_TOLERANCES:
            out[f"settle_time_{tol * 100:g}pct_s"] = settle_time(t, s["length"], target_length, tol)
    if "mission_function" in s and np.isfinite(s["mission_function"]).all():
        m = s["mission_function"]
        dis = s["mission_dissipation"]
        scale = abs(dis[-1]) if dis[-1] != 0 else 1.0
        out["eq16_max_relative_error"] = float(np.max(np.abs((m - m[0]) + dis)) / scale)
    return out
