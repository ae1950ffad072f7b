"""The paper's deployment under orbital perturbations: what each one does to the control law.

The runs are those of ``examples/compare/perturbations.toml`` (the paper's deployment
downward, scenario ``probe``, with one perturbation at a time: drag from the exponential and
the NRLMSIS atmosphere, the electrodynamic force in the dipole and the IGRF field, eccentric
orbits e = 0.01 and 0.05 beside circular twins at their mean motion), plus the cases of
:data:`EXTRA_RUNS`: the J2 reference frame at i = 0, 51.6 and 97 deg, the NRLMSIS drag on
the eccentric orbit e = 0.01 and in the J2 frame at 51.6 deg, and a case the scenario refuses
(the J2 frame on the planar kernels): a refused case is skipped with the refusal as its
note. They
run through ``tetherdyn.compare`` (results files ``runs/<label>.nc``, ``comparison.md/.csv``
and its overlaid figures of length, libration, |v| at the probe and torque); everything after
that is read back from the results files. For each run (SI; angles in degrees):

* the time from which l stays within 0.2 % of the target, and within 0.2 % of its own final
  length (the mean over the last ``--window`` hours; the law may settle short of the target);
* peak in-plane and out-of-plane libration; the final equilibrium angle (mean libration over
  the window); the residual vibration (mean |v| at the probe over the window); the peak
  torque; the minimum tension;
* the energy balance H_hat(t) - H_hat(0) + W_reel - E_in = W_force + W_frame (largest
  residual over the run, relative to the largest |H_hat(t) - H_hat(0)|);
* the mission function: Eq. (16) as the paper states it, M(t) - M(0) = -k int l'^2 dt, and
  modified by the perturbations (:func:`mission_perturbation`): the largest residual of each,
  relative to int k l'^2 dt at the end, the perturbation's share, and the largest rise of M
  (the law's guarantee that M never increases);
* where the law comes to rest: the rest condition of Eqs. (14)-(15) with l' = l'' = 0,
  a2 l^(p-1) (l - l_m) [(p/2)(l - l_m) + l] = a3 (Q - Q_e), with the tension Q at the reel
  averaged over the window, and the same balance with the window's mean l' and l'' (the
  length still creeps toward its rest) against the mean length (:func:`law_balance`);
* the residual |v| at the probe split into the static bow (mean v over the window) and the
  vibration about it (mean |v - mean v|): a distributed force bows the tether;
* the static tilt of a rigid straight tether under the drag of the exponential atmosphere or
  the aligned dipole's Lorentz force (:func:`static_angle`, the moment balance about O of
  docs/model.md, sections 4.14-4.15, with the density and the field along the tether),
  against the final angle;
* on an eccentric orbit, the libration's response at the orbit frequency over the window
  against the rigid rod's forced libration Theta = e sin M (:func:`forced_libration`);
* in the J2 frame, the out-of-plane libration's response at the orbit frequency over the
  window against the rigid rod's, phi = (5/2) J2 (R_E/a)^2 sin(2i) sin u
  (:func:`rigid_out_of_plane`, :func:`forced_out_of_plane`).

Written: ``perturbations.md`` and ``perturbations.csv`` (the study's table), ``eq16.png``
(M(t) - M(0) + int k l'^2 dt against the perturbations' term) and ``final_state.png`` (length
and libration over the last hours), beside the comparison's files.

    python examples/perturbations/study.py                      # dx = 1000 m, 20 h
    python examples/perturbations/study.py --full               # dx = 250 m: the docs' numbers
    python examples/perturbations/study.py --dx 2000 --hours 3  # a quick look (the test)
    python examples/perturbations/study.py --replot             # from existing results files

The findings: docs/perturbations.md.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from scipy.optimize import brentq

from tetherdyn.compare import (
    RUNS_DIR,
    CompareRun,
    CompareSpec,
    build_runs,
    compare,
    comparison_metrics,
    read_compare,
    slugify,
)
from tetherdyn.config import Scenario, build_scenario
from tetherdyn.environment.constants import EARTH_J2, EARTH_RADIUS, EARTH_ROTATION_RATE
from tetherdyn.environment.magnetic import DIPOLE_B0
from tetherdyn.environment.orbit import solve_kepler, true_to_mean_anomaly
from tetherdyn.errors import ConfigError
from tetherdyn.metrics import settle_time
from tetherdyn.physics.environment import FRAME_TABLE_INTERVALS, FRAME_TABLE_STEP
from tetherdyn.physics.equilibrium import equilibrium_reelout_strain
from tetherdyn.results import open_results
from tetherdyn.simulate import j2_frame_table

HERE = Path(__file__).resolve().parent
COMPARISON = HERE.parent / "compare" / "perturbations.toml"
HOUR = 3600.0
#: cases beyond the comparison file: kept when the scenario accepts them, else skipped with
#: the refusal as the note. The J2 frame equatorial (it stays in the plane), at the ISS's
#: inclination and at a sun-synchronous one (the out-of-plane forcing ~ sin 2i); the NRLMSIS
#: drag of the probe scenario on the e = 0.01 orbit (perigee at the paper's radius, as the
#: comparison's eccentric runs) and in the J2 frame at 51.6 deg; and the J2 frame on the
#: planar kernels (refused: the frame turns the tether out of the plane).
EXTRA_RUNS: tuple[CompareRun, ...] = (
    CompareRun("J2, i = 0", ('environment.atmosphere="none"', 'orbit.gravity="j2"')),
    CompareRun(
        "J2, i = 51.6 deg",
        ('environment.atmosphere="none"', 'orbit.gravity="j2"', "orbit.inclination_deg=51.6"),
    ),
    CompareRun(
        "J2, i = 97 deg",
        ('environment.atmosphere="none"', 'orbit.gravity="j2"', "orbit.inclination_deg=97.0"),
    ),
    CompareRun(
        "eccentric, e = 0.01, drag, NRLMSIS",
        (
            "orbit.semi_major_axis=6686868.7",
            "system.orbit_rate=0.00116234432",
            "orbit.eccentricity=0.01",
        ),
    ),
    CompareRun(
        "J2, i = 51.6 deg, drag, NRLMSIS", ('orbit.gravity="j2"', "orbit.inclination_deg=51.6")
    ),
    CompareRun("J2, planar", ('orbit.gravity="j2"', 'numerics.dimensions="2"')),
)
SETTLE_TOLERANCE = 0.002


# ------------------------------------------------------------------------------ the runs


def study_spec(args: argparse.Namespace) -> tuple[CompareSpec, list[tuple[str, str]]]:
    """The comparison of the file plus :data:`EXTRA_RUNS`, the grid and duration of ``args``;
    the runs the scenario refuses are left out and returned as (label, reason)."""
    spec = read_compare(args.comparison)
    shared = (
        *spec.overrides,
        f"numerics.dx={args.dx}",
        f"run.duration={args.hours * HOUR}",
        f"output.snapshot_interval={HOUR}",
        *args.set,
    )
    spec = dataclasses.replace(
        spec, runs=(*spec.runs, *EXTRA_RUNS), overrides=shared, window=args.window * HOUR
    )
    kept, skipped = [], []
    for run in spec.runs:
        try:
            build_runs(dataclasses.replace(spec, runs=(run,)))
        except ConfigError as exc:
            skipped.append((run.label, f"{exc.key}: {exc.reason}"))
            continue
        kept.append(run)
    return dataclasses.replace(spec, runs=tuple(kept)), skipped


# ------------------------------------------------------------------------------ physics


def j2_frame(sc: Scenario, time: np.ndarray) -> dict[str, np.ndarray]:
    """The J2 frame as the kernels fly it (docs/model.md, section 4.17), from the same table
    of cubics (:func:`tetherdyn.simulate.j2_frame_table`, built from the scenario: the run's
    duration and elements) at ``time`` (s, from 0): the frame rates omega_Z ("rate") and
    omega_X (rad/s, the kernels' axes), the entries S_XX ("gradient", the radial coefficient
    of the reel equation and the inflow potential) and S_XZ of S = G + |omega|^2 I -
    omega omega^T (1/s^2), and the in-plane turn u = u(0) + int omega_Z dt (rad, from the
    argument of latitude at t = 0)."""
    table = j2_frame_table(sc)
    unit = sc.system.scaling.time
    x = np.asarray(time, dtype=float) / unit
    step = float(table[0, FRAME_TABLE_STEP])
    count = int(table[0, FRAME_TABLE_INTERVALS])
    k = np.clip((x // step).astype(int), 0, count - 1)
    tau = x - k * step
    rows = table[k + 1]

    def value(q: int) -> np.ndarray:
        c = rows[:, 4 * q : 4 * q + 4]
        return np.asarray(((c[:, 0] * tau + c[:, 1]) * tau + c[:, 2]) * tau + c[:, 3])

    rate = value(2) / unit
    u0 = math.radians(sc.orbit.argument_of_perigee_deg + sc.orbit.true_anomaly_deg)
    turn = u0 + cumulative(np.asarray(time, dtype=float), rate)
    return {
        "rate": rate,
        "gradient": value(3) / unit**2,
        "omega_x": value(0) / unit,
        "s_xz": value(7) / unit**2,
        "mean_anomaly": turn,
    }


def kepler(sc: Scenario, time: np.ndarray) -> dict[str, np.ndarray]:
    """The reference orbit's frame rate nu' (rad/s), its radial gravity-gradient coefficient
    g = nu'^2 + 2 mu/R^3 (1/s^2; 3 Omega^2 on a circle) and the mean anomaly M (rad) at
    ``time`` (s): mean motion n = system.orbit_rate and mu = n^2 a^3, as the kernels take it
    (docs/model.md, section 4.16). In the J2 frame (``orbit.gravity = "j2"``) the same keys
    from :func:`j2_frame`: omega_Z for nu', S_XX for g, the in-plane turn for M."""
    if sc.orbit.gravity == "j2":
        return j2_frame(sc, time)
    n = sc.system.orbit_rate
    e = sc.orbit.eccentricity
    if e == 0.0:
        one = np.ones_like(time)
        return {"rate": n * one, "gradient": 3 * n * n * one, "mean_anomaly": n * time}
    mean = true_to_mean_anomaly(math.radians(sc.orbit.true_anomaly_deg), e) + n * time
    big = solve_kepler(mean, e)
    nu = 2 * np.arctan2(np.sqrt(1 + e) * np.sin(big / 2), np.sqrt(1 - e) * np.cos(big / 2))
    rate = n * (1 + e * np.cos(nu)) ** 2 / (1 - e * e) ** 1.5
    a_over_r = 1.0 / (1.0 - e * np.cos(big))
    return {"rate": rate, "gradient": rate**2 + 2 * n * n * a_over_r**3, "mean_anomaly": mean}


