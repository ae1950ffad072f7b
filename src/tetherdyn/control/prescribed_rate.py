"""The prescribed reel rate: l' = ``rate`` until the deployed length reaches the stop length.

Kinematic: the reel coordinate is not integrated from Eq. (2a); over a step of dt the
length moves by ``rate dt`` and stops exactly at the stop length (then l' = 0).  The
torque reported is the one that holds the reel, Eq. (2a) with l'' = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from numba import njit
from pydantic import Field

from ..parameters import Length, Real, Scaling
from ..physics import reel
from .base import ControlLaw, RateLoopSettings, check_length

RATE = len(reel.CONTROL)  # l' (dimensionless)
STOP = len(reel.CONTROL) + 1  # stop length (dimensionless)


class PrescribedRateSettings(RateLoopSettings):
    """A kinematic reel at constant l' until a stop length."""

    law: Literal["prescribed_rate"] = Field("prescribed_rate", description="Control law")
    rate: Real = Field(
        0.0,
        allow_inf_nan=False,
        description="Reel rate l' (> 0 pays out, < 0 reels in)",
        json_schema_extra={"unit": "m/s"},
    )
    target_length: Length | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Length at which the reel stops (none: it runs until fully out or in)",
        json_schema_extra={"unit": "m"},
    )

    @property
    def goal_length(self) -> float | None:
        return self.target_length

    def check(self, *, initial_rate: float, dx: float, tether_length: float) -> None:
        if self.target_length is not None:
            check_length("control.target_length", self.target_length, dx, tether_length)


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def prescribed_rate_length(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """l(t + dt) = l + dt l'_prescribed, not beyond the stop length (dimensionless)."""
    target = c[STOP]
    new_length = length + dt * c[RATE]
    if c[RATE] > 0.0:
        return min(new_length, max(target, length))
    return max(new_length, min(target, length))


@dataclass(frozen=True)
class PrescribedRate(ControlLaw):
    """Kinematic reel: l' = ``rate`` until the length reaches ``target_length``, then 0."""

    rate: float = 0.0
    target_length: float = 0.0

    name = "prescribed_rate"
    Settings = PrescribedRateSettings
    kinematic = True
    length_function = staticmethod(prescribed_rate_length)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> PrescribedRate:
        s: PrescribedRateSettings = settings
        if s.target_length is not None:
            stop = scaling.to_dimensionless(s.target_length, "length")
        else:  # the whole tether (1) paying out, nothing reeling in
            stop = 1.0 if s.rate > 0 else 0.0
        return cls(rate=scaling.to_dimensionless(s.rate, "velocity"), target_length=stop)

    def _fill(self, c):
        c[RATE] = self.rate
        c[STOP] = self.target_length
