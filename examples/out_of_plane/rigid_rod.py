"""The rigid rod under a prescribed length l(t): the analytic limits of the out-of-plane study.

The tether as a rigid straight rod of line density rho_T (kg/m) hinged at the reel-out point O
(X_O = d cos(alpha) on the local vertical, m) with the subsatellite m_S (kg) at its tip, on a
circular orbit at Omega (rad/s), its length l(t) (m) prescribed, the material moving outwards
along the rod at l'.  In-plane angle Theta and out-of-plane angle phi (rad) as in
docs/model_3d.md, section 3D.2.  The moment balance about O over the deployed mass (derivation:
docs/validation.md, "Out-of-plane libration under length change") is

    d/dt[I (Theta' + Omega) cos^2 phi] + 3 Omega^2 I cos^2 phi sin Theta cos Theta
        + 3 Omega^2 X_O S_1 cos phi sin Theta = 0,
    d/dt[I phi'] + I sin phi cos phi [(Theta' + Omega)^2 + 3 Omega^2 cos^2 Theta]
        + 3 Omega^2 X_O S_1 sin phi cos Theta = 0,

with I = m_S l^2 + rho_T l^3 / 3 (kg m^2), S_1 = m_S l + rho_T l^2 / 2 (kg m) and
dI/dt = 2 l' S_1: the fixed-length Euler-Lagrange equations of (3D.49) with I(t), S_1(t)
inside the time derivative.  Linear in phi at Theta = Theta' = 0 this is (3D.52)-(3D.53),
phi'' + (I'/I) phi' + Omega^2 (4 + 3 kappa) phi = 0, kappa = X_O S_1 / I, whose adiabatic
invariant gives the amplitude law phi_amp ~ (I omega_phi)^(-1/2) (3D.56).

Helpers, all SI: :class:`Rod` (the parameters, from a results file's attributes),
:func:`accelerations` (the two equations solved for Theta'', phi''),
:func:`integrate` (the nonlinear rod with scipy's ``solve_ivp`` for l(t), l'(t) given as
recorded series), :func:`adiabatic_amplitude` (3D.56) and :func:`envelope` (the peaks of
abs(phi) per half period).
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline


@dataclass(frozen=True)
class Rod:
    """Rigid rod plus tip mass: m_S (kg), rho_T (kg/m), X_O (m), Omega (rad/s)."""

    subsatellite_mass: float
    linear_density: float
    reel_out_x: float
    orbit_rate: float

    @classmethod
    def from_attrs(cls, attrs: dict[str, Any]) -> Rod:
        """The rod of a tetherdyn results file (its ``param.system.*`` attributes)."""
        return cls(
            subsatellite_mass=float(attrs["param.system.subsatellite_mass"]),
            linear_density=float(attrs["param.system.linear_density"]),
            reel_out_x=float(attrs["param.system.drum_offset"])
            * math.cos(float(attrs["param.system.drum_angle"])),
            orbit_rate=float(attrs["param.system.orbit_rate"]),
        )

    def inertia(self, length: Any) -> Any:
        """I = m_S l^2 + rho_T l^3 / 3 about O (kg m^2), Eq. (3D.48)."""
        return self.subsatellite_mass * length**2 + self.linear_density * length**3 / 3

    def first_moment(self, length: Any) -> Any:
        """S_1 = m_S l + rho_T l^2 / 2 about O (kg m), Eq. (3D.48)."""
        return self.subsatellite_mass * length + self.linear_density * length**2 / 2

    def frequency(self, length: Any) -> Any:
        """Small out-of-plane libration frequency Omega sqrt(4 + 3 kappa) (rad/s), Eq. (3D.50)."""
        kappa = self.reel_out_x * self.first_moment(length) / self.inertia(length)
        return self.orbit_rate * np.sqrt(4.0 + 3.0 * kappa)

    def amplitude_exponent(self, length: float) -> float:
        """d ln phi_amp / d ln l at fixed omega: -(1 + rho_T l / 2 m_S) / (1 + rho_T l / 3 m_S).

        -1 for a massless tether (the dumbbell), -3/2 for a tether without a tip mass.
        """
        q = self.linear_density * length / self.subsatellite_mass
        return -(1 + q / 2) / (1 + q / 3)


def adiabatic_amplitude(rod: Rod, amplitude0: float, length0: float, length: Any) -> Any:
    """phi_amp(l) = phi_amp(l0) [I(l0) omega(l0) / (I(l) omega(l))]^(1/2), Eq. (3D.56) (rad)."""
    return amplitude0 * np.sqrt(
        rod.inertia(length0)
        * rod.frequency(length0)
        / (rod.inertia(length) * rod.frequency(length))
    )


def accelerations(
    rod: Rod,
    length: float,
    length_rate: float,
    theta: float,
    theta_rate: float,
    phi: float,
    phi_rate: float,
) -> tuple[float, float]:
    """(Theta'', phi'') (rad/s^2) of the rod at length l (m), l' (m/s), the angles and rates.

    The two moment equations of the module docstring solved for the second derivatives, with
    I'/I = 2 l' S_1 / I and kappa = X_O S_1 / I.
    """
    om = rod.orbit_rate
    inertia = rod.inertia(length)
    first = rod.first_moment(length)
    growth = 2.0 * length_rate * first / inertia  # I'/I
    kappa = rod.reel_out_x * first / inertia
    s, c = math.sin(phi), math.cos(phi)
    w = theta_rate + om
    thdd = (
        -growth * w
        + 2.0 * w * phi_rate * s / c
        - 3.0 * om**2 * math.sin(theta) * math.cos(theta)
        - 3.0 * om**2 * kappa * math.sin(theta) / c
    )
    phdd = (
        -growth * phi_rate
        - s * c * (w**2 + 3.0 * om**2 * math.cos(theta) ** 2)
        - 3.0 * om**2 * kappa * s * math.cos(theta)
    )
    return thdd, phdd


class _Spline:
    """A cubic spline through (x, y), evaluated at a scalar in pure Python (fast in the ODE)."""

    def __init__(self, x: np.ndarray, y: np.ndarray) -> None:
        spline = CubicSpline(x, y)
        self.x = [float(v) for v in x]
        self.coefficients = spline.c.T.tolist()

    def __call__(self, t: float) -> float:
        i = min(max(bisect.bisect_right(self.x, t) - 1, 0), len(self.coefficients) - 1)
        d = t - self.x[i]
        a, b, c, e = self.coefficients[i]
        return ((a * d + b) * d + c) * d + e


def integrate(
    rod: Rod,
    time: np.ndarray,
    length: np.ndarray,
    length_rate: np.ndarray,
    initial: tuple[float, float, float, float],
    *,
    theta: np.ndarray | None = None,
    theta_rate: np.ndarray | None = None,
    rtol: float = 1e-10,
) -> dict[str, np.ndarray]:
    """The nonlinear rod through the recorded l(t), l'(t) (m, m/s at ``time``, s).

    ``initial`` is (Theta, Theta', phi, phi') at ``time[0]`` (rad, rad/s).  With ``theta``
    and ``theta_rate`` given (recorded series, rad and rad/s) the in-plane angle is not
    integrated but taken from them: the out-of-plane equation driven by the actual in-plane
    motion.  l and l' are cubic splines through the records.  Returns the series
    ``libration``, ``libration_rate``, ``libration_out_of_plane``,
    ``libration_out_of_plane_rate`` at ``time``.
    """
    l_of = _Spline(time, length)
    ld_of = _Spline(time, length_rate)
    th_of = _Spline(time, theta) if theta is not None else None
    thd_of = _Spline(time, theta_rate) if theta_rate is not None else None

    def rhs(t: float, y: np.ndarray) -> list[float]:
        th, thd, ph, phd = y
        if th_of is not None and thd_of is not None:
            th, thd = th_of(t), thd_of(t)
        thdd, phdd = accelerations(rod, l_of(t), ld_of(t), th, thd, ph, phd)
        return [thd, thdd, phd, phdd]

    sol = solve_ivp(
        rhs,
        (float(time[0]), float(time[-1])),
        list(initial),
        method="DOP853",
        t_eval=time,
        rtol=rtol,
        atol=rtol * 1e-3,
    )
    if not sol.success:
        raise RuntimeError(f"rigid rod: {sol.message}")
    th, thd, ph, phd = sol.y
    if theta is not None and theta_rate is not None:
        th, thd = np.asarray(theta, float), np.asarray(theta_rate, float)
    return {
        "libration": th,
        "libration_rate": thd,
        "libration_out_of_plane": ph,
        "libration_out_of_plane_rate": phd,
    }


def envelope(time: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The peaks of abs(angle) per half period: one (time, peak) between zero crossings.

    The first and last pieces (cut by the start and end of the record) are kept: the start
    is a turning point for a run started at rest in phi.
    """
    sign = np.signbit(angle)
    cuts = np.nonzero(sign[1:] != sign[:-1])[0] + 1
    edges = np.concatenate(([0], cuts, [len(angle)]))
    times, peaks = [], []
    for a, b in itertools.pairwise(edges):
        if b - a < 2:
            continue
        k = a + int(np.argmax(np.abs(angle[a:b])))
        times.append(time[k])
        peaks.append(abs(angle[k]))
    return np.asarray(times), np.asarray(peaks)


