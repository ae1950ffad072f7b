"""The locked reel: the drum is held, l' = 0 (stationkeeping at a fixed deployed length).

Kinematic: the deployed length stays where it is and the torque reported is the one
that holds the drum, Tr = r_D (T_reel - gravity term) from Eq. (2a) with l'' = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from pydantic import Field

from ..errors import ConfigError
from ..parameters import Scaling
from ..physics import reel
from .base import ControlLaw, LawSettings


class LockedSettings(LawSettings):
    """The drum is held (stationkeeping); no settings of its own."""

    law: Literal["locked"] = Field("locked", description="Control law")

    def check(self, *, initial_rate: float, dx: float, tether_length: float) -> None:
        if initial_rate != 0.0:
            raise ConfigError(
                "initial.length_rate", "must be 0 with control.law = 'locked' (the drum is held)"
            )


@dataclass(frozen=True)
class Locked(ControlLaw):
    """The drum is held: stationkeeping at fixed deployed length (l' = 0)."""

    name = "locked"
    Settings = LockedSettings
    kinematic = True
    held = True
    length_function = staticmethod(reel.held_length)

    @classmethod
    def from_settings(cls, settings: Any, scaling: Scaling) -> Locked:
        return cls()