def equilibrium_reel_force(sc: Scenario, length: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """Q_e = eps_e + eps_e^2/2 (N, times E_T A_T) of the static equilibrium, Eqs. (6)-(7), at
    ``length`` (m) for the orbit rate ``rate`` (rad/s; radial gravity-gradient coefficient
    3 rate^2): the law's equilibrium reel force (docs/model.md 4.10)."""
    sy = sc.system
    scl = sy.scaling
    ds = sc.dimensionless_system()
    omega = np.asarray(rate, dtype=float) * scl.time
    lengths = np.asarray(length, dtype=float) / scl.length
    eps = np.array(
        [
            equilibrium_reelout_strain(float(li), float(wi), ds.d_cos_alpha, ds.subsatellite_mass)
            for li, wi in zip(*np.broadcast_arrays(lengths, omega), strict=True)
        ]
    )
    return (eps + 0.5 * eps * eps) * sy.youngs_modulus * sy.cross_section


def cumulative(time: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral of ``values`` over ``time`` (0 at the start)."""
    return np.concatenate(([0.0], np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(time))))


def mission_perturbation(sc: Scenario, time: np.ndarray, s: dict[str, np.ndarray]) -> np.ndarray:
    """The perturbations' share of M(t) - M(0) (dimensionless, as M), docs/perturbations.md:

    (a3 / (E_T A_T L)) [W_force + W_frame + int l' (Q_e^0 - Q_e(t) + (rho_T/2)(g_0 - g(t))
    (d cos alpha)^2) dt].

    The force terms' and the frame's work enter H_hat, so M, with the weight a3 (in the
    paper's energy unit E_T A_T L). On an eccentric orbit (and in the J2 frame, with omega_Z
    for nu' and S_XX for g: :func:`kepler`) the law's equilibrium reel force
    Q_e(t) is that of a circle at the frame rate nu'(t) (radial coefficient 3 nu'^2, not the
    frame's g(t) = nu'^2 + 2 mu/R^3), while the recorded H_hat_e(l) is the equilibrium of the
    frame frozen at t = 0 (radial coefficient g_0, reel force Q_e^0 at the rate
    sqrt(g_0/3)), and the material reeled out at O carries the potential
    -(g(t)/2)(d cos alpha)^2 per unit mass: their difference is the integral. On a circle it
    vanishes identically."""
    sy = sc.system
    energy_unit = sy.scaling.unit("energy")
    work = s["force_work"] + s["frame_work"]
    if sc.orbit.eccentricity > 0.0 or sc.orbit.gravity == "j2":
        k = kepler(sc, time)
        g0 = float(k["gradient"][0])
        q_now = equilibrium_reel_force(sc, s["length"], k["rate"])
        q_start = equilibrium_reel_force(sc, s["length"], np.full_like(time, math.sqrt(g0 / 3)))
        dca = sy.drum_offset * math.cos(sy.drum_angle)
        power = s["length_rate"] * (
            q_start - q_now + 0.5 * sy.linear_density * (g0 - k["gradient"]) * dca * dca
        )
        work = work + cumulative(time, power)
    return sc.control.a3 * work / energy_unit


def rest_length(sc: Scenario, rhs: float) -> float:
    """The length (m) where the mission-function law's length equation balances
    a2 l^(p-1) (l - l_m) [(p/2)(l - l_m) + l] = ``rhs`` (dimensionless). The law at rest
    (l' = l'' = 0 in Eqs. 14-15 with Eq. 2a) has rhs = a3 (Q - Q_e): the reel force Q and the
    law's equilibrium force Q_e in E_T A_T; averaged over a window while l still creeps,
    rhs = a3 <Q - Q_e - l'^2/2> - k <l'> - a1 <l''> (:func:`law_balance`)."""
    c = sc.control
    lm = c.target_length / sc.system.scaling.length

    def balance(x: float) -> float:
        return c.a2 * x ** (c.p - 1) * (x - lm) * (0.5 * c.p * (x - lm) + x) - rhs

    return float(brentq(balance, 0.5 * lm, 1.5 * lm, xtol=1e-14)) * sc.system.scaling.length


def law_balance(
    sc: Scenario, time: np.ndarray, s: dict[str, np.ndarray], late: np.ndarray
) -> tuple[float, float]:
    """(rest length, window-balanced length) in m, :func:`rest_length` with the means over
    the window ``late``: the tension at the reel Q = T + T^2/(2 E_T A_T) (the work-conjugate
    reel force, docs/model.md 4.4, without its v_s^2 term) and the law's Q_e(l) at the frame
    rate (nu'(t) on an ellipse)."""
    c = sc.control
    sy = sc.system
    scl = sy.scaling
    ea = sy.youngs_modulus * sy.cross_section
    t = time[late]
    tension = s["tension_reelout"][late]
    dq = (
        np.mean(
            tension
            + 0.5 * tension * tension / ea
            - equilibrium_reel_force(sc, s["length"][late], kepler(sc, t)["rate"])
        )
        / ea
    )
    velocity = scl.unit("velocity")
    rate = s["length_rate"][late] / velocity
    span = (t[-1] - t[0]) / scl.time
    creep = c.k * (s["length"][late][-1] - s["length"][late][0]) / scl.length / span
    accel = c.a1 * (rate[-1] - rate[0]) / span
    rest = rest_length(sc, c.a3 * dq)
    return rest, rest_length(sc, c.a3 * (dq - 0.5 * np.mean(rate**2)) - creep - accel)


def static_angle(sc: Scenario, length: float) -> float:
    """Static tilt Theta (deg, the kernels' libration angle) of a rigid straight tether of
    ``length`` (m) under the drag of the exponential atmosphere or the aligned dipole's
    Lorentz force, equatorial orbit: the moment balance about O of the gravity gradient and
    the force (docs/model.md, sections 4.14-4.15), the density and the field evaluated along
    the tether (NaN for any other case)."""
    env, sy, orb = sc.environment, sc.system, sc.orbit
    drag = env.atmosphere == "exponential"
    lorentz = env.magnetic_field == "dipole" and env.current != 0.0 and env.atmosphere == "none"
    if not (drag or lorentz) or orb.eccentricity > 0.0 or orb.inclination_deg not in (0.0, 180.0):
        return math.nan
    sign = 1.0 if sy.deployment_direction == "up" else -1.0  # kernel axes = sign x physical
    omega, a = sy.orbit_rate, orb.semi_major_axis
    spin = omega - EARTH_ROTATION_RATE * math.cos(math.radians(orb.inclination_deg))
    d = sy.drum_offset * np.array([math.cos(sy.drum_angle), math.sin(sy.drum_angle)])
    s = np.linspace(0.0, length, 4001)
    diameter = math.sqrt(4 * sy.cross_section / math.pi)

    def moment(theta: float) -> float:
        t_hat = np.array([math.cos(theta), math.sin(theta)])
        pos = d[None, :] + s[:, None] * t_hat[None, :]  # kernel frame, from the centre of mass
        phys = sign * pos
        radius = np.hypot(a + phys[:, 0], phys[:, 1])
        arm = s[:, None] * t_hat[None, :]
        # the gravity gradient 3 Omega^2 X_abs e_X per unit mass (invariant under the turn)
        grav = np.zeros_like(pos)
        grav[:, 0] = 3 * omega**2 * pos[:, 0]
        dm = np.full_like(s, sy.linear_density)
        m_grav = np.trapezoid(dm * (arm[:, 0] * grav[:, 1] - arm[:, 1] * grav[:, 0]), s)
        m_grav += sy.subsatellite_mass * (arm[-1, 0] * grav[-1, 1] - arm[-1, 1] * grav[-1, 0])
        if drag:
            rho = env.reference_density * np.exp(
                -(radius - EARTH_RADIUS - env.reference_altitude) / env.scale_height
            )
            # wind (Omega - omega_E) e_Z x (a e_X + R), physical; into kernel axes
            v = sign * spin * np.stack([-phys[:, 1], a + phys[:, 0]], axis=1)
            w = v - (v @ t_hat)[:, None] * t_hat[None, :]
            f = -0.5 * rho[:, None] * env.drag_coefficient_tether * diameter
            f = f * np.linalg.norm(w, axis=1)[:, None] * w
            body = -0.5 * rho[-1] * env.drag_coefficient_subsatellite * env.subsatellite_area
            body_f = body * np.linalg.norm(v[-1]) * v[-1]
        else:
            b_z = (
                DIPOLE_B0
                * (EARTH_RADIUS / radius) ** 3
                * (1.0 if orb.inclination_deg == 0 else -1.0)
            )
            # I dl x B along the tether, dl = t_hat ds from the main body toward the subsatellite
            f = env.current * b_z[:, None] * np.stack([t_hat[1] + 0 * s, -t_hat[0] + 0 * s], axis=1)
            body_f = np.zeros(2)
        m_force = np.trapezoid(arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0], s)
        m_force += arm[-1, 0] * body_f[1] - arm[-1, 1] * body_f[0]
        return float(m_grav + m_force)

    return math.degrees(brentq(moment, -0.5, 0.5, xtol=1e-12))


def forced_libration(
    sc: Scenario, time: np.ndarray, libration: np.ndarray, window: np.ndarray
) -> float:
    """Amplitude (deg) of the libration's component at the orbit frequency over ``window``
    (a least-squares fit of mean + sin M + cos M + the free libration at sqrt(3) n), NaN on a
    circle; the rigid rod's forced libration is Theta = e sin M (first order in e)."""
    if sc.orbit.eccentricity == 0.0:
        return math.nan
    mean = kepler(sc, time)["mean_anomaly"][window]
    free = math.sqrt(3.0) * sc.system.orbit_rate * time[window]
    basis = np.stack(
        [np.ones_like(mean), np.sin(mean), np.cos(mean), np.sin(free), np.cos(free)], axis=1
    )
    coef, *_ = np.linalg.lstsq(basis, libration[window], rcond=None)
    return math.degrees(math.hypot(coef[1], coef[2]))


def rigid_out_of_plane(sc: Scenario) -> float:
    """The rigid rod's forced out-of-plane libration in the J2 frame (deg; NaN otherwise).

    Linearized about the local vertical (Theta = phi = 0, the rod's length constant), the
    Z component of the frame's equations (docs/model.md 4.17) for a point on the rod is
    phi'' + (S_XX - S_ZZ) phi = S_XZ - omega'_X Theta - 2 omega_X Theta' (omega_Y = 0 in the
    orbital frame), with S_XX - S_ZZ = 4 n^2 to O(J2): the free out-of-plane libration at
    2 n. The J2 frame gives, to first order in J2 (u the argument of latitude, c = J2 (R_E/a)^2):
    omega_X = R a_W / h = -(3/2) c n sin(2i) sin u from the J2 acceleration across the plane,
    and S_XZ = G_XZ - omega_X omega_Z with G_XZ = 6 c n^2 sin(2i) sin u (the J2 potential's
    mixed second derivative), so S_XZ = (15/2) c n^2 sin(2i) sin u, at the orbit frequency.
    About the vertical (Theta = 0) the forced response is
    phi = S_XZ / (4 n^2 - n^2) = (5/2) c sin(2i) sin u; started in the plane at rest at
    u = 0 the free libration at 2 n joins it, phi = (5/2) c sin(2i) (sin u - sin(2u)/2), peak
    1.30 times the forced amplitude."""
    if sc.orbit.gravity != "j2":
        return math.nan
    c = EARTH_J2 * (EARTH_RADIUS / sc.orbit.semi_major_axis) ** 2
    return math.degrees(2.5 * c * abs(math.sin(2 * math.radians(sc.orbit.inclination_deg))))


def j2_rest_shift(sc: Scenario) -> float:
    """The J2 frame's first-order shift (m) of the law's rest length from the circle's (NaN
    outside the J2 frame; p = 0).

    The tension follows the radial coefficient S_XX of the reel equation, but the law's Q_e
    is that of a circle at the frame rate omega_Z (radial coefficient 3 omega_Z^2). To first
    order in c = J2 (R_E/a)^2 (:func:`rigid_out_of_plane`: G_XX = 2 mu/R^3 + 6 c n^2
    (1 - 3 sin^2 i sin^2 u), and the radial balance of the near-circular orbit
    omega_Z^2 = mu/R^3 + (3/2) c n^2 (1 - 3 sin^2 i sin^2 u) + R''/R),
    S_XX - 3 omega_Z^2 = 3 c n^2 (1 - 3 sin^2 i sin^2 u) - 2 R''/R, whose orbit mean is
    3 c n^2 (1 - (3/2) sin^2 i): the reel force exceeds Q_e by that fraction of it, and the
    rest condition of section 2 (l - l_m = (a3/a2) (T_O - T_e) L / (E_T A_T)) moves the rest by
    (a3/a2) c (1 - (3/2) sin^2 i) Q_e(l_m) L / (E_T A_T)."""
    if sc.orbit.gravity != "j2" or sc.control.p != 0.0:
        return math.nan
    sy, c = sc.system, sc.control
    lm = float(c.target_length)
    j2 = EARTH_J2 * (EARTH_RADIUS / sc.orbit.semi_major_axis) ** 2
    share = j2 * (1 - 1.5 * math.sin(math.radians(sc.orbit.inclination_deg)) ** 2)
    q_e = float(equilibrium_reel_force(sc, np.array([lm]), np.array([sy.orbit_rate]))[0])
    ea = sy.youngs_modulus * sy.cross_section
    return c.a3 / c.a2 * share * q_e / ea * sy.scaling.length


def forced_out_of_plane(
    sc: Scenario, time: np.ndarray, out_of_plane: np.ndarray, window: np.ndarray
) -> float:
    """Amplitude (deg) of the out-of-plane libration's component at the orbit frequency over
    ``window`` in the J2 frame (a least-squares fit of mean + sin u + cos u + the free
    libration at 2 n, u the frame's in-plane turn), NaN otherwise; against
    :func:`rigid_out_of_plane`."""
    if sc.orbit.gravity != "j2":
        return math.nan
    turn = j2_frame(sc, time)["mean_anomaly"][window]
    free = 2.0 * sc.system.orbit_rate * time[window]
    basis = np.stack(
        [np.ones_like(turn), np.sin(turn), np.cos(turn), np.sin(free), np.cos(free)], axis=1
    )
    coef, *_ = np.linalg.lstsq(basis, out_of_plane[window], rcond=None)
    return math.degrees(math.hypot(coef[1], coef[2]))


# ------------------------------------------------------------------------------ metrics


def study_metrics(path: Path, window: float) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The study's numbers of one results file (and the series its figures need)."""
    with open_results(path) as ds:
        ds.load()
        base = comparison_metrics(ds, window)
        sc = build_scenario(tomllib.loads(str(ds.attrs["scenario_toml"])))
        t = np.asarray(ds["time"].values, dtype=float)
        s = {
            str(k): np.asarray(ds[k].values, dtype=float)
            for k in ds.data_vars
            if ds[k].dims == ("time",)
        }
        status = str(ds.attrs.get("status", ""))
    late = t >= t[-1] - min(window, t[-1] - t[0])
    final_length = float(np.mean(s["length"][late]))
    target = float(sc.control.target_length)
    lib = np.degrees(s["libration"])
    # energy balance (docs/model.md 2.7, 4.14, 4.16)
    h = s["modified_hamiltonian"]
    balance = h - h[0] + s["reel_work"] - s["energy_inflow"] - s["force_work"] - s["frame_work"]
    # the mission function: Eq. (16) as stated and with the perturbations' term
    m, dis = s["mission_function"], s["mission_dissipation"]
    pert = mission_perturbation(sc, t, s)
    scale = abs(dis[-1])
    rise = float(np.max(m - np.minimum.accumulate(m)))
    # the rest condition, with the law's equilibrium force along the run (nu'(t) on an ellipse)
    l_rest, l_balance = law_balance(sc, t, s, late)
    v = s["v_probe"][late]
    row: dict[str, Any] = {
        "status": status,
        "time_to_target_h": base["time_to_target_s"] / HOUR,
        "settle_own_h": settle_time(t, s["length"], final_length, SETTLE_TOLERANCE) / HOUR,
        "final_length_km": final_length / 1e3,
        "final_offset_pct": 100 * (final_length - target) / target,
        "rest_length_km": l_rest / 1e3,
        "balance_length_km": l_balance / 1e3,
        "final_length_range_m": float(np.ptp(s["length"][late])),
        "peak_libration_deg": base["peak_libration_deg"],
        "peak_out_of_plane_deg": base["peak_libration_out_of_plane_deg"],
        "out_of_plane_orbit_deg": forced_out_of_plane(
            sc, t, s.get("libration_out_of_plane", np.zeros_like(t)), late
        ),
        "rigid_out_of_plane_deg": rigid_out_of_plane(sc),
        "j2_rest_shift_m": j2_rest_shift(sc),
        "final_angle_deg": float(np.mean(lib[late])),
        "static_angle_deg": static_angle(sc, final_length),
        "forced_libration_deg": forced_libration(sc, t, s["libration"], late),
        "rigid_forced_deg": math.degrees(sc.orbit.eccentricity)
        if sc.orbit.eccentricity
        else math.nan,
        "residual_abs_v_m": base["residual_abs_v_probe_m"],
        "mean_v_m": float(np.mean(v)),
        "vibration_v_m": float(np.mean(np.abs(v - np.mean(v)))),
        "peak_abs_v_m": base["peak_abs_v_probe_m"],
        "torque_max_Nm": base["torque_max_Nm"],
        "min_tension_N": base["min_tension_N"],
        "perturbation_work_J": float(s["force_work"][-1] + s["frame_work"][-1]),
        "energy_closure": float(np.max(np.abs(balance)) / np.max(np.abs(h - h[0]))),
        "eq16_stated": float(np.max(np.abs(m - m[0] + dis)) / scale),
        "eq16_modified": float(np.max(np.abs(m - m[0] + dis - pert)) / scale),
        "perturbation_share": float(pert[-1] / scale),
        "mission_rise": rise / float(m[0]),
        "mission_end": float(m[-1] / m[0]),
        "window_h": float(t[-1] - t[late][0]) / HOUR,
    }
    series = {"time": t, "length": s["length"], "libration": lib, "departure": m - m[0] + dis}
    series["perturbation"] = pert
    series["target"] = np.full_like(t, target)
    series["dissipation"] = np.asarray(scale)
    series["eccentric"] = np.asarray(sc.orbit.eccentricity > 0.0 or sc.orbit.gravity == "j2")
    series["out_of_plane"] = np.degrees(s.get("libration_out_of_plane", np.zeros_like(t)))
    return row, series


#: the study table's columns: (csv name, Markdown header)
COLUMNS: tuple[tuple[str, str], ...] = (
    ("label", "run"),
    ("status", "status"),
    ("time_to_target_h", "to 0.2 % of target [h]"),
    ("settle_own_h", "settled to 0.2 % of own final length [h]"),
    ("final_length_km", "final length [km]"),
    ("final_offset_pct", "off target [%]"),
    ("rest_length_km", "rest condition [km]"),
    ("balance_length_km", "law balance over the window [km]"),
    ("final_length_range_m", "length range over the window [m]"),
    ("peak_libration_deg", "peak libration [deg]"),
    ("peak_out_of_plane_deg", "peak out-of-plane [deg]"),
    ("out_of_plane_orbit_deg", "out-of-plane at orbit frequency [deg]"),
    ("rigid_out_of_plane_deg", "rigid rod, J2 out-of-plane [deg]"),
    ("j2_rest_shift_m", "J2 rest shift, first order [m]"),
    ("final_angle_deg", "final angle [deg]"),
    ("static_angle_deg", "static tilt, rigid [deg]"),
    ("forced_libration_deg", "libration at orbit frequency [deg]"),
    ("rigid_forced_deg", "rigid rod, e sin M [deg]"),
    ("residual_abs_v_m", "residual mean abs(v) [m]"),
    ("mean_v_m", "mean v (static bow) [m]"),
    ("vibration_v_m", "mean abs(v - mean v) [m]"),
    ("torque_max_Nm", "peak torque [N m]"),
    ("min_tension_N", "min tension [N]"),
    ("perturbation_work_J", "perturbation work [J]"),
    ("energy_closure", "energy balance residual [rel]"),
    ("eq16_stated", "Eq. (16) as stated [rel]"),
    ("eq16_modified", "Eq. (16) modified [rel]"),
    ("perturbation_share", "perturbation term / int k l'^2"),
    ("mission_rise", "largest rise of M / M(0)"),
    ("mission_end", "M(end) / M(0)"),
)


def fmt(v: Any) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "n/a"
        if v == 0.0:
            return "0"
        if 1e-2 <= abs(v) < 1e6:
            return f"{v:.4g}"
        return f"{v:.2e}"
    return str(v)


def write_table(
    rows: list[dict[str, Any]], skipped: list[tuple[str, str]], out: Path, spec: CompareSpec
) -> None:
    names = [c for c, _ in COLUMNS]
    with (out / "perturbations.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for r in rows:
            w.writerow([r.get(c, math.nan) for c in names])
        for label, reason in skipped:
            w.writerow([label, f"skipped: {reason}", *[math.nan] * (len(names) - 2)])
    lines = [
        "# The paper's deployment under orbital perturbations",
        "",
        f"Shared overrides: {', '.join(f'`{o}`' for o in spec.overrides)}; final values over "
        f"the last {spec.window / HOUR:g} h. Relative residuals: the energy balance against the "
        "largest |H_hat(t) - H_hat(0)|; Eq. (16) against int k l'^2 dt at the end.",
        "",
        "| " + " | ".join(h for _, h in COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    for r in rows:
        lines.append("| " + " | ".join(fmt(r.get(c, math.nan)) for c in names) + " |")
    lines.append("")
    for label, reason in skipped:
        lines.append(f"* {label}: skipped, the scenario is refused: {reason}")
    (out / "perturbations.md").write_text("\n".join(lines) + "\n")


def plot(series: dict[str, dict[str, np.ndarray]], out: Path, window: float) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for i, (label, s) in enumerate(series.items()):
        ax = axes[1] if s["eccentric"] else axes[0]
        color = f"C{i % 10}"
        scale = 100.0 / s["dissipation"]
        ax.plot(s["time"] / HOUR, s["departure"] * scale, color=color, lw=1.4, label=label)
        ax.plot(s["time"] / HOUR, s["perturbation"] * scale, color="k", lw=0.7, ls="--")
    axes[0].set_title("circular orbit, with a force", fontsize=10)
    axes[1].set_title("eccentric orbit, J2 frame", fontsize=10)
    axes[0].set_ylabel("M(t) - M(0) + int k l'^2 dt  [% of int k l'^2 dt at the end]")
    for ax in axes:
        ax.set_xlabel("time [h]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        "Eq. (16) under perturbations: the departure from it (colour) and the perturbations' "
        "term (black dashed)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(out / "eq16.png", dpi=110)
    plt.close(fig)
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(9, 9.5), sharex=True)
    for i, (label, s) in enumerate(series.items()):
        late = s["time"] >= s["time"][-1] - 2 * window
        th = s["time"][late] / HOUR
        ax1.plot(
            th, (s["length"][late] - s["target"][late]) / 1e3, color=f"C{i % 10}", lw=1, label=label
        )
        ax2.plot(th, s["libration"][late], color=f"C{i % 10}", lw=1)
        if np.any(s["out_of_plane"] != 0.0):
            ax3.plot(th, s["out_of_plane"][late], color=f"C{i % 10}", lw=1, label=label)
    ax1.set_ylabel("l - l_m [km]")
    ax2.set_ylabel("in-plane libration [deg]")
    ax3.set_ylabel("out-of-plane libration [deg]")
    ax3.set_xlabel("time [h]")
    ax1.set_title("Where the law comes to rest: length and angle over the last hours", fontsize=10)
    if ax3.get_legend_handles_labels()[0]:
        ax3.legend(fontsize=7)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "final_state.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--comparison", type=Path, default=COMPARISON, help="compare TOML")
    parser.add_argument("--dx", type=float, default=1000.0, help="node spacing, m")
    parser.add_argument("--hours", type=float, default=20.0, help="simulated time, h")
    parser.add_argument("--window", type=float, default=5.0, help="final window, h")
    parser.add_argument("--set", action="append", default=[], help="extra shared override")
    parser.add_argument("--full", action="store_true", help="dx = 250 m (the paper's mesh)")
    parser.add_argument("--replot", action="store_true", help="analyse existing files only")
    parser.add_argument("--out", type=Path, default=Path("out/perturbations"), help="folder")
    args = parser.parse_args(argv)
    if args.full:
        args.dx = 250.0
    args.out.mkdir(parents=True, exist_ok=True)
    spec, skipped = study_spec(args)
    for label, reason in skipped:
        print(f"skipped[{label}]: {reason}")
    if not args.replot:
        compare(spec, args.out, progress=print)
    else:  # the comparison's overlaid figures from the existing files
        from tetherdyn.plotting_compare import plot_comparison

        files = [(r.label, args.out / RUNS_DIR / f"{slugify(r.label)}.nc") for r in spec.runs]
        plot_comparison([(label, open_results(f)) for label, f in files], args.out, spec.scenario)
    rows, series = [], {}
    for run in spec.runs:
        path = args.out / RUNS_DIR / f"{slugify(run.label)}.nc"
        row, s = study_metrics(path, spec.window)
        rows.append({"label": run.label, **row})
        series[run.label] = s
        for key, value in row.items():
            print(f"{key}[{run.label}] = {fmt(value)}")
    write_table(rows, skipped, args.out, spec)
    plot(series, args.out, spec.window)
    print(f"table: {args.out / 'perturbations.md'}, {args.out / 'perturbations.csv'}")


if __name__ == "__main__":
    main()