def mission_function_damping(
    rod: Rod,
    length: float,
    *,
    a1: float,
    a2: float,
    a3: float,
    p: float,
    k: float,
    axial_stiffness: float,
    tether_length: float,
) -> dict[str, float]:
    """The mission-function law's damping of a small out-of-plane swing at its target length.

    The rod at l = l_m (m) swinging as phi = A cos(omega t): the tension at O beats at
    nu = 2 omega, the law (Eqs. 14-15, linearised about the mission state) answers with a reel
    rate l' at nu, which drives the in-plane angle at nu; averaged over a period, the energy
    balance (3D.55) with the in-plane stiffness term of (V.3) gives dA/dt = -c A^3 / 2
    (derivation: docs/validation.md, "Out-of-plane libration under length change").
    ``axial_stiffness`` is E_T A_T (N), ``tether_length`` the total length L (m) of the law's
    scaling (time L / c, c = (E_T A_T / rho_T)^(1/2)); a1, a2, a3, p, k the law's weights.

    Returns c (``c``, 1/(rad^2 s); ``c_deg2_per_h``, 1/(deg^2 h)), its reel-rate and in-plane
    parts (same units, ``reel_deg2_per_h``, ``in_plane_deg2_per_h``), and per A^2 (rad^-2) the
    amplitudes of the tension beat relative to the mean tension 3 S_1 Omega^2
    (``tension_beat``) and of the reel rate (``rate_beat``, m/s).
    """
    om = rod.orbit_rate
    inertia, first = rod.inertia(length), rod.first_moment(length)
    mass = rod.subsatellite_mass + rod.linear_density * length
    omega = float(rod.frequency(length))
    nu = 2.0 * omega
    wave_speed = math.sqrt(axial_stiffness / rod.linear_density)
    t_scale = tether_length / wave_speed
    stiffness = a2 / a1 * (length / tether_length) ** p  # the artificial potential's, Eq. (10)
    # the law: l' = gain * (tension beat at O), from l'' + (k/a1) l' + ... = (a3/a1) d(eps)
    gain = (a3 / a1) * wave_speed / axial_stiffness
    gain /= k / a1 + 1j * (nu * t_scale - stiffness / (nu * t_scale))
    # phasors per A^2 (of cos(nu t)); phi^2 = (1 + cos nu t) / 2, phi'^2 = omega^2 (1 - cos nu t) / 2
    geometric = -first * (omega**2 / 2 + 2 * om**2)  # S_1 [phi'^2 + Omega^2 (3 - 4 phi^2)]
    # Theta'' + 3 Omega^2 Theta = -2 (S_1 / I) Omega l' + Omega (phi^2)'; Theta' = i nu Theta
    theta_per_rate = 1j * nu / (3 * om**2 - nu**2)
    theta_rate_swing = theta_per_rate * 1j * nu * om / 2
    theta_rate_reel = theta_per_rate * (-2 * first / inertia * om)
    # tension at O: geometric + 2 Omega S_1 Theta' - m l''
    rate = gain * (geometric + 2 * om * first * theta_rate_swing)
    rate /= 1 - gain * (2 * om * first * theta_rate_reel - 1j * nu * mass)
    theta_rate = theta_rate_swing + theta_rate_reel * rate
    tension = geometric + 2 * om * first * theta_rate - 1j * nu * mass * rate
    # <dE/dt> = S_1 omega^2 A^4 Re(rate) / 2 - I Omega omega A^4 Im(theta_rate) / 2 and
    # dA/dt = <dE/dt> / (I omega^2 A) = -c A^3 / 2
    reel = -first * rate.real / inertia
    in_plane = om * theta_rate.imag / omega
    per_h = 3600.0 * (math.pi / 180.0) ** 2
    return {
        "c": reel + in_plane,
        "c_deg2_per_h": (reel + in_plane) * per_h,
        "reel_deg2_per_h": reel * per_h,
        "in_plane_deg2_per_h": in_plane * per_h,
        "tension_beat": abs(tension) / (3 * first * om**2),
        "rate_beat": abs(rate),
    }
