"""A smooth reference profile l_ref(t) tracked by a rate loop.

The reference goes from ``start_length`` l0 to ``target_length`` l1 over ``duration`` T,
starting at ``start_time`` t0, with s = (t - t0)/T in [0, 1]::

    quintic:  l_ref = l0 + (l1 - l0) (10 s^3 - 15 s^4 + 6 s^5)
    cosine:   l_ref = l0 + (l1 - l0) (1 - cos(pi s)) / 2

(l_ref = l0 before t0, l1 after t0 + T).  The quintic starts and ends with zero rate and
zero acceleration (the minimum-jerk profile), the cosine with zero rate; peak rates
(15/8)(l1 - l0)/T and (pi/2)(l1 - l0)/T.

The rate loop commands l'_cmd = l_ref'(t) - k (l - l_ref(t)) with the gain ``gain`` k
(1/s): the tracking error e = l - l_ref obeys e' = -k e, so an initial error decays as
e0 exp(-k t) and the settled target is held (l_ref' = 0, e -> 0).  Kinematic: the step
integrates the commanded rate exactly, l(t + dt) = l_ref(t + dt) + (l - l_ref(t)) exp(-k dt),
so the reel follows the loop's solution to round-off; the torque reported is the one that
holds the reel, Eq. (2a) with l'' = 0.  The same profile is the moving reference length of
Rupp's tension law (:mod:`.rupp_tension`), where it is tracked by a tension loop instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from numba import njit
from pydantic import BeforeValidator, Field, field_validator

from ..parameters import Length, Real, Scaling
from ..physics import reel
from ..units import parse_time
from .base import ControlLaw, LawSettings, RateLoopSettings, check_length
from .ranges import in_range

Time = Annotated[float, BeforeValidator(parse_time)]

#: shape codes in the control vector
SHAPES = {"quintic": 0.0, "cosine": 1.0}

START, TARGET, T0, DURATION, SHAPE, GAIN = range(len(reel.CONTROL), len(reel.CONTROL) + 6)


@njit(cache=True)
def profile(shape, l0, l1, t0, duration, t):
    """(l_ref, l_ref') at time t (any consistent units): quintic (shape 0) or cosine (1)."""
    if duration <= 0.0:  # no profile: the reference is l1 throughout
        return l1, 0.0
    if t <= t0:
        return l0, 0.0
    s = (t - t0) / duration
    if s >= 1.0:
        return l1, 0.0
    span = l1 - l0
    if shape == 0.0:
        f = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        df = 30.0 * s * s * (1.0 - s) * (1.0 - s)
    else:
        f = 0.5 * (1.0 - math.cos(math.pi * s))
        df = 0.5 * math.pi * math.sin(math.pi * s)
    return l0 + span * f, span * df / duration


class ProfileSettings(LawSettings):
    """The keys of a reference profile l_ref(t) from start_length to target_length."""

    start_length: Length = Field(
        gt=0,
        allow_inf_nan=False,
        description="Length l0 at which the reference starts (normally initial.length)",
        json_schema_extra={"unit": "m"},
    )
    target_length: Length = Field(
        gt=0,
        allow_inf_nan=False,
        description="Length l1 at which the reference ends and is held",
        json_schema_extra={"unit": "m"},
    )
    duration: Time = Field(
        gt=0,
        allow_inf_nan=False,
        description="Duration T of the reference from l0 to l1",
        json_schema_extra={"unit": "s"},
    )
    start_time: Time = Field(
        0.0,
        ge=0,
        allow_inf_nan=False,
        description="Time t0 at which the reference leaves l0",
        json_schema_extra={"unit": "s"},
    )
    shape: Literal["quintic", "cosine"] = Field(
        "quintic", description="Profile: quintic (minimum jerk) or cosine"
    )

    @property
    def goal_length(self) -> float | None:
        return self.target_length

    def check(self, *, initial_rate: float, dx: float, tether_length: float) -> None:
        check_length("control.start_length", self.start_length, dx, tether_length)
        check_length("control.target_length", self.target_length, dx, tether_length)


class ReferenceProfileSettings(ProfileSettings, RateLoopSettings):
    """A smooth reference l_ref(t) (quintic or cosine) tracked by a rate loop."""

    law: Literal["reference_profile"] = Field("reference_profile", description="Control law")
    gain: Real = Field(
        0.01,
        ge=0,
        le=1,
        allow_inf_nan=False,
        description="Rate-loop gain k of l'_cmd = l_ref' - k (l - l_ref) (in [0, 1])",
        json_schema_extra={"unit": "1/s"},
    )

    @field_validator("gain", mode="before")
    @classmethod
    def _gain_range(cls, v: Any) -> Any:
        return in_range("gain", v, 0.0, 1.0, unit="1/s")


@njit(cache=True)  # compiled for reel.LAW_SIGNATURE on first use
def reference_profile_length(c, length, rate, reel_force, mass, gravity, eps_e, r_d, time, dt):
    """l(t + dt) = l_ref(t + dt) + (l - l_ref(t)) exp(-k dt) (dimensionless)."""
    ref0, _ = profile(c[SHAPE], c[START], c[TARGET], c[T0], c[DURATION], time)
    ref1, _ = profile(c[SHAPE], c[START], c[TARGET], c[T0], c[DURATION], time + dt)
    return ref1 + (length - ref0) * math.exp(-c[GAIN] * dt)


@dataclass(frozen=True)
class ReferenceProfile(ControlLaw):
    """Kinematic reel tracking l_ref(t) with l'_cmd = l_ref' - k (l - l_ref)."""

    start_length: float = 0.0
    target_length: float = 0.0
    start_time: float = 0.0
    duration: float = 1.0
    shape: float = 0.0
    gain: float = 0.0

    name = "reference_profile"
    Settings = ReferenceProfileSettings
    kinematic = True
    length_function = staticmethod(reference_profile_length)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> ReferenceProfile:
        s: ReferenceProfileSettings = settings
        return cls(
            start_length=scaling.to_dimensionless(s.start_length, "length"),
            target_length=scaling.to_dimensionless(s.target_length, "length"),
            start_time=scaling.to_dimensionless(s.start_time, "time"),
            duration=scaling.to_dimensionless(s.duration, "time"),
            shape=SHAPES[s.shape],
            gain=scaling.to_dimensionless(s.gain, "rate"),
        )

    def _fill(self, c):
        c[START], c[TARGET] = self.start_length, self.target_length
        c[T0], c[DURATION] = self.start_time, self.duration
        c[SHAPE], c[GAIN] = self.shape, self.gain
