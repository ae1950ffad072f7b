"""What every reel control law is made of (the interface; docs/control.md).

A law is a class derived from :class:`ControlLaw`, in a module of its own, holding

* ``Settings``: its validated scenario settings (a :class:`LawSettings` model, SI units),
  the ``[control]`` section of a scenario when ``control.law`` is the law's ``name``;
* ``from_settings``: the law object with dimensionless parameters (the fields of the
  dataclass), built through :class:`~tetherdyn.parameters.Scaling` only;
* ``kinematic`` and either ``length_function`` (a kinematic law prescribes l') or
  ``torque_function`` (a torque law gives the drum torque Tr, Eq. 2a is integrated): numba
  functions of the one signature :data:`tetherdyn.physics.reel.LAW_SIGNATURE`;
* ``_fill``: its parameters into the control vector (from ``len(reel.CONTROL)`` on), which the
  compiled function reads.

The time steppers see nothing else (:class:`tetherdyn.physics.reel.ReelControl`).  The
registry of the laws by name is :mod:`tetherdyn.control.laws`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ConfigError
from ..parameters import Real, Scaling
from ..physics import reel


class LawSettings(BaseModel):
    """Reel control (Sec. III): the law and the keys common to every law, then each law's keys.

    The base of every law's settings (SI units).  Only the keys of the law that
    ``control.law`` names are accepted.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    law: str = Field("locked", description="Control law (the registry tetherdyn.control.laws)")
    torque_limit: Real | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Optional limit on |drum torque| (saturation)",
        json_schema_extra={"unit": "N m"},
    )
    rate_limit: Real | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Optional limit on |l'| (a torque law: held at the limit; a kinematic law: its step)",
        json_schema_extra={"unit": "m/s"},
    )
    power_limit: Real | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description="Optional limit on the motor power |Tr l' / r_D| (a torque law's saturation)",
        json_schema_extra={"unit": "W"},
    )
    motor_efficiency: Real = Field(
        1.0,
        gt=0,
        le=1,
        allow_inf_nan=False,
        description="Motor efficiency eta: electrical power P / eta when it drives (series motor_energy)",
        json_schema_extra={"unit": "1"},
    )
    regenerative_efficiency: Real = Field(
        0.0,
        ge=0,
        le=1,
        allow_inf_nan=False,
        description="Regenerative efficiency: electrical power P eta_regen returned when it brakes (0: none)",
        json_schema_extra={"unit": "1"},
    )

    def motor_vector_entries(self, scaling: Scaling) -> dict[str, float]:
        """The motor's limits and efficiencies, dimensionless, as :meth:`ControlLaw.vector` takes
        them (an unset limit is infinite)."""

        def limit(value: float | None, quantity: Any) -> float:
            return math.inf if value is None else float(scaling.to_dimensionless(value, quantity))

        return {
            "torque_limit": limit(self.torque_limit, "torque"),
            "rate_limit": limit(self.rate_limit, "velocity"),
            "power_limit": limit(self.power_limit, "power"),
            "motor_efficiency": float(self.motor_efficiency),
            "regenerative_efficiency": float(self.regenerative_efficiency),
        }

    def linear_length_equation(self) -> tuple[float, float, float, float, str] | None:
        """The law's own linearization about its goal length on the rigid rod, for
        ``tetherdyn stability`` (:mod:`tetherdyn.stability`), if the law gives one:
        ``(mass, damping, stiffness, gain, description)`` of the length equation
        ``mass l'' + damping l' + stiffness dl - gain Theta' = 0`` (SI, any common scale:
        ``mass = 1`` when the law commands l'' itself), which the rod's libration equation
        closes.  None (the default): no such form from the law itself (the laws of
        ``stability.LINEARIZED_LAWS`` are linearized there, with the rod's inertia)."""
        return None

    @property
    def goal_length(self) -> float | None:
        """The deployed length (m) the law steers to or stops at; None if there is none."""
        return None

    def check(self, *, initial_rate: float, dx: float, tether_length: float) -> None:
        """Refuse (:class:`~tetherdyn.errors.ConfigError`) settings that do not fit the run:
        initial reel rate (m/s), node spacing and tether length (m)."""


