"""The mission-function law, Eqs. (10)-(16): the paper's deployment and retrieval control.

Mission function, Eq. (10), dimensionless::

    M = (a1/2) l'^2 + (a2/2) l^p (l - l_m)^2 + a3 [H_hat - H_hat_e(l)]

positive definite, zero only at the mission state l = l_m at rest in equilibrium,
Eq. (12).  Substituting the reel equation (2a) into dM/dt, Eq. (13), and choosing the
free part of the torque as Eq. (15) gives the drum torque, Eq. (14)::

    Tr/r_D = (k/a1) l' m_r - g_r + eps_{L-l}
             + m_r {(a2/a1) l^(p-1) (l - l_m) [(p/2)(l - l_m) + l]
                    + (a3/a1) (l'^2/2 - eps_{L-l} + eps_{e,L-l})}

with m_r = m_D/2 + 1 - l, g_r the wound tether's gravity term of Eq. (2a) and
eps_{L-l} the strain at the reel-out point, for which the steppers feed back the
discrete, work-conjugate reel force -dE/dl and its equilibrium value eps_e + eps_e^2/2
(so that the closed loop rests exactly at l = l_m).  Then dM/dt = -k l'^2, Eq. (16);
the steppers integrate k l'^2 (the series ``mission_dissipation``).  The weights a1, a2,
a3, the exponent p and the gain k are dimensionless (the paper's values: a1 = 1,
a2 = 0.002, a3 = 10, p = 0, k = 1 for the deployment; a2 = 0.001, p = -1 for the
retrieval).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from numba import njit
from pydantic import Field

from ..parameters import Length, Real, Scaling
from ..physics import reel
from .base import ControlLaw, LawSettings, check_length

A1, A2, A3, P, K, TARGET = range(len(reel.CONTROL), len(reel.CONTROL) + 6)
# the ratios a2/a1, a3/a1, k/a1 and p - 1, formed once (the same floats as in every call)
A2_A1, A3_A1, K_A1, P_1 = range(len(reel.CONTROL) + 6, len(reel.CONTROL) + 10)


class MissionFunctionSettings(LawSettings):
    """The mission-function law (Eqs. 10-16; weights dimensionless)."""

    law: Literal["mission_function"] = Field("mission_function", description="Control law")
    a1: Real = Field(
        1.0,
        gt=0,
        allow_inf_nan=False,
        description="Mission function weight a1 of l'^2, Eq. (10) (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    a2: Real = Field(
        0.002,
        gt=0,
        allow_inf_nan=False,
        description="Mission function weight a2 of the artificial potential, Eq. (10) (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    a3: Real = Field(
        10.0,
        gt=0,
        allow_inf_nan=False,
        description="Mission function weight a3 of the excess energy, Eq. (10) (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    p: Real = Field(
        0.0,
        ge=-10,
        le=10,
        allow_inf_nan=False,
        description="Exponent p of the artificial potential l^p, Eq. (10)",
        json_schema_extra={"unit": "1"},
    )
    k: Real = Field(
        1.0,
        gt=0,
        allow_inf_nan=False,
        description="Dissipation gain k of Eq. (15) (dimensionless)",
        json_schema_extra={"unit": "1"},
    )
    target_length: Length = Field(
        gt=0,
        allow_inf_nan=False,
        description="Target length l_m of the deployment or retrieval, Eq. (12)",
        json_schema_extra={"unit": "m"},
    )

    @property
    def goal_length(self) -> float | None:
        return self.target_length

    def check(self, *, initial_rate: float, dx: float, tether_length: float) -> None:
        check_length("control.target_length", self.target_length, dx, tether_length)


@njit(cache=True, inline="always")
def eq14_terms(c, length, rate, reel_force, eps_e):
    """The length- and energy-shaping terms of Eq. (14), (a2/a1) l^(p-1) (l - l_m)
    (p (l - l_m)/2 + l) + (a3/a1) (l'^2/2 - q + q_e), shared by the laws built on it
    (dimensionless, in the layout of this module's vector)."""
    lm = c[TARGET]
    p = c[P]
    shape = c[A2_A1] * length ** c[P_1] * (length - lm) * (0.5 * p * (length - lm) + length)
    energy = c[A3_A1] * (0.5 * rate * rate - reel_force + eps_e)
    return shape + energy


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def mission_function_torque(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Drum torque Tr of Eqs. (14)-(15), dimensionless (``eps_e`` the equilibrium reel force)."""
    free = c[K_A1] * rate * mass  # Eq. (15) divided by r_D
    return r_d * (
        free - gravity + reel_force + mass * eq14_terms(c, length, rate, reel_force, eps_e)
    )


@dataclass(frozen=True)
class MissionFunction(ControlLaw):
    """Mission-function law, Eqs. (14)-(15); M of Eq. (10) obeys dM/dt = -k l'^2, Eq. (16)."""

    a1: float = 1.0
    a2: float = 0.002
    a3: float = 10.0
    p: float = 0.0
    k: float = 1.0
    target_length: float = 0.5

    name = "mission_function"
    Settings = MissionFunctionSettings
    kinematic = False
    torque_function = staticmethod(mission_function_torque)
    has_mission_function = True

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> MissionFunction:
        s: MissionFunctionSettings = settings
        return cls(
            a1=s.a1,
            a2=s.a2,
            a3=s.a3,
            p=s.p,
            k=s.k,
            target_length=scaling.to_dimensionless(s.target_length, "length"),
        )

    @property
    def dissipation_gain(self) -> float:
        return self.k

    def _fill(self, c):
        c[A1], c[A2], c[A3] = self.a1, self.a2, self.a3
        c[P], c[K] = self.p, self.k
        c[TARGET] = self.target_length
        c[A2_A1], c[A3_A1], c[K_A1] = self.a2 / self.a1, self.a3 / self.a1, self.k / self.a1
        c[P_1] = self.p - 1.0

    def mission_function(self, length: float, rate: float, excess_energy: float) -> float:
        """M, Eq. (10); ``excess_energy`` = H_hat - H_hat_e(l) (all dimensionless)."""
        return (
            0.5 * self.a1 * rate**2
            + 0.5 * self.a2 * length**self.p * (length - self.target_length) ** 2
            + self.a3 * excess_energy
        )
