"""A proportional-derivative length law through the drum torque.

The reel is driven by a motor whose input is the drum torque Tr (Eq. 2a), so the law
commands a torque: it cancels the reel force and the wound tether's gravity term of
Eq. (2a) and adds a spring ``k_p`` and a damper ``k_d`` on the length error,

    Tr = r_D [q - G(l) + m_r (k_p (l - l_t) + k_d l')],

so that, with the torque within ``control.torque_limit``, the reel obeys the linear ODE
``l'' = -k_p (l - l_t) - k_d l'`` whatever the tether does (``q`` the reel force -dE/dl,
``m_r = m_D/2 + 1 - l`` the reel mass; dimensionless in the kernels).  Critically damped at
``k_d = 2 sqrt(k_p)``: ``l - l_t = (e_0 + (l'_0 + w e_0) t) exp(-w t)``, ``w = sqrt(k_p)``.
(A kinematic reel, l' prescribed, needs no derivative term: there a D term on the length
error only rescales the P gain, ``l' = -k_p/(1 + k_d) (l - l_t)``.)  The worked example of
docs/extending.md: this module and its ``register`` line in :mod:`tetherdyn.control.laws`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from numba import njit
from pydantic import Field

from ..parameters import Length, Real, Scaling
from ..physics import reel
from .base import ControlLaw, LawSettings, check_length

KP = len(reel.CONTROL)  # k_p (dimensionless, per time unit squared)
KD = len(reel.CONTROL) + 1  # k_d (dimensionless, per time unit)
TARGET = len(reel.CONTROL) + 2  # l_t (dimensionless)


class PDTorqueSettings(LawSettings):
    """A PD length law through the drum torque: l'' = -k_p (l - l_t) - k_d l'."""

    law: Literal["pd_torque"] = Field("pd_torque", description="Control law")
    target_length: Length = Field(
        gt=0,
        allow_inf_nan=False,
        description="Target length l_t",
        json_schema_extra={"unit": "m"},
    )
    k_p: Real = Field(
        gt=0,
        allow_inf_nan=False,
        description="Proportional gain k_p of l'' = -k_p (l - l_t) - k_d l'",
        json_schema_extra={"unit": "1/s^2"},
    )
    k_d: Real = Field(
        ge=0,
        allow_inf_nan=False,
        description="Derivative gain k_d of l'' = -k_p (l - l_t) - k_d l' (2 sqrt(k_p): critical)",
        json_schema_extra={"unit": "1/s"},
    )

    @property
    def goal_length(self) -> float | None:
        return self.target_length

    def check(self, *, initial_rate: float, dx: float, tether_length: float) -> None:
        check_length("control.target_length", self.target_length, dx, tether_length)

    def linear_length_equation(self) -> tuple[float, float, float, float, str]:
        """l'' = -k_p dl - k_d l' exactly (the torque cancels the reel force and the wound
        tether's weight, so no tension and no libration term enters)."""
        return (
            1.0,
            float(self.k_d),
            float(self.k_p),
            0.0,
            "l'' = -k_p dl - k_d l' (the torque cancels the reel force)",
        )


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def pd_torque(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """Tr = r_D (q - G + m_r (k_p (l - l_t) + k_d l')) (dimensionless)."""
    pull = c[KP] * (length - c[TARGET]) + c[KD] * rate
    return r_d * (reel_force - gravity + mass * pull)


@dataclass(frozen=True)
class PDTorque(ControlLaw):
    """PD length law through the drum torque; the reel obeys Eq. (2a)."""

    k_p: float = 0.0
    k_d: float = 0.0
    target_length: float = 0.0

    name = "pd_torque"
    Settings = PDTorqueSettings
    kinematic = False
    torque_function = staticmethod(pd_torque)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> PDTorque:
        s: PDTorqueSettings = settings
        t = scaling.time
        return cls(
            k_p=s.k_p * t * t,
            k_d=s.k_d * t,
            target_length=scaling.to_dimensionless(s.target_length, "length"),
        )

    def _fill(self, c):
        c[KP] = self.k_p
        c[KD] = self.k_d
        c[TARGET] = self.target_length
