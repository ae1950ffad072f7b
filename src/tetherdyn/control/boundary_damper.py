"""The mission-function law with a boundary damper at the reel-out point (docs/control.md).

The paper's torque, Eqs. (14)-(15), leaves the closed-loop reel obeying (dimensionless)::

    l'' = -(k/a1) l' - (a2/a1) l^(p-1) (l - l_m) [(p/2)(l - l_m) + l]
          - (a3/a1) (l'^2/2 - (q - q_e))

so the tension fluctuation q - q_e at the reel-out point drives the reel and the reel's
rate is damped with k.  Quasi-statically (l'' small against k l') the tether feels the
boundary force ``q - q_e = (k/a3) l'``: a dashpot of coefficient ``k/a3`` (in units of
E_T A_T / c) at its end.  The transverse vibration reaches that boundary through the
large-deflection strain, Eq. (1): a standing transverse wave stretches the tether's
chord by ``s = (1/2) int v_x^2 dx``, which oscillates at twice the wave's frequency, and
the dashpot absorbs the power ``<(q - q_e) l'>``.  At the paper's gains the dashpot is
about 40 times weaker than the one that matches the tether's axial spring at that
frequency (docs/control.md), and the transverse vibration left by the retrieval decays
over tens of hours.

This law raises the dissipation gain near the target length only::

    k_eff(l) = k + k_b exp(-((l - l_m)/w)^2),     k_b = a3 c_b c / (E_T A_T)

with ``c_b`` the boundary damping coefficient (N s/m, the dashpot the tether feels) and
``w`` the width of the band around l_m where it acts.  The torque is Eq. (14) with k
replaced by k_eff; since Eq. (15) holds for any positive gain, the mission function of
Eq. (10) obeys::

    dM/dt = -k_eff(l) l'^2 = -k l'^2 - k_b exp(-((l - l_m)/w)^2) l'^2  <=  -k l'^2

(the steppers integrate only the paper's part k l'^2 into ``mission_dissipation``, so
M + mission_dissipation decreases by the damper's share).  Far from the target (the
retrieval itself) the law is the paper's; within a few ``w`` of it the boundary absorbs
the waves that reach the reel.  A band much wider than the settling error would make
the last approach creep (the artificial potential's stiffness against k_eff).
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
    A2_A1,
    A3_A1,
    K_A1,
    P_1,
    TARGET,
    MissionFunction,
    MissionFunctionSettings,
    P,
)

# after the mission-function slots: k_b / a1 and 1 / w (dimensionless)
KB_A1, INV_BAND = range(len(reel.CONTROL) + 10, len(reel.CONTROL) + 12)


class BoundaryDamperSettings(MissionFunctionSettings):
    """The mission-function law with a boundary damper near the target (Eqs. 10-16)."""

    law: Literal["boundary_damper"] = Field("boundary_damper", description="Control law")  # type: ignore[assignment]
    boundary_damping: Real = Field(
        30.0,
        ge=0,
        le=1e5,
        allow_inf_nan=False,
        description="Boundary damping c_b: the dashpot (q - q_e) = c_b l' the tether feels at the reel near the target",
        json_schema_extra={"unit": "N s/m"},
    )
    damping_band: Length = Field(
        10.0,
        gt=0,
        allow_inf_nan=False,
        description="Width w of the band exp(-((l - l_m)/w)^2) around the target where the damper acts",
        json_schema_extra={"unit": "m"},
    )


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def boundary_damper_torque(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Drum torque Tr of Eq. (14) with the gain k_eff(l) of the boundary damper (dimensionless)."""
    lm = c[TARGET]
    p = c[P]
    shape = c[A2_A1] * length ** c[P_1] * (length - lm) * (0.5 * p * (length - lm) + length)
    energy = c[A3_A1] * (0.5 * rate * rate - reel_force + eps_e)
    d = (length - lm) * c[INV_BAND]
    gain = c[K_A1] + c[KB_A1] * math.exp(-d * d)  # k_eff / a1
    return r_d * (gain * rate * mass - gravity + reel_force + mass * (shape + energy))


@dataclass(frozen=True)
class BoundaryDamper(MissionFunction):
    """Mission-function law with k_eff(l) = k + k_b exp(-((l - l_m)/w)^2): dM/dt = -k_eff l'^2."""

    boundary_gain: float = 0.0  # k_b (dimensionless)
    band: float = 1.0  # w (dimensionless)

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
        )

    def _fill(self, c):
        super()._fill(c)
        c[KB_A1] = self.boundary_gain / self.a1
        c[INV_BAND] = 1.0 / self.band
