"""The mission-function law with a parametric damper of the out-of-plane libration (docs/control.md).

The rigid tether (inertia I = m_S l^2 + rho_T l^3/3 about O, first moment S_1 = m_S l +
rho_T l^2/2) obeys out of the plane, linearised, (3D.52)-(3D.53)::

    phi'' + (2 l' S_1 / I) phi' + omega^2 phi = 0,      omega = Omega sqrt(4 + 3 kappa) ~ 2 Omega

so the amplitude A^2 = phi^2 + phi'^2/omega^2 changes as dA^2/dt = -(4 S_1/(I omega^2)) l' phi'^2:
a reel that pays out while the chord swings through the plane (phi'^2 large) and reels in at
the extremes removes energy.  The law observes phi and phi' (the chord's angle and rate, the
observation slots of the control vector) and adds to the mission-function reel the rate::

    r = eps l N / D,   N = phi'^2 - omega^2 phi^2,   D = phi'^2 + omega^2 (phi^2 + A_0^2)

(for phi = A cos(omega t): r = -eps l cos(2 omega t) A^2 / (A^2 + A_0^2), zero on average).
Averaged over a swing::

    A'/A = -(eps S_1 l / (2 I)) A^2 / (A^2 + A_0^2)

an exponential decay at the rate eps S_1 l/(2 I) (eps/2 for a point mass) above the floor
A_0 and the slower algebraic one below it.  The rate r is realised through the reel as a
feed-forward on the mission-function closed loop (which responds to a reel acceleration u as
M_e l'' + (k/a1) l' = u, M_e = 1 + (a3/a1)(m_S + rho_T l), the tether's inertia fed back through
the tension, docs/control.md Stability)::

    l'' = (paper's right-hand side) + u,   u = M_e r' + (k/a1) r,
    r' = eps (l' N + l (-4 omega^2 phi phi')) / D        (phi'' = -omega^2 phi along a swing)

so that l' = r + (the paper's law's own motion).  All parameters dimensionless in the law
object; the settings are SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from numba import njit
from pydantic import Field

from ..parameters import Real, Scaling
from ..physics import reel
from .mission_function import (
    A3_A1,
    K_A1,
    MissionFunction,
    MissionFunctionSettings,
    eq14_terms,
)

# after the mission-function slots: eps, omega^2, omega^2 A_0^2, (a3/a1) m_S + 1, a3/a1 (rho l)
EPS, OMEGA2, FLOOR2, FF_CONST = range(len(reel.CONTROL) + 10, len(reel.CONTROL) + 14)
OBS_PHI = reel.CONTROL.out_of_plane
OBS_PHI_RATE = reel.CONTROL.out_of_plane_rate

#: Table 1's orbit rate (rad/s): the default out-of-plane frequency is twice it
TABLE1_ORBIT_RATE = 1.18e-3


class OutOfPlaneDamperSettings(MissionFunctionSettings):
    """The mission-function law with a parametric out-of-plane libration damper (Eqs. 10-16, 3D.52)."""

    law: Literal["out_of_plane_damper"] = Field(  # type: ignore[assignment]
        "out_of_plane_damper", description="Control law"
    )
    out_of_plane_gain: Real = Field(
        2.4e-4,
        ge=0,
        le=0.01,
        allow_inf_nan=False,
        description="Relative reel-rate amplitude eps of r = eps l (phi'^2 - omega^2 phi^2)/D "
        "(A'/A = -eps S_1 l/(2 I) above the floor)",
        json_schema_extra={"unit": "1/s"},
    )
    out_of_plane_frequency: Real = Field(
        2.0 * TABLE1_ORBIT_RATE,
        gt=0,
        le=1.0,
        allow_inf_nan=False,
        description="Out-of-plane libration frequency omega the law assumes (2 Omega; Table 1's orbit)",
        json_schema_extra={"unit": "rad/s"},
    )
    amplitude_floor_deg: Real = Field(
        1.0,
        gt=0,
        le=90,
        allow_inf_nan=False,
        description="Amplitude A_0 below which the damper fades (D = phi'^2 + omega^2 (phi^2 + A_0^2))",
        json_schema_extra={"unit": "deg"},
    )
    subsatellite_mass: Real = Field(
        500.0,
        gt=0,
        allow_inf_nan=False,
        description="Subsatellite mass m_S of the feed-forward M_e = 1 + (a3/a1)(m_S + rho_T l) (Table 1's)",
        json_schema_extra={"unit": "kg"},
    )


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def out_of_plane_damper_torque(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Drum torque Tr of Eq. (14) plus the feed-forward of the out-of-plane damping rate
    (dimensionless; phi, phi' from the observation slots)."""
    free = c[K_A1] * rate * mass
    phi = c[OBS_PHI]
    phi_r = c[OBS_PHI_RATE]
    w2 = c[OMEGA2]
    num = phi_r * phi_r - w2 * phi * phi
    den = phi_r * phi_r + w2 * phi * phi + c[FLOOR2]
    r = c[EPS] * length * num / den
    r_dot = c[EPS] * (rate * num - 4.0 * w2 * length * phi * phi_r) / den
    m_e = c[FF_CONST] + c[A3_A1] * length  # 1 + (a3/a1)(m_S + l), tether line density 1
    u = m_e * r_dot + c[K_A1] * r
    shaped = eq14_terms(c, length, rate, reel_force, eps_e) - u
    return r_d * (free - gravity + reel_force + mass * shaped)


