"""The registry of the external force terms: ``[[forces]] kind`` -> term class.

Each term lives in a module of its own (settings, parameters, compiled function,
documentation; the interface is :mod:`tetherdyn.forces.base`).  Adding a term is its
module and one :func:`register` line here: configuration, driver, recorder and both time
steppers take it from there (docs/extending.md).

* ``subsatellite_force``: a constant force on the subsatellite in the orbital frame --
  :mod:`.subsatellite_force`.
* ``drag``: atmospheric drag on the tether and the subsatellite -- :mod:`.drag` (added by
  the scenario's ``[environment] atmosphere``, not by a ``[[forces]]`` table).
* ``electrodynamic``: the Lorentz force I dl x B on a current-carrying tether --
  :mod:`.electrodynamic` (added by ``[environment] magnetic_field`` and ``current``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..parameters import DimensionlessSystem, Scaling
from ..physics.force_terms import ForceSet
from .base import ForceSettings, ForceTerm
from .drag import Drag
from .electrodynamic import Electrodynamic
from .subsatellite_force import SubsatelliteForce

FORCES: dict[str, type[ForceTerm]] = {}


def register(term: type[ForceTerm]) -> type[ForceTerm]:
    """Add a term to the registry under its ``name`` (returns it: usable as a decorator)."""
    FORCES[term.name] = term
    return term


register(SubsatelliteForce)
register(Drag)
register(Electrodynamic)


def build_forces(
    settings: Sequence[ForceSettings], scaling: Scaling, system: DimensionlessSystem
) -> ForceSet:
    """The compiled force set of validated ``[[forces]]`` settings (dimensionless)."""
    terms = []
    for s in settings:
        term = FORCES[s.kind]
        terms.append((term.function, term.parameters(s, scaling, system), term.conservative))
    return ForceSet.of(terms)


__all__: list[Any] = ["FORCES", "ForceSettings", "ForceTerm", "build_forces", "register"]
