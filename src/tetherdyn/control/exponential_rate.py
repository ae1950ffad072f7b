"""The exponential (Kissel-type) length-rate law: l' = +c Omega l (deployment) or
l' = -c Omega l (retrieval), until the target length, then the reel is held.

Kissel's deployment law prescribes the reel rate proportional to the deployed length,
so that l(t) = l0 exp(c Omega t); the retrieval is its mirror, l(t) = l0 exp(-c Omega t)
(Modi & Misra, "On the deployment dynamics of tether connected two-body systems",
Acta Astronautica 6, 1979, where it is the "exponential" deployment procedure beside the
uniform one).  The direction follows from the target: paying out while l < target,
reeling in while l > target.

Kinematic: over a step of dt the length is multiplied by exp(+-c Omega dt), the exact
solution of l' = +-c Omega l (so l(t) = l0 exp(+-c Omega t) holds to round-off), and
stops exactly at the target.  The torque reported is the one that holds the reel,
Eq. (2a) with l'' = 0.  The setting is the rate constant c Omega (1/s): the law sees no
orbit rate, so Kissel's c = 0.5 at Table 1's Omega = 1.18e-3 rad/s is
``rate_constant = 5.9e-4`` (the default).  For the rigid tether, l' = c Omega l keeps a
steady Coriolis deflection of the libration, sin 2 Theta = -4c/3 in the paper's sense of
Theta (docs/control.md): only c <= 3/4 has one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from numba import njit
from pydantic import Field, field_validator

from ..parameters import Length, Real, Scaling
from ..physics import reel
from .base import ControlLaw, RateLoopSettings, check_length
from .ranges import in_range

EXPONENT = len(reel.CONTROL)  # c Omega (dimensionless rate)
TARGET = len(reel.CONTROL) + 1  # target length (dimensionless)


class ExponentialRateSettings(RateLoopSettings):
    """A kinematic reel at l' = +-c Omega l (Kissel-type) until the target length."""

    law: Literal["exponential_rate"] = Field("exponential_rate", description="Control law")
    rate_constant: Real = Field(
        0.00059,
        gt=0,
        le=0.01,
        allow_inf_nan=False,
        description="c Omega of l' = +-c Omega l (Kissel's c times the orbit rate; in (0, 0.01])",
        json_schema_extra={"unit": "1/s"},
    )
    target_length: Length = Field(
        gt=0,
        allow_inf_nan=False,
        description="Length at which the reel stops (pays out below it, reels in above it)",
        json_schema_extra={"unit": "m"},
    )

    @field_validator("rate_constant", mode="before")
    @classmethod
    def _rate_range(cls, v: Any) -> Any:
        return in_range("rate_constant", v, 0.0, 0.01, lo_open=True, unit="1/s")

    @property
    def goal_length(self) -> float | None:
        return self.target_length

    def check(self, *, initial_rate: float, dx: float, tether_length: float) -> None:
        check_length("control.target_length", self.target_length, dx, tether_length)


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def exponential_rate_length(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """l(t + dt) = l exp(+-c Omega dt), not beyond the target (dimensionless)."""
    target = c[TARGET]
    if length < target:
        return min(length * math.exp(c[EXPONENT] * dt), target)
    if length > target:
        return max(length * math.exp(-c[EXPONENT] * dt), target)
    return length


@dataclass(frozen=True)
class ExponentialRate(ControlLaw):
    """Kinematic reel, l' = +-c Omega l until ``target_length``, then held (Kissel-type)."""

    exponent: float = 0.0  # c Omega, dimensionless
    target_length: float = 0.0

    name = "exponential_rate"
    Settings = ExponentialRateSettings
    kinematic = True
    length_function = staticmethod(exponential_rate_length)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> ExponentialRate:
        s: ExponentialRateSettings = settings
        return cls(
            exponent=scaling.to_dimensionless(s.rate_constant, "rate"),
            target_length=scaling.to_dimensionless(s.target_length, "length"),
        )

    def _fill(self, c):
        c[EXPONENT] = self.exponent
        c[TARGET] = self.target_length
