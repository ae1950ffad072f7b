"""Out-of-plane libration under the paper's law: simulation, adiabatic law and the rigid rod.

Five 3-D runs started with an out-of-plane libration (phi' = 0) of ``--phi0`` degrees (5 by
default) or 2 degrees: the paper's deployment (``deploy``, 10 km -> 100 km) and retrieval
(``retrieve``, ``retrieve_2deg``, 100 km -> 10 km) under the mission-function law, and
retrievals at a constant reel rate (``retrieve_rate``, ``retrieve_rate_2deg``: law
``prescribed_rate``, ``--rate`` m/s, to 10 km and no further, from the retrieval's length and
longitudinal state but without its in-plane libration and transverse start). Each run is saved
as a results file; everything after that is read back from the files. For each run:

* the envelope of the out-of-plane angle phi (the peak of abs(phi) in each half period);
* the adiabatic prediction phi_amp(l) = phi_0 [I(l_0) omega(l_0) / (I(l) omega(l))]^(1/2)
  with I = m_S l^2 + rho_T l^3 / 3 (docs/model_3d.md, Eq. 3D.56) at the recorded length;
* the nonlinear rigid rod (tip mass plus tether mass) integrated with scipy's solve_ivp through
  the recorded l(t) and l'(t): its in-plane angle free ("rod"), driven by the recorded in-plane
  angle, and through l(t) with the reel rate's beat at twice the libration frequency removed;
* at the final length: the fit 1/A^2 = 1/A_0^2 + c t (cubic damping), the c of the linearised
  closed loop of rod and mission-function law (V.5 of docs/validation.md), and the energy
  budget (3D.55) of the amplitude's change, split into the reel-rate and in-plane terms.

Printed: one ``key[case] = value`` line per number (angles in degrees), and the table
``table.md`` / ``table.csv``; figures ``amplitude.png`` (the five runs), ``mechanism.png``
(phi and l' over the last hours of the retrieval) and ``length.png``.

    python examples/out_of_plane/study.py                      # dx = 1000 m, 20 h (~1 min)
    python examples/out_of_plane/study.py --full               # dx = 250 m: the docs' figures
    python examples/out_of_plane/study.py --hours 4 --dx 2000  # a quick look (the example test)
    python examples/out_of_plane/study.py --replot             # figures from existing files

The explicit scheme runs at Courant number 0.9, not the paper's 0.9974: the swings of up to
35-55 deg raise the transverse slopes and with them the wave speed (the paper's step exceeds
the explicit limit in the 3-D retrieval). The findings: docs/out_of_plane_study.md.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from scipy.ndimage import uniform_filter1d

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rigid_rod import Rod, adiabatic_amplitude, envelope, integrate, mission_function_damping

from tetherdyn.config import load_scenario
from tetherdyn.results import open_results, save
from tetherdyn.simulate import simulate

#: case name -> (built-in scenario, overrides beyond the common ones, label)
CASES: dict[str, tuple[str, dict[str, Any], str]] = {
    "deploy": ("deploy", {}, "deployment 10 -> 100 km, mission function"),
    "retrieve": ("retrieve", {}, "retrieval 100 -> 10 km, mission function"),
    "retrieve_rate": (
        "retrieve",
        {
            "control.law": "prescribed_rate",
            "control.target_length": 10000.0,
            "initial.libration_deg": 0.0,
            "initial.v_amplitude": 0.0,
        },
        "retrieval 100 -> 10 km, constant rate",
    ),
    # the same two retrievals from a 2 deg swing: small enough for the adiabatic law to hold
    # all the way (2 x 11.3 = 23 deg at 10 km)
    "retrieve_2deg": (
        "retrieve",
        {"initial.out_of_plane_deg": 2.0},
        "retrieval 100 -> 10 km, mission function, 2 deg",
    ),
    "retrieve_rate_2deg": (
        "retrieve",
        {
            "control.law": "prescribed_rate",
            "control.target_length": 10000.0,
            "initial.libration_deg": 0.0,
            "initial.v_amplitude": 0.0,
            "initial.out_of_plane_deg": 2.0,
        },
        "retrieval 100 -> 10 km, constant rate, 2 deg",
    ),
}
SERIES = (
    "length",
    "length_rate",
    "libration",
    "libration_rate",
    "libration_out_of_plane",
    "libration_out_of_plane_rate",
)


def run_cases(args: argparse.Namespace) -> None:
    """Simulate every case and save its results file in ``args.out``."""
    for name, (source, extra, _) in CASES.items():
        overrides: dict[str, Any] = {
            "initial.out_of_plane_deg": args.phi0,
            "numerics.dx": args.dx,
            "numerics.courant": args.courant,
            "run.duration": args.hours * 3600.0,
            "output.snapshot_interval": 3600.0,
            **extra,
        }
        if overrides.get("control.law") == "prescribed_rate":
            # run to the stop, not beyond: the kinematic reel halts at once, and the kink
            # it launches along the tether is not the subject here
            overrides["control.rate"] = args.rate
            start = load_scenario(source, overrides).initial.length
            to_stop = (start - overrides["control.target_length"]) / abs(args.rate)
            overrides["run.duration"] = min(overrides["run.duration"], to_stop)
        result = simulate(load_scenario(source, overrides))
        save(result, args.out / f"{name}.nc")
        print(f"status[{name}] = {result.status}")
        if result.status != "completed":
            print(f"message[{name}]: {result.message}")


def analyse(path: Path) -> dict[str, Any]:
    """Envelopes of the simulation, the adiabatic law and the rod, from one results file."""
    with open_results(path) as ds:
        time = ds["time"].values.astype(float)
        s = {k: ds[k].values.astype(float) for k in SERIES}
        attrs = dict(ds.attrs)
    rod = Rod.from_attrs(attrs)
    initial = (
        s["libration"][0],
        s["libration_rate"][0],
        s["libration_out_of_plane"][0],
        s["libration_out_of_plane_rate"][0],
    )
    free = integrate(rod, time, s["length"], s["length_rate"], initial, rtol=1e-9)
    driven = integrate(
        rod,
        time,
        s["length"],
        s["length_rate"],
        initial,
        theta=s["libration"],
        theta_rate=s["libration_rate"],
        rtol=1e-9,
    )
    # the law's beat at twice the libration frequency removed: l' averaged over its period
    window = max(1, round(math.pi / (2 * rod.orbit_rate) / (time[1] - time[0])))
    smooth_rate = uniform_filter1d(s["length_rate"], window, mode="nearest")
    smooth_length = s["length"][0] + np.concatenate(
        ([0.0], np.cumsum(0.5 * (smooth_rate[1:] + smooth_rate[:-1]) * np.diff(time)))
    )
    smooth = integrate(rod, time, smooth_length, smooth_rate, initial, rtol=1e-9)
    phi0 = abs(s["libration_out_of_plane"][0])
    env = {
        "rod_smooth": envelope(time, smooth["libration_out_of_plane"]),
        "simulation": envelope(time, s["libration_out_of_plane"]),
        "rod": envelope(time, free["libration_out_of_plane"]),
        "rod_driven": envelope(time, driven["libration_out_of_plane"]),
    }
    return {
        "time": time,
        "series": s,
        "rod": rod,
        "free": free,
        "driven": driven,
        "envelope": env,
        "adiabatic": adiabatic_amplitude(rod, phi0, s["length"][0], s["length"]),
        "attrs": attrs,
        "status": str(attrs.get("status", "")),
        "message": str(attrs.get("message", "")),
        "dx": float(attrs["dx_m"]),
        "dt": float(attrs["dt_s"]),
        "phi0": phi0,
    }


def last_peak(env: tuple[np.ndarray, np.ndarray], end: float) -> tuple[float, float]:
    """(time, peak) of the last half period whose peak came before the record's ``end`` (s, rad).

    A peak at the last record is a cut piece, not a turning point: skipped.
    """
    t, peaks = env
    k = len(t) - 1
    while k > 0 and t[k] >= end:
        k -= 1
    return float(t[k]), float(peaks[k])


def summarise(name: str, a: dict[str, Any]) -> dict[str, Any]:
    """The table row of one case; also printed as ``key[case] = value`` lines.

    peak: the largest half-period peak after the start; final: the last complete half-period
    peak, beside the adiabatic law at the same instant and the rod's own last complete peak.
    """
    time, s = a["time"], a["series"]
    t_sim, p_sim = a["envelope"]["simulation"]
    later = t_sim > t_sim[0]  # the start is a turning point, not a response
    peak = float(np.max(p_sim[later])) if np.any(later) else float(p_sim[0])
    rod: Rod = a["rod"]
    end = float(time[-1])
    t_final, final = last_peak(a["envelope"]["simulation"], end)
    _, rod_final = last_peak(a["envelope"]["rod"], end)
    _, driven_final = last_peak(a["envelope"]["rod_driven"], end)
    _, smooth_final = last_peak(a["envelope"]["rod_smooth"], end)
    k_final = min(int(np.searchsorted(time, t_final)), len(time) - 1)
    predicted = float(a["adiabatic"][k_final])
    t_smooth, p_smooth = a["envelope"]["rod_smooth"]
    smooth_peak = float(np.max(p_smooth[t_smooth > t_smooth[0]]))
    row = {
        "case": name,
        "status": a["status"],
        "end_h": time[-1] / 3600,
        "length_start_km": s["length"][0] / 1e3,
        "length_end_km": s["length"][-1] / 1e3,
        "initial_deg": math.degrees(a["phi0"]),
        "peak_deg": math.degrees(peak),
        "final_time_h": t_final / 3600,
        "final_length_km": s["length"][k_final] / 1e3,
        "final_deg": math.degrees(final),
        "adiabatic_deg": math.degrees(predicted),
        "rod_deg": math.degrees(rod_final),
        "rod_driven_deg": math.degrees(driven_final),
        "rod_smooth_peak_deg": math.degrees(smooth_peak),
        "rod_smooth_final_deg": math.degrees(smooth_final),
        "ratio_adiabatic": final / predicted,
        "ratio_rod": final / rod_final,
        # the action J = E_phi / omega ~ I omega phi_amp^2 (3D.55), end against start
        "action_ratio": (final / predicted) ** 2,
        "peak_in_plane_deg": math.degrees(float(np.max(np.abs(s["libration"])))),
        "exponent_start": rod.amplitude_exponent(float(s["length"][0])),
        "exponent_end": rod.amplitude_exponent(float(s["length"][-1])),
        "final_span_start_h": final_span(a) / 3600,
        **cubic_damping(a, final_span(a)),
        "damping_c_closed_loop_deg2_per_h": closed_loop_damping(a),
        **energy_budget(a, final_span(a)),
    }
    for key, value in row.items():
        if isinstance(value, float):
            print(f"{key}[{name}] = {value:.6g}")
    return row


def final_span(a: dict[str, Any]) -> float:
    """Start (s) of the span at the final length: after the envelope's peak, from the last entry
    of l into the band of 5 % about its final value."""
    time, length = a["time"], a["series"]["length"]
    t_env, p_env = a["envelope"]["simulation"]
    t_peak = float(t_env[1:][np.argmax(p_env[1:])]) if len(t_env) > 1 else float(time[-1])
    outside = np.nonzero(np.abs(length - length[-1]) > 0.05 * length[-1])[0]
    if len(outside) == 0:
        return t_peak
    if outside[-1] + 1 >= len(time):
        return float(time[-1])
    return max(float(time[outside[-1] + 1]), t_peak)


def referred(a: dict[str, Any], length: Any) -> Any:
    """[I omega / (I omega)_end]^(1/2): multiplies an amplitude at ``length`` to the final length
    by the adiabatic law (3D.56)."""
    rod: Rod = a["rod"]
    end = a["series"]["length"][-1]
    return np.sqrt(
        rod.inertia(length) * rod.frequency(length) / (rod.inertia(end) * rod.frequency(end))
    )


def cubic_damping(a: dict[str, Any], start: float) -> dict[str, float]:
    """The fit 1/A^2 = 1/A_0^2 + c t over the envelope from ``start`` (s) (dA/dt = -c A^3 / 2).

    A referred to the final length (:func:`referred`), so that what is left of the length
    change does not count; over at least 3 h: c in deg^-2 per hour and the largest relative
    residual of 1/A^2 (NaN where there is no such span).
    """
    time, length = a["time"], a["series"]["length"]
    t_env, p_env = a["envelope"]["simulation"]
    use = (t_env >= start) & (t_env < time[-1])
    if np.count_nonzero(use) < 6 or time[-1] - start < 3 * 3600:
        return {"damping_c_deg2_per_h": math.nan, "damping_fit_residual": math.nan}
    y = 1.0 / np.degrees(p_env[use] * referred(a, np.interp(t_env[use], time, length))) ** 2
    hours = t_env[use] / 3600
    slope, offset = np.polyfit(hours, y, 1)
    residual = float(np.max(np.abs(y - (slope * hours + offset))) / np.mean(y))
    return {"damping_c_deg2_per_h": float(slope), "damping_fit_residual": residual}


def closed_loop_damping(a: dict[str, Any]) -> float:
    """c (deg^-2 per hour) of the linearised closed loop of rod and mission-function law at the
    final length (``mission_function_damping``); NaN for the other laws."""
    attrs = a["attrs"]
    if attrs.get("param.control.law") != "mission_function":
        return math.nan
    law = {key: float(attrs[f"param.control.{key}"]) for key in ("a1", "a2", "a3", "p", "k")}
    damping = mission_function_damping(
        a["rod"],
        float(attrs["param.control.target_length"]),
        **law,
        axial_stiffness=float(attrs["param.system.youngs_modulus"])
        * float(attrs["param.system.cross_section"]),
        tether_length=float(attrs["param.system.tether_length"]),
    )
    return damping["c_deg2_per_h"]


def energy_budget(a: dict[str, Any], start: float) -> dict[str, float]:
    """What changes the out-of-plane amplitude from ``start`` (s) to the end, by (3D.55).

    With E = I (phi'^2 + omega^2 phi^2) / 2 and phi'' = -(I'/I) phi' - (omega^2 + delta) phi,
    dE/dt = I' (omega^2 phi^2 - phi'^2) / 2 - I delta phi phi': the reel-rate term and the
    in-plane term, delta = (Theta' + Omega)^2 + 3 Omega^2 cos^2 Theta - 4 Omega^2 (V.3), from
    the recorded series. Their effect on the amplitude referred to the final length (B, constant
    under the adiabatic law), dB/dt = (dE/dt) / (I omega^2 A) x [I omega / (I omega)_end]^(1/2),
    integrated over the span, against the change of B measured between the span's first and
    last libration periods (deg each; NaN where there is no span of 3 h).
    """
    keys = ("budget_reel_deg", "budget_in_plane_deg", "budget_total_deg", "budget_measured_deg")
    time, s, rod = a["time"], a["series"], a["rod"]
    if time[-1] - start < 3 * 3600:
        return dict.fromkeys(keys, math.nan)
    l, phi, phd = s["length"], s["libration_out_of_plane"], s["libration_out_of_plane_rate"]
    om_orbit = rod.orbit_rate
    inertia, omega = rod.inertia(l), rod.frequency(l)
    i_rate = 2 * s["length_rate"] * rod.first_moment(l)
    amp = np.hypot(phi, (phd + 0.5 * i_rate / inertia * phi) / omega)  # the WKB amplitude
    delta = (
        (s["libration_rate"] + om_orbit) ** 2
        + 3 * om_orbit**2 * np.cos(s["libration"]) ** 2
        - 4 * om_orbit**2
    )
    scale = referred(a, l) / (inertia * omega**2 * amp)
    reel = 0.5 * i_rate * (omega**2 * phi**2 - phd**2) * scale
    in_plane = -inertia * delta * phi * phd * scale
    period = 2 * math.pi / float(omega[-1])
    first = (time >= start) & (time < start + period)
    last = time > time[-1] - period
    span = (time >= np.mean(time[first])) & (time <= np.mean(time[last]))

    def integral(rate: np.ndarray) -> float:
        return math.degrees(float(np.trapezoid(rate[span], time[span])))

    b = amp * referred(a, l)
    values = (
        integral(reel),
        integral(in_plane),
        integral(reel + in_plane),
        math.degrees(float(np.mean(b[last]) - np.mean(b[first]))),
    )
    return dict(zip(keys, values, strict=True))


def verdict(row: dict[str, Any]) -> str:
    """Damps / pumps / leaves: the action at the end against the start."""
    if row["status"] != "completed":
        return f"{row['status']} at {row['end_h']:.2f} h"
    if row["action_ratio"] < 0.8:
        return "damps"
    if row["action_ratio"] > 1.25:
        return "pumps"
    return "leaves it (adiabatic)"


def write_table(rows: list[dict[str, Any]], out: Path) -> None:
    with (out / "table.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        "| case | l start -> end (km) | end (h) | initial (deg) | peak (deg) | final: t (h), l (km) "
        "| final (deg) "
        "| adiabatic (deg) | rod (deg) | rod without the beat: peak, final (deg) "
        "| final / adiabatic "
        "| final / rod "
        "| action end/start | law |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['length_start_km']:.1f} -> {r['length_end_km']:.1f} "
            f"| {r['end_h']:.2f}{'' if r['status'] == 'completed' else ' (' + r['status'] + ')'} "
            f"| {r['initial_deg']:.2f} | {r['peak_deg']:.2f} "
            f"| {r['final_time_h']:.2f}, {r['final_length_km']:.1f} | {r['final_deg']:.2f} "
            f"| {r['adiabatic_deg']:.2f} | {r['rod_deg']:.2f} | {r['rod_smooth_peak_deg']:.2f}, {r['rod_smooth_final_deg']:.2f} "
            f"| {r['ratio_adiabatic']:.3f} "
            f"| {r['ratio_rod']:.4f} | {r['action_ratio']:.3f} | {verdict(r)} |"
        )
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def plot(results: dict[str, dict[str, Any]], out: Path) -> None:
    """amplitude.png, mechanism.png, length.png from the analysed files."""
    fig, axes = plt.subplots(len(results), 1, figsize=(8.0, 2.6 * len(results)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (name, a) in zip(axes, results.items(), strict=True):
        h = a["time"] / 3600
        ax.plot(
            h,
            np.degrees(np.abs(a["series"]["libration_out_of_plane"])),
            lw=0.4,
            color="0.75",
            label="|phi|, simulation",
        )
        for key, style, label in (
            ("simulation", dict(color="C0", lw=1.8), "envelope, simulation"),
            ("rod", dict(color="C1", lw=1.0, ls="--"), "rigid rod, simulated l(t)"),
            ("rod_smooth", dict(color="C2", lw=1.0, ls="-."), "rigid rod, l(t) without the beat"),
        ):
            t, p = a["envelope"][key]
            whole = t < a["time"][-1]  # the piece the end cuts has no peak
            ax.plot(t[whole] / 3600, np.degrees(p[whole]), label=label, **style)  # type: ignore[arg-type]
        ax.plot(
            h, np.degrees(a["adiabatic"]), color="C3", lw=1.2, ls=":", label="adiabatic law (3D.56)"
        )
        ax.set_ylabel("out-of-plane angle [deg]")
        ax.set_title(
            CASES[name][2] + ("" if a["status"] == "completed" else f" ({a['status']})"),
            fontsize=10,
        )
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[-1].set_xlabel("time [h]")
    dx = next(iter(results.values()))["dx"]
    fig.suptitle(f"Out-of-plane libration amplitude (dx = {dx:g} m)", fontsize=11)
    fig.tight_layout()
    fig.savefig(out / "amplitude.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8.0, 5.0), sharex=True)
    for name, a in results.items():
        axes[0].plot(a["time"] / 3600, a["series"]["length"] / 1e3, label=CASES[name][2])
        axes[1].plot(a["time"] / 3600, a["series"]["length_rate"], lw=0.6)
    axes[0].set_ylabel("l [km]")
    axes[1].set_ylabel("l' [m/s]")
    axes[1].set_xlabel("time [h]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "length.png", dpi=110)
    plt.close(fig)

    if "retrieve" in results:
        a = results["retrieve"]
        t = a["time"]
        window = t >= max(t[0], t[-1] - 3 * 3600)
        fig, ax = plt.subplots(figsize=(8.0, 3.6))
        ax.plot(
            t[window] / 3600,
            np.degrees(a["series"]["libration_out_of_plane"][window]),
            color="C0",
            label="phi [deg]",
        )
        ax.set_ylabel("phi [deg]", color="C0")
        ax.set_xlabel("time [h]")
        ax2 = ax.twinx()
        ax2.plot(
            t[window] / 3600,
            a["series"]["length_rate"][window],
            color="C2",
            lw=0.9,
            label="l' [m/s]",
        )
        ax2.set_ylabel("l' [m/s]", color="C2")
        ax.set_title(
            "Retrieval, mission function: the reel rate beats at twice the libration frequency",
            fontsize=10,
        )
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / "mechanism.png", dpi=110)
        plt.close(fig)
    print(f"figures: {out / 'amplitude.png'}, {out / 'length.png'}, {out / 'mechanism.png'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phi0", type=float, default=5.0, help="initial out-of-plane angle, deg")
    parser.add_argument("--rate", type=float, default=-3.0, help="constant reel rate, m/s")
    parser.add_argument("--dx", type=float, default=1000.0, help="node spacing, m")
    parser.add_argument("--courant", type=float, default=0.9, help="explicit Courant number")
    parser.add_argument("--hours", type=float, default=20.0, help="simulated time, h")
    parser.add_argument("--full", action="store_true", help="dx = 250 m (the paper's mesh)")
    parser.add_argument("--replot", action="store_true", help="analyse existing files only")
    parser.add_argument("--out", type=Path, default=Path("out/out_of_plane"), help="output folder")
    args = parser.parse_args()
    if args.full:
        args.dx = 250.0
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.replot:
        run_cases(args)
    results = {name: analyse(args.out / f"{name}.nc") for name in CASES}
    rows = [summarise(name, a) for name, a in results.items()]
    write_table(rows, args.out)
    plot(results, args.out)


if __name__ == "__main__":
    main()
