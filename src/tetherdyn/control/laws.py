"""Reel control laws behind one small protocol, registered by name.

A law is a frozen object with a ``name``, a ``kinematic`` flag and ``vector()``: the
float vector (layout :mod:`tetherdyn.physics.reel` ``C_*``) that the compiled stepper
reads every step, so no Python runs per step.  The drum torque is the only input
(Assumption 5).  Parameters are dimensionless (the paper's gains are).

* ``locked``: the drum is held; l' = 0 (stationkeeping).
* ``prescribed_rate``: a kinematic reel, l' = ``rate`` until ``target_length``.
* ``prescribed_torque``: a constant drum torque; the reel obeys Eq. (2a).
* ``mission_function``: Eqs. (14)-(15) with gains a1, a2, a3, p, k and target l_m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..physics import reel


@dataclass(frozen=True)
class ControlLaw:
    """Protocol of the laws: ``name``, ``code``, ``kinematic`` and ``vector()``."""

    name: ClassVar[str] = "locked"
    code: ClassVar[int] = reel.LOCKED
    kinematic: ClassVar[bool] = True  # l' prescribed: the drum equation is not integrated

    def vector(self, torque_limit: float = math.inf) -> np.ndarray:
        c = np.zeros(reel.C_SIZE)
        c[reel.C_LAW] = self.code
        c[reel.C_TORQUE_LIMIT] = torque_limit
        self._fill(c)
        return c

    def _fill(self, c: np.ndarray) -> None:
        pass


@dataclass(frozen=True)
class Locked(ControlLaw):
    """The drum is held: stationkeeping at fixed deployed length."""


@dataclass(frozen=True)
class PrescribedRate(ControlLaw):
    """Kinematic reel: l' = rate until the length reaches ``target_length``, then 0."""

    rate: float = 0.0
    target_length: float = math.inf
    name: ClassVar[str] = "prescribed_rate"
    code: ClassVar[int] = reel.PRESCRIBED_RATE

    def _fill(self, c: np.ndarray) -> None:
        c[reel.C_RATE] = self.rate
        c[reel.C_TARGET] = self.target_length


@dataclass(frozen=True)
class PrescribedTorque(ControlLaw):
    """Constant drum torque Tr; the reel obeys Eq. (2a)."""

    torque: float = 0.0
    name: ClassVar[str] = "prescribed_torque"
    code: ClassVar[int] = reel.PRESCRIBED_TORQUE
    kinematic: ClassVar[bool] = False

    def _fill(self, c: np.ndarray) -> None:
        c[reel.C_TORQUE] = self.torque


@dataclass(frozen=True)
class MissionFunction(ControlLaw):
    """Mission-function law, Eqs. (14)-(15); M of Eq. (10) obeys dM/dt = -k l'^2, Eq. (16)."""

    a1: float = 1.0
    a2: float = 0.002
    a3: float = 10.0
    p: float = 0.0
    k: float = 1.0
    target_length: float = 0.5
    name: ClassVar[str] = "mission_function"
    code: ClassVar[int] = reel.MISSION_FUNCTION
    kinematic: ClassVar[bool] = False

    def _fill(self, c: np.ndarray) -> None:
        c[reel.C_A1], c[reel.C_A2], c[reel.C_A3] = self.a1, self.a2, self.a3
        c[reel.C_P], c[reel.C_K] = self.p, self.k
        c[reel.C_TARGET] = self.target_length

    def mission_function(self, length, rate, excess_energy):
        """M, Eq. (10); ``excess_energy`` = H_hat - H_hat_e(l)."""
        return (
            0.5 * self.a1 * rate**2
            + 0.5 * self.a2 * length**self.p * (length - self.target_length) ** 2
            + self.a3 * excess_energy
        )


LAWS: dict[str, type[ControlLaw]] = {
    cls.name: cls for cls in (Locked, PrescribedRate, PrescribedTorque, MissionFunction)
}