class RateLoopSettings(LawSettings):
    """The key of a kinematic law that realizes its rate through the reel (the torque limit)."""

    rate_loop_gain: Real | None = Field(
        None,
        gt=0,
        le=10,
        allow_inf_nan=False,
        description="Gain g of a rate loop l'' = g (l'_cmd - l') through the reel, Eq. (2a), "
        "under the motor's limits (none: the rate is prescribed exactly)",
        json_schema_extra={"unit": "1/s"},
    )

    def motor_vector_entries(self, scaling: Scaling) -> dict[str, float]:
        entries = super().motor_vector_entries(scaling)
        if self.rate_loop_gain is not None:
            entries["rate_loop_gain"] = float(scaling.to_dimensionless(self.rate_loop_gain, "rate"))
        return entries


def check_length(key: str, value: float, dx: float, tether_length: float) -> None:
    """A deployed length (m) must lie in [2 dx, L)."""
    if not (2 * dx <= value < tether_length):
        raise ConfigError(
            key,
            f"{value:g} m is outside the allowed range [2 dx, tether_length) = "
            f"[{2 * dx:g}, {tether_length:g}) m",
        )


@dataclass(frozen=True)
class ControlLaw:
    """Base of the laws; the dataclass fields are the law's dimensionless parameters."""

    name: ClassVar[str]
    Settings: ClassVar[type[LawSettings]]
    #: l' prescribed (``length_function``); otherwise the torque (``torque_function``)
    kinematic: ClassVar[bool]
    #: a kinematic law that holds the length (l' = 0): the steppers need not call it
    held: ClassVar[bool] = False
    torque_function: ClassVar[Any] = staticmethod(reel.no_torque)
    length_function: ClassVar[Any] = staticmethod(reel.held_length)
    #: the law has a mission function M (recorded as the series ``mission_function``)
    has_mission_function: ClassVar[bool] = False

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> ControlLaw:
        """The law with its settings made dimensionless."""
        raise NotImplementedError

    @property
    def dissipation_gain(self) -> float:
        """k of dM/dt = -k l'^2 (Eq. 16) when the law has a mission function, else 0."""
        return 0.0

    def mission_function(self, length: float, rate: float, excess_energy: float) -> float:
        """M (dimensionless), for a law with ``has_mission_function``."""
        raise NotImplementedError(f"law {self.name!r} has no mission function")

    def _fill(self, c: np.ndarray) -> None:
        """Write the parameters into the control vector (slots from ``len(reel.CONTROL)``)."""

    def vector(
        self,
        torque_limit: float = math.inf,
        rate_limit: float = math.inf,
        power_limit: float = math.inf,
        motor_efficiency: float = 1.0,
        regenerative_efficiency: float = 0.0,
        rate_loop_gain: float = 0.0,
    ) -> np.ndarray:
        """The control vector (layout ``physics.reel.CONTROL``); the limits dimensionless
        (:meth:`LawSettings.motor_vector_entries`).  A kinematic law with ``rate_loop_gain``
        g > 0 is run as a torque law, the rate loop of :mod:`tetherdyn.control.rate_loop`."""
        c = np.zeros(reel.CONTROL_SIZE)
        looped = self.kinematic and rate_loop_gain > 0.0
        c[reel.CONTROL.kinematic] = 1.0 if self.kinematic and not looped else 0.0
        c[reel.CONTROL.held] = 1.0 if self.held and not looped else 0.0
        c[reel.CONTROL.rate_loop_gain] = rate_loop_gain if looped else 0.0
        c[reel.CONTROL.dissipation] = self.dissipation_gain
        c[reel.CONTROL.torque_limit] = torque_limit
        c[reel.CONTROL.rate_limit] = rate_limit
        c[reel.CONTROL.power_limit] = power_limit
        c[reel.CONTROL.motor_efficiency] = motor_efficiency
        c[reel.CONTROL.regenerative_efficiency] = regenerative_efficiency
        self._fill(c)
        return c

    def compiled(self, torque_limit: float = math.inf, **motor: float) -> reel.ReelControl:
        """What the time steppers call: the vector and the two compiled functions
        (``motor``: the other keywords of :meth:`vector`)."""
        vector = self.vector(torque_limit, **motor)
        torque = self.torque_function
        if self.kinematic and vector[reel.CONTROL.rate_loop_gain] > 0.0:
            from .rate_loop import rate_loop_torque

            torque = rate_loop_torque(self.length_function)
        return reel.ReelControl.of(vector, torque, self.length_function)