@dataclass(frozen=True)
class OutOfPlaneDamper(MissionFunction):
    """Mission-function law plus the reel rate r = eps l (phi'^2 - omega^2 phi^2)/D that damps
    the out-of-plane libration: A'/A = -(eps S_1 l/(2 I)) A^2/(A^2 + A_0^2) on average."""

    gain: float = 0.0  # eps (dimensionless rate)
    frequency: float = 1.0  # omega (dimensionless)
    floor: float = math.radians(1.0)  # A_0 (rad)
    subsatellite_mass: float = 1.0  # m_S (dimensionless)

    name = "out_of_plane_damper"
    Settings = OutOfPlaneDamperSettings
    torque_function = staticmethod(out_of_plane_damper_torque)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> OutOfPlaneDamper:
        s: OutOfPlaneDamperSettings = settings
        return cls(
            a1=s.a1,
            a2=s.a2,
            a3=s.a3,
            p=s.p,
            k=s.k,
            target_length=scaling.to_dimensionless(s.target_length, "length"),
            gain=scaling.to_dimensionless(s.out_of_plane_gain, "rate"),
            frequency=scaling.to_dimensionless(s.out_of_plane_frequency, "rate"),
            floor=math.radians(s.amplitude_floor_deg),
            subsatellite_mass=scaling.to_dimensionless(s.subsatellite_mass, "mass"),
        )

    def _fill(self, c):
        super()._fill(c)
        c[reel.CONTROL.observes] = 1.0
        c[EPS] = self.gain
        c[OMEGA2] = self.frequency**2
        c[FLOOR2] = self.frequency**2 * self.floor**2
        c[FF_CONST] = 1.0 + self.a3 / self.a1 * self.subsatellite_mass


def averaged_decay_rate(
    gain: float,
    amplitude: float,
    floor: float,
    length: float,
    subsatellite_mass: float,
    density: float,
) -> float:
    """A'/A (1/s) of the averaged rod model under the damper: -(eps S_1 l/(2 I)) A^2/(A^2 + A_0^2).

    ``gain`` eps (1/s), ``amplitude`` A and ``floor`` A_0 (rad), ``length`` l (m),
    ``subsatellite_mass`` m_S (kg), ``density`` rho_T (kg/m); I = m_S l^2 + rho_T l^3/3,
    S_1 = m_S l + rho_T l^2/2 (3D.48).
    """
    inertia = subsatellite_mass * length**2 + density * length**3 / 3.0
    first = subsatellite_mass * length + density * length**2 / 2.0
    return -gain * first * length / (2.0 * inertia) * amplitude**2 / (amplitude**2 + floor**2)
