"""The registry of the reel control laws: ``control.law`` name -> law class.

Each law lives in a module of its own (settings, compiled function, documentation;
the interface is :mod:`tetherdyn.control.base`).  Adding a law is its module and one
:func:`register` line here; configuration, driver, recorder and results files ask the
law object, and the time steppers call its compiled function without knowing it.

* ``locked``: the drum is held; l' = 0 (stationkeeping) -- :mod:`.locked`.
* ``mission_function``: Eqs. (14)-(15) -- :mod:`.mission_function`.
* ``prescribed_torque``: a constant drum torque; the reel obeys Eq. (2a) --
  :mod:`.prescribed_torque`.
* ``prescribed_rate``: a kinematic reel, l' constant until a stop length (the uniform
  rate law) -- :mod:`.prescribed_rate`.
* ``exponential_rate``: l' = +-c Omega l until the target (Kissel-type) --
  :mod:`.exponential_rate`.
* ``reference_profile``: a smooth l_ref(t) tracked by a rate loop -- :mod:`.reference_profile`.
* ``rupp_tension``: Rupp's tension law realized by the drum torque -- :mod:`.rupp_tension`.
* ``boundary_damper``: the mission-function law with a boundary damper near the target --
  :mod:`.boundary_damper`.
* ``out_of_plane_damper``: the mission-function law with a parametric damper of the
  out-of-plane libration (it observes phi, phi') -- :mod:`.out_of_plane_damper`.
"""

from __future__ import annotations

from typing import Any

from ..parameters import Scaling
from .base import ControlLaw, LawSettings
from .boundary_damper import BoundaryDamper
from .exponential_rate import ExponentialRate
from .locked import Locked
from .mission_function import MissionFunction
from .out_of_plane_damper import OutOfPlaneDamper
from .pd_torque import PDTorque
from .prescribed_rate import PrescribedRate
from .prescribed_torque import PrescribedTorque
from .reference_profile import ReferenceProfile
from .rupp_tension import RuppTension

LAWS: dict[str, type[ControlLaw]] = {}


def register(law: type[ControlLaw]) -> type[ControlLaw]:
    """Add a law to the registry under its ``name`` (returns it: usable as a decorator)."""
    LAWS[law.name] = law
    return law


register(Locked)
register(MissionFunction)
register(PrescribedTorque)
register(PrescribedRate)
register(ExponentialRate)
register(ReferenceProfile)
register(RuppTension)
register(PDTorque)
register(BoundaryDamper)
register(OutOfPlaneDamper)


def law_for(settings: LawSettings) -> type[ControlLaw]:
    """The law class of validated control settings."""
    return LAWS[settings.law]


def build_law(settings: LawSettings, scaling: Scaling) -> ControlLaw:
    """The law object of validated control settings, parameters dimensionless."""
    return law_for(settings).from_settings(settings, scaling)


__all__: list[Any] = [
    "LAWS",
    "BoundaryDamper",
    "ControlLaw",
    "ExponentialRate",
    "LawSettings",
    "Locked",
    "MissionFunction",
    "OutOfPlaneDamper",
    "PrescribedRate",
    "PrescribedTorque",
    "ReferenceProfile",
    "RuppTension",
    "build_law",
    "law_for",
    "register",
]
