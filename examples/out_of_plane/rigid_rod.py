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
