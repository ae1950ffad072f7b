"""The mission-function law with a tuned boundary spring and damper at the reel (docs/control.md).

The paper's torque, Eqs. (14)-(15), leaves the closed-loop reel obeying (dimensionless)::

    l'' = -(k/a1) l' - (a2/a1) l^(p-1) (l - l_m) [(p/2)(l - l_m) + l]
          - (a3/a1) (l'^2/2 - (q - q_e))

so the tension fluctuation q - q_e at the reel-out point drives the reel.  The transverse
vibration reaches that boundary through the large-deflection strain, Eq. (1): a standing
transverse wave of frequency omega shortens the tether's chord by s = (1/2) int v_x^2 dx,
which oscillates at 2 omega and, the tether being axially stiff, moves the subsatellite
(mass m_S) radially.  Near the target this law adds to the reel a spring and a damper::

    l'' = (paper's right-hand side) - (phi(l)/a1) (k_b l' + s_b (l - l_m)),
    phi(l) = exp(-((l - l_m)/w)^2),   k_b = a3 c_b c / (E_T A_T),   s_b = a3 K_b L / (E_T A_T)

Quasi-statically the tether's end then feels q - q_e = c_b l' + K_b (l - l_m) (SI): the
subsatellite rides on a spring K_b with a dashpot c_b, a longitudinal mode of frequency
sqrt(K_b / m_S).  Tuned to twice the first transverse frequency at l_m (K_b = m_S (2 omega_1)^2,
about 1 N/m at 10 km) it is driven resonantly by the stretch s (the 2:1 internal
resonance of the string) and its damper drains the transverse energy.

The torque is Eq. (14) with the extra terms in the free part of Eq. (15); the free part
enters dM/dt as -l' times itself (over m_r / a1), so with the potential of the spring the
law's mission function::

    M_b = M + (s_b w^2 / 2) (1 - exp(-((l - l_m)/w)^2))     (M of Eq. 10)

is positive definite with the same minimum and obeys::

    dM_b/dt = -k_eff(l) l'^2 = -k l'^2 - k_b phi(l) l'^2  <=  -k l'^2

(the steppers integrate the paper's share k l'^2 into ``mission_dissipation``; the series
``mission_function`` of this law is M_b).  Far from the target phi underflows to 0 and
the torque is the paper's to the last bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from numba import njit
from pydantic import Field

from ..parameters import Length, Real, Scaling
from ..physics import reel
from .mission_function import (
    K_A1,
    TARGET,
    MissionFunction,
    MissionFunctionSettings,
    eq14_terms,
)

# after the mission-function slots: k_b / a1 and 1 / w (dimensionless)
KB_A1, INV_BAND, KS_A1 = range(len(reel.CONTROL) + 10, len(reel.CONTROL) + 13)


class BoundaryDamperSettings(MissionFunctionSettings):
    """The mission-function law with a boundary spring and damper near the target (Eqs. 10-16)."""

    law: Literal["boundary_damper"] = Field("boundary_damper", description="Control law")  # type: ignore[assignment]
    boundary_damping: Real = Field(
        5.0,
        ge=0,
        le=1e5,
        allow_inf_nan=False,
        description="Boundary damping c_b: the dashpot (q - q_e) = c_b l' the tether feels at the reel near the target",
        json_schema_extra={"unit": "N s/m"},
    )
    boundary_stiffness: Real = Field(
        1.0,
        ge=0,
        le=1e3,
        allow_inf_nan=False,
        description="Boundary stiffness K_b: the spring (q - q_e) = K_b (l - l_m) the tether feels at the reel near the target",
        json_schema_extra={"unit": "N/m"},
    )
    damping_band: Length = Field(
        5.0,
        gt=0,
        allow_inf_nan=False,
        description="Width w of the band exp(-((l - l_m)/w)^2) around the target where the damper acts",
        json_schema_extra={"unit": "m"},
    )


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def boundary_damper_torque(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Drum torque Tr of Eq. (14) with the boundary damper and spring in its free part
    (dimensionless)."""
    lm = c[TARGET]
    d = (length - lm) * c[INV_BAND]
    band = math.exp(-d * d)
    gain = c[K_A1] + c[KB_A1] * band  # k_eff / a1
    hold = c[KS_A1] * band * (length - lm)
    shaped = eq14_terms(c, length, rate, reel_force, eps_e) + hold
    return r_d * (gain * rate * mass - gravity + reel_force + mass * shaped)


@dataclass(frozen=True)
class BoundaryDamper(MissionFunction):
    """Mission-function law with a boundary spring s_b and damper k_b within w of the target:
    dM_b/dt = -(k + k_b exp(-((l - l_m)/w)^2)) l'^2."""

    boundary_gain: float = 0.0  # k_b (dimensionless)
    band: float = 1.0  # w (dimensionless)
    hold_gain: float = 0.0  # s_b (dimensionless)

    name = "boundary_damper"
    Settings = BoundaryDamperSettings
    torque_function = staticmethod(boundary_damper_torque)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> BoundaryDamper:
        s: BoundaryDamperSettings = settings
        # the tether-side dashpot is k_b / a3 in units of force / velocity
        c_b = s.boundary_damping * scaling.unit("velocity") / scaling.unit("force")
        return cls(
            a1=s.a1,
            a2=s.a2,
            a3=s.a3,
            p=s.p,
            k=s.k,
            target_length=scaling.to_dimensionless(s.target_length, "length"),
            boundary_gain=s.a3 * c_b,
            band=scaling.to_dimensionless(s.damping_band, "length"),
            hold_gain=s.a3 * s.boundary_stiffness * scaling.unit("length") / scaling.unit("force"),
        )

    def mission_function(self, length: float, rate: float, excess_energy: float) -> float:
        """M_b = M + (s_b w^2 / 2) (1 - exp(-((l - l_m)/w)^2)): Eq. (10) plus the potential
        of the boundary spring (all dimensionless); dM_b/dt = -k_eff(l) l'^2."""
        d = (length - self.target_length) / self.band
        spring = 0.5 * self.hold_gain * self.band**2 * -math.expm1(-d * d)
        return super().mission_function(length, rate, excess_energy) + spring

    def _fill(self, c):
        super()._fill(c)
        c[KB_A1] = self.boundary_gain / self.a1
        c[INV_BAND] = 1.0 / self.band
        c[KS_A1] = self.hold_gain / self.a1
